"""Injected faults for the physics testbed: what a sensor, a clock or a drive wheel can do wrong.

A scenario's ``faults`` section (or ``DriveOptions.faults``) lists ``Fault`` s; each acts from ``start``
seconds after the drive began for ``duration`` seconds (``inf``: to the end). ``SensorFaults`` sits
between the plant's sensors and the controller, so the controller sees exactly what a rover's flight
software would see; ``wheel_stalled`` tells the plant which drive wheels are jammed.

========================  ===========================================================  ==============
kind                      what the controller receives                                 ``magnitude``
========================  ===========================================================  ==============
``gyro_bias``             ``omega[axis] + magnitude``                                  rad/s
``gyro_spike``            ``omega[axis] + magnitude`` for one cycle at ``start``       rad/s
``gyro_dropout``          ``omega`` all NaN                                            —
``encoder_stuck``         the suspension angle ``target`` held at its value at onset   —
``encoder_noise``         ``target`` plus Gaussian noise of SD ``magnitude``           rad
``encoder_offset``        ``target + magnitude``                                       rad
``steer_offset``          ``steer[wheel] + magnitude``                                 rad
``clock_stall``           ``time`` frozen at its value at onset                        —
``clock_jump``            ``time + magnitude`` from onset on                           s
``sample_drop``           no sample: the controller is not run, the plant holds        —
``sample_duplicate``      the same sample twice in one cycle                           —
``wheel_stall``           (plant) drive wheel ``wheel`` jammed: its rate servo held 0  —
``current_fail``          ``current[wheel]`` reads ``magnitude`` (NaN: no reading)     A
========================  ===========================================================  ==============

``target`` is ``"differential"``, ``"bogie_l"`` or ``"bogie_r"``; ``wheel`` an index in the order of
conventions §2; ``axis`` 0, 1, 2 for x, y, z. Detectable faults (non-finite or out-of-range values, a
stalled clock, dropped samples, rates beyond limits) are the controller's to flag; undetectable ones (a
small bias or offset) have an effect that the fault campaign reports. Noise is drawn from ``seed``, so
runs are reproducible.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from ..control.controller import ControllerSample

__all__ = ["FAULT_KINDS", "Fault", "SensorFaults", "faults_from_dicts"]

FAULT_KINDS = (
    "gyro_bias",
    "gyro_spike",
    "gyro_dropout",
    "encoder_stuck",
    "encoder_noise",
    "encoder_offset",
    "steer_offset",
    "clock_stall",
    "clock_jump",
    "sample_drop",
    "sample_duplicate",
    "wheel_stall",
    "current_fail",
)
_TARGETS = ("differential", "bogie_l", "bogie_r")


@dataclass(frozen=True)
class Fault:
    """One injected fault (module docstring): ``kind`` of ``FAULT_KINDS``, active over
    [``start``, ``start + duration``) seconds of drive time; ``magnitude`` in the kind's unit; ``axis``
    (gyro), ``target`` (encoder) and ``wheel`` (steering, current, stall) say where."""

    kind: str
    start: float = 0.0
    duration: float = math.inf
    magnitude: float = 0.0
    axis: int = 2
    target: str = "differential"
    wheel: int = 0

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"fault kind: unknown {self.kind!r}; choose one of {list(FAULT_KINDS)}")
        if not (math.isfinite(self.start) and self.start >= 0):
            raise ValueError(f"fault start: must be a finite time >= 0 s, got {self.start!r}")
        if not (self.duration > 0):
            raise ValueError(f"fault duration: must be > 0 s, got {self.duration!r}")
        if self.kind != "current_fail" and not math.isfinite(self.magnitude):
            raise ValueError(f"fault magnitude: must be finite, got {self.magnitude!r}")
        if self.axis not in (0, 1, 2):
            raise ValueError(f"fault axis: must be 0, 1 or 2, got {self.axis!r}")
        if self.target not in _TARGETS:
            raise ValueError(f"fault target: choose one of {list(_TARGETS)}, got {self.target!r}")
        if self.wheel not in range(6):
            raise ValueError(f"fault wheel: must be 0..5, got {self.wheel!r}")

    def active(self, t: float) -> bool:
        """Whether the fault acts at drive time ``t`` (s since the drive began)."""
        return self.start <= t < self.start + self.duration


def faults_from_dicts(items: Sequence[Mapping[str, Any]], source: str = "faults") -> tuple[Fault, ...]:
    """``Fault`` s from tables (a scenario's ``faults`` section); errors name ``source`` and the entry.

    Parameters: ``items`` — one mapping per fault with ``Fault``'s field names; ``source`` — where they
    come from, for messages.
    """
    known = {f.name for f in fields(Fault)}
    out = []
    for k, d in enumerate(items):
        if not isinstance(d, Mapping):
            raise ValueError(f"{source}[{k}]: expected a table, got {d!r}")
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"{source}[{k}]: unknown key(s) {unknown}; known: {sorted(known)}")
        try:
            out.append(Fault(**dict(d)))
        except (TypeError, ValueError) as e:
            raise ValueError(f"{source}[{k}]: {e}") from None
    return tuple(out)


class SensorFaults:
    """Applies ``faults`` to each cycle's ``ControllerSample`` (module docstring).

    Parameters: ``faults`` — the faults of the drive; ``t0`` — the sample time at which the drive
    began (fault times count from it); ``seed`` — for the noise of ``encoder_noise``.
    """

    def __init__(self, faults: Sequence[Fault], t0: float = 0.0, seed: int = 0) -> None:
        self.faults = tuple(faults)
        self.t0 = float(t0)
        self._rng = np.random.default_rng(seed)
        self._held: dict[int, Any] = {}

    def wheel_stalled(self, t: float) -> tuple[bool, bool, bool, bool, bool, bool]:
        """Which drive wheels are jammed at sample time ``t``."""
        s = [False] * 6
        for f in self.faults:
            if f.kind == "wheel_stall" and f.active(t - self.t0):
                s[f.wheel] = True
        return (s[0], s[1], s[2], s[3], s[4], s[5])

    def apply(self, sample: ControllerSample) -> list[ControllerSample]:
        """What the controller receives this cycle for the true ``sample``: none (dropped), one, or the
        same sample twice (duplicated)."""
        tt = sample.time - self.t0
        s = sample
        count = 1
        for k, f in enumerate(self.faults):
            if not f.active(tt):
                self._held.pop(k, None)
                continue
            s, count = self._one(k, f, s, count)
        return [s] * count

    def _one(self, k: int, f: Fault, s: ControllerSample, count: int) -> tuple[ControllerSample, int]:
        kind = f.kind
        if kind == "gyro_bias" or (kind == "gyro_spike" and k not in self._held):
            if kind == "gyro_spike":
                self._held[k] = True
            w = list(s.omega)
            w[f.axis] += f.magnitude
            return replace(s, omega=tuple(w)), count
        if kind == "gyro_dropout":
            return replace(s, omega=(math.nan, math.nan, math.nan)), count
        if kind.startswith("encoder_"):
            value = s.beta if f.target == "differential" else s.rho[0 if f.target == "bogie_l" else 1]
            if kind == "encoder_stuck":
                value = self._held.setdefault(k, value)
            elif kind == "encoder_noise":
                value += float(self._rng.normal(0.0, f.magnitude))
            else:
                value += f.magnitude
            if f.target == "differential":
                return replace(s, beta=value), count
            rho = list(s.rho)
            rho[0 if f.target == "bogie_l" else 1] = value
            return replace(s, rho=tuple(rho)), count
        if kind == "steer_offset":
            steer = list(s.steer)
            steer[f.wheel] += f.magnitude
            return replace(s, steer=tuple(steer)), count
        if kind == "clock_stall":
            return replace(s, time=self._held.setdefault(k, s.time)), count
        if kind == "clock_jump":
            return replace(s, time=s.time + f.magnitude), count
        if kind == "sample_drop":
            return s, 0
        if kind == "sample_duplicate":
            return s, 2 * count
        if kind == "current_fail":
            cur = list(s.current)
            cur[f.wheel] = f.magnitude
            return replace(s, current=tuple(cur)), count
        return s, count  # wheel_stall acts in the plant; gyro_spike after its one cycle
