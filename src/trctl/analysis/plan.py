"""Drive planning: durations, timeouts, telemetry volume and RP-check warnings (paper Sec. 4.2, 6).

``plan_sequence(seq)`` predicts, for every drive step of a ``trctl.control.sequence.DriveSequence``
and in total:

- the **planar duration**: the time the planar (double-Ackermann) drive takes with the fastest wheel
  at the cap, ``|L| / |xdot|`` for an arc, ``|dh| / |omega_z|`` for a turn in place
  (``trctl.planar_rates``);
- the **predicted duration**: the planar duration over the expected TRCTL speed ratio on steps where
  TRCTL runs (adaptive), the planar duration where it does not (TRCTL disabled, turn in place, short
  arc, ICR near a middle wheel: the controller's ``planar_reason``). Sec. 4.2: the ratio was first
  modelled at 0.75 (25% slower, the worst case on Earth), observed about 0.9 on Mars, and models were
  updated to presume 0.85 (no more than 15% slower), the default here;
- the **VO stop** after each step while VO stepping is on (Sec. 4.2: stopping to image takes about
  twice the time of driving a 1 m step, so the net slowdown of a VO drive is under 4%);
- the **timeout** exactly as the controller computes it: a ``trctl.control.Controller`` with the
  step's parameters accepts the step (``start_step``) and reports ``timeout`` (``None`` when it has
  none: TRCTL or the timeout disabled, or the step rejected);
- the **telemetry volume**: Mbit/m of the step's mode (``"trctl"`` where TRCTL runs adaptive, else
  ``"planar"``) times its path (O's for an arc, the farthest wheel's for a turn in place). Defaults:
  the paper's Table 2 flight figures (0.7 and 1.2 Mbit/m of Curiosity's motion-history product);
  ``measure_logs`` measures trctl's own from telemetry files.

RP-check warnings (Sec. 4.2; one ``PlanWarning`` each, with its step number): the drive starts with
TRCTL disabled; a step driven without TRCTL; a step where TRCTL will not run and the planar rates are
used (the controller's own ``planar_reason`` and ``ControllerParams`` thresholds); a step the
controller would reject (steering beyond the rover's limits, an ICR on a wheel); a timeout less than
``timeout_margin`` (20%) above the predicted duration; a waypoint not reached in its arcs.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..control import Controller, ControllerParams, planar_reason
from ..control.sequence import DriveSequence, Leg, expand
from ..core.ackermann import planar_rates
from ..core.geometry import RoverGeometry

__all__ = [
    "DEFAULT_SPEED_RATIO",
    "DEFAULT_TIMEOUT_MARGIN",
    "LogMeasure",
    "PAPER_MBIT_PER_M",
    "Plan",
    "PlanInputs",
    "PlanWarning",
    "StepPlan",
    "measure_logs",
    "plan_sequence",
    "vo_slowdown",
]

#: Sec. 4.2: planning models presume TRCTL no more than 15% slower than planar driving.
DEFAULT_SPEED_RATIO = 0.85
#: A timeout less than this fraction above the predicted duration is warned about.
DEFAULT_TIMEOUT_MARGIN = 0.2
#: Paper Table 2 (flight, sols 1678-2160): motion-history telemetry, TRCTL disabled / enabled, Mbit/m.
PAPER_MBIT_PER_M: Mapping[str, float] = {"planar": 0.7, "trctl": 1.2}
MODES = ("trctl", "planar")


def vo_slowdown(speed_ratio: float, stop_over_drive: float) -> float:
    """Net slowdown of a VO drive (Sec. 4.2): driving takes ``1 / speed_ratio`` of its planar time,
    each stop ``stop_over_drive`` times the planar driving time, so the total grows by
    ``(1 / speed_ratio - 1) / (1 + stop_over_drive)``."""
    return (1.0 / speed_ratio - 1.0) / (1.0 + stop_over_drive)


# ---------------------------------------------------------------------------------------------- inputs
@dataclass(frozen=True)
class LogMeasure:
    """What ``measure_logs`` found in drive logs: ``speed_ratio`` (the mean over every active, moving
    sample, ``trctl.io.telemetry.mean_speed_ratio``; ``speed_ratio_samples`` of them), the ``traverse_rate``
    (m/s: commanded odometry over the time a step was being driven), ``distance`` (m) and
    ``driving_time`` (s), and per mode (a log is "trctl" when TRCTL was active in most of its driving
    samples) the compressed telemetry volume of the controller's fields over the distance
    (``mbit_per_m``, absent for a mode without logs) and how many ``logs`` of it."""

    files: int
    speed_ratio: float
    speed_ratio_samples: int
    traverse_rate: float
    distance: float
    driving_time: float
    mbit_per_m: dict[str, float]
    logs: dict[str, int]

    def to_dict(self) -> dict[str, Any]:
        return {"files": self.files, "speed_ratio": _num(self.speed_ratio),
                "speed_ratio_samples": self.speed_ratio_samples,
                "traverse_rate_m_s": _num(self.traverse_rate),
                "traverse_rate_m_h": _num(self.traverse_rate * 3600.0), "distance_m": _num(self.distance),
                "driving_time_s": _num(self.driving_time),
                "mbit_per_m": {k: _num(v) for k, v in self.mbit_per_m.items()},
                "logs": dict(self.logs)}  # fmt: skip


@dataclass(frozen=True)
class PlanInputs:
    """The planning model: expected TRCTL ``speed_ratio`` in (0, 1], ``mbit_per_m`` per mode
    ("trctl", "planar"), the ``timeout_margin`` warned below, where they came from (``source``) and the
    ``measured`` log figures, if any."""

    speed_ratio: float = DEFAULT_SPEED_RATIO
    mbit_per_m: Mapping[str, float] = field(default_factory=lambda: dict(PAPER_MBIT_PER_M))
    timeout_margin: float = DEFAULT_TIMEOUT_MARGIN
    source: str = "default model (paper Sec. 4.2 ratio 0.85, Table 2 Mbit/m)"
    measured: LogMeasure | None = None

    def __post_init__(self) -> None:
        r = self.speed_ratio
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not (0.0 < r <= 1.0):
            raise ValueError(f"speed ratio: must lie in (0, 1], got {r!r}")
        m = self.timeout_margin
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not (0.0 <= m < math.inf):
            raise ValueError(f"timeout margin: must be a finite number >= 0, got {m!r}")
        for k in MODES:
            v = self.mbit_per_m.get(k)
            if v is None or not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"Mbit/m of mode {k}: must be a finite number >= 0, got {v!r}")

    @classmethod
    def from_logs(cls, m: LogMeasure, timeout_margin: float = DEFAULT_TIMEOUT_MARGIN) -> PlanInputs:
        """The model measured over drive logs (modes without logs keep the paper's Mbit/m)."""
        if not math.isfinite(m.speed_ratio):
            raise ValueError("logs: no active, moving TRCTL sample to measure the speed ratio from")
        mbit = dict(PAPER_MBIT_PER_M)
        mbit.update(m.mbit_per_m)
        kept = [k for k in MODES if k not in m.mbit_per_m]
        src = f"measured over {m.files} log(s)" + (f" (paper Mbit/m for {', '.join(kept)})" if kept else "")
        return cls(min(m.speed_ratio, 1.0), mbit, timeout_margin, src, m)


# ---------------------------------------------------------------------------------------------- results
@dataclass(frozen=True)
class PlanWarning:
    """One RP-check warning: ``step`` number (``None``: the whole drive) and ``message``."""

    step: str | None
    message: str

    def line(self) -> str:
        return f"rp-check: {'drive' if self.step is None else f'step {self.step}'}: {self.message}"


@dataclass(frozen=True)
class StepPlan:
    """One drive step's predictions (module docstring): ``length`` m (signed), ``delta_heading`` rad,
    ``radius`` m, ``path`` m (O's path, the farthest wheel's for a turn in place), ``trctl_enabled``,
    ``wheelie``, ``algorithm`` ("adaptive" | "planar") and ``planar_reason``, ``mode`` of the volume,
    durations in s, ``timeout`` s (``None``: none), ``mbit``, ``rejected`` (the controller's reason)."""

    number: str
    command: int
    kind: str
    length: float
    delta_heading: float
    radius: float
    path: float
    trctl_enabled: bool
    wheelie: bool
    algorithm: str
    planar_reason: str
    mode: str
    planar_duration: float
    duration: float
    vo_stop: float
    timeout: float | None
    mbit: float
    rejected: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"step": self.number, "command": self.command, "kind": self.kind, "length_m": self.length,
                "delta_heading_rad": self.delta_heading,
                "delta_heading_deg": math.degrees(self.delta_heading),
                "radius_m": _num(self.radius), "path_m": self.path, "trctl_enabled": self.trctl_enabled,
                "wheelie_suppression": self.wheelie, "algorithm": self.algorithm,
                "planar_reason": self.planar_reason, "mode": self.mode,
                "planar_duration_s": _num(self.planar_duration), "duration_s": _num(self.duration),
                "vo_stop_s": self.vo_stop, "timeout_s": _num(self.timeout), "mbit": _num(self.mbit),
                "rejected": self.rejected}  # fmt: skip


@dataclass(frozen=True)
class Plan:
    """The predictions of a sequence: ``steps``, ``totals``, ``warnings`` and the ``inputs`` used."""

    name: str
    rover: str
    inputs: PlanInputs
    steps: tuple[StepPlan, ...]
    warnings: tuple[PlanWarning, ...]
    totals: dict[str, float | None]

    def to_dict(self) -> dict[str, Any]:
        """Strict JSON (no NaN/Infinity: ``null``)."""
        inp = self.inputs
        return {
            "sequence": self.name,
            "rover": self.rover,
            "inputs": {
                "speed_ratio": inp.speed_ratio,
                "mbit_per_m": dict(inp.mbit_per_m),
                "timeout_margin": inp.timeout_margin,
                "source": inp.source,
                "measured": inp.measured.to_dict() if inp.measured else None,
            },  # fmt: skip
            "steps": [s.to_dict() for s in self.steps],
            "totals": {k: _num(v) for k, v in self.totals.items()},
            "warnings": [{"step": w.step, "message": w.message} for w in self.warnings],
        }

    def format_table(self) -> str:
        """The per-step table and the totals, for a terminal."""
        head = (f"{'step':>6} {'kind':<8} {'length m':>8} {'dh deg':>7} {'TRCTL':<8} {'planar s':>9} "
                f"{'pred. s':>9} {'VO stop s':>9} {'timeout s':>9} {'Mbit':>7}")  # fmt: skip
        lines = [f"plan of {self.name or 'sequence'} ({self.rover}); {self.inputs.source}; speed ratio "
                 f"{self.inputs.speed_ratio:.3f}", head]  # fmt: skip
        for s in self.steps:
            alg = "off" if not s.trctl_enabled else ("adaptive" if s.algorithm == "adaptive" else "planar")
            lines.append(f"{s.number:>6} {s.kind:<8} {s.length:>8.3f} {math.degrees(s.delta_heading):>7.2f} "
                         f"{alg:<8} {_f(s.planar_duration, 9)} {_f(s.duration, 9)} {s.vo_stop:>9.1f} "
                         f"{_f(s.timeout, 9)} {_f(s.mbit, 7, '.3f')}")  # fmt: skip
        t = self.totals
        lines.append(f"{'total':>6} {'':<8} {_f(t['length_m'], 8, '.3f')} {'':>7} {'':<8} "
                     f"{_f(t['planar_duration_s'], 9)} {_f(t['duration_s'], 9)} {_f(t['vo_stop_s'], 9)} "
                     f"{'':>9} {_f(t['mbit'], 7, '.3f')}")  # fmt: skip
        lines.append(
            f"activity: planar {_f(t['planar_total_s'], 0)} s, predicted {_f(t['total_s'], 0)} s "
            f"(driving {_pct(t['driving_fraction'])} of it); slowdown {_pct(t['drive_slowdown'])} driving, "
            f"{_pct(t['net_slowdown'])} net; traverse rate {_f(t['traverse_rate_m_h'], 0, '.1f')} m/h"
        )
        m = self.inputs.measured
        if m is not None:
            lines.append(f"logs: speed ratio {m.speed_ratio:.3f} over {m.speed_ratio_samples} samples, "
                         f"traverse rate {m.traverse_rate * 3600:.1f} m/h while driving over "
                         f"{m.distance:.2f} m")  # fmt: skip
        return "\n".join(lines)


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _f(x: float | None, w: int, spec: str = ".1f") -> str:
    return f"{'-':>{w}}" if x is None or not math.isfinite(x) else f"{x:>{w}{spec}}"


def _pct(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100.0 * x:.1f}%"


# ---------------------------------------------------------------------------------------------- planning
class _Controllers:
    """One ``Controller`` per parameter set in force (TRCTL and wheelie states change along a drive)."""

    def __init__(self, geom: RoverGeometry, base: ControllerParams) -> None:
        self.geom, self.base = geom, base
        self._c: dict[tuple[bool, bool], Controller] = {}

    def get(self, trctl: bool, wheelie: bool) -> Controller:
        key = (trctl, wheelie)
        if key not in self._c:
            p = replace(self.base, trctl_enabled=trctl, wheelie=replace(self.base.wheelie, enabled=wheelie))
            self._c[key] = Controller(self.geom, p)
        return self._c[key]


def plan_sequence(
    seq: DriveSequence,
    inputs: PlanInputs | None = None,
    *,
    geom: RoverGeometry | None = None,
    params: ControllerParams | None = None,
) -> Plan:
    """Predictions and RP-check warnings for ``seq`` (module docstring). ``geom`` and ``params``
    default to the ones the sequence names (its rover and params file); the TRCTL and wheelie states
    are the sequence's own."""
    inp = inputs or PlanInputs()
    g = geom or seq.geometry_model()
    base = params or seq.controller_params()
    ctl = _Controllers(g, base)
    far = float(np.hypot(g.user_wheel_positions[:, 0], g.user_wheel_positions[:, 1]).max())
    steps: list[StepPlan] = []
    warns: list[PlanWarning] = []
    if not seq.trctl:
        warns.append(PlanWarning(None, "the drive starts with TRCTL disabled ([sequence] trctl = false)"))
    for leg in expand(seq):
        sp, w = _plan_leg(leg, g, ctl, inp, far)
        steps.append(sp)
        warns.extend(w)
    if not steps:
        warns.append(PlanWarning(None, "no drive step"))
    totals = _totals(steps)
    if inp.measured is not None:  # the traverse rate the logs show, applied to this drive's length
        rate = inp.measured.traverse_rate
        ok = math.isfinite(rate) and rate > 0
        totals["duration_at_measured_rate_s"] = totals["length_m"] / rate if ok else None  # type: ignore[operator]
    return Plan(seq.name, g.name, inp, tuple(steps), tuple(warns), totals)


def _plan_leg(
    leg: Leg, g: RoverGeometry, ctl: _Controllers, inp: PlanInputs, far: float
) -> tuple[StepPlan, list[PlanWarning]]:
    ds = leg.step
    c = ctl.get(leg.trctl, leg.wheelie)
    warns: list[PlanWarning] = []

    def warn(msg: str) -> None:
        warns.append(PlanWarning(leg.number, msg))

    rejected = ""
    try:
        c.start_step(ds)  # the controller's own command acceptance and timeout
        timeout: float | None = c.timeout if math.isfinite(c.timeout) else None
    except ValueError as e:
        rejected, timeout = str(e), None
        warn(f"the controller rejects this step: {e}")
    try:
        p = planar_rates(g, ds.command())
        if ds.is_turn_in_place:
            planar = abs(ds.delta_heading) / abs(p.omega_z)
        else:
            planar = abs(ds.length) / abs(p.xdot)
    except (ValueError, ZeroDivisionError):
        planar = math.nan
    reason = planar_reason(g, ds, c.params)
    adaptive = not reason and not rejected
    if not leg.trctl:
        warn("driven without TRCTL enabled")
    elif reason:
        warn(f"TRCTL will not run ({reason}): planar rates")
    duration = planar / inp.speed_ratio if adaptive else planar
    if timeout is not None and math.isfinite(duration):
        need = (1.0 + inp.timeout_margin) * duration
        if timeout < need:
            warn(f"timeout {timeout:.2f} s is less than {100 * inp.timeout_margin:g}% above the predicted "
                 f"duration {duration:.2f} s (needs >= {need:.2f} s)")  # fmt: skip
    if leg.reached is False and leg.waypoint is not None:
        wp = leg.waypoint
        warn(f"waypoint ({wp.x:g}, {wp.y:g}) not reached in {wp.max_steps} arcs")
    path = abs(ds.delta_heading) * far if ds.is_turn_in_place else abs(ds.length)
    mode = "trctl" if adaptive else "planar"
    sp = StepPlan(
        number=leg.number, command=leg.command, kind=leg.kind, length=ds.length,
        delta_heading=ds.delta_heading, radius=ds.radius, path=path, trctl_enabled=leg.trctl,
        wheelie=leg.wheelie, algorithm="adaptive" if adaptive else "planar", planar_reason=reason, mode=mode,
        planar_duration=planar, duration=duration, vo_stop=leg.vo.stop_time if leg.vo is not None else 0.0,
        timeout=timeout, mbit=inp.mbit_per_m[mode] * path, rejected=rejected,
    )  # fmt: skip
    return sp, warns


def _totals(steps: Sequence[StepPlan]) -> dict[str, float | None]:
    length = sum(abs(s.length) for s in steps)
    planar = sum(s.planar_duration for s in steps)
    dur = sum(s.duration for s in steps)
    stop = sum(s.vo_stop for s in steps)
    total, planar_total = dur + stop, planar + stop
    finite = math.isfinite(total) and total > 0
    return {
        "steps": float(len(steps)),
        "length_m": length,
        "path_m": sum(s.path for s in steps),
        "planar_duration_s": planar,
        "duration_s": dur,
        "vo_stop_s": stop,
        "planar_total_s": planar_total,
        "total_s": total,
        "drive_slowdown": dur / planar - 1.0 if planar > 0 else None,
        "net_slowdown": total / planar_total - 1.0 if planar_total > 0 else None,
        "driving_fraction": dur / total if finite else None,
        "traverse_rate_m_h": 3600.0 * length / total if finite else None,
        "mbit": sum(s.mbit for s in steps),
        "timeouts_s": sum(s.timeout for s in steps if s.timeout is not None),
    }


# ---------------------------------------------------------------------------------------------- logs
def _log_files(paths: Iterable[str | Path]) -> list[tuple[Path, bool]]:
    """The files to read, each with whether it was named (else found in a named folder)."""
    from ..io.logs import FORMATS

    out: list[tuple[Path, bool]] = []
    for p in map(Path, paths):
        if p.is_dir():
            out += [(f, False) for f in sorted(p.iterdir()) if f.suffix.lower() in FORMATS and f.is_file()]
        else:
            out.append((p, True))
    return out


def measure_logs(paths: Iterable[str | Path]) -> LogMeasure:
    """Speed ratio, traverse rate and per-mode Mbit/m over drive logs (trctl telemetry files, or
    folders of them), as the downlink tools of Sec. 4.2 did over recent drives (``LogMeasure``).
    Raises ``ValueError`` (``trctl.io.logs.LogError``) with one line for a file that cannot be read, a
    named file that is not a drive log, or no drive log at all; other tables in a folder (the sensor
    logs ``trctl simulate`` writes beside its telemetry) are passed over."""
    from ..io import telemetry as tl
    from ..io.logs import LogError, compressed_size, read_table

    files = _log_files(paths)
    if not files:
        raise LogError("logs: no log files given (folders are searched for .parquet, .csv, .mcap)")
    need = ("time", "odometry", *tl.wheel_fields("f_wheel_rate_ack"))
    sr_sum, sr_n = 0.0, 0
    dist_total = drive_time = 0.0
    bits = dict.fromkeys(MODES, 0.0)
    dist = dict.fromkeys(MODES, 0.0)
    logs = dict.fromkeys(MODES, 0)
    used = 0
    for f, named in files:
        table = read_table(f)
        cols = table.columns
        missing = [k for k in need if k not in cols]
        if missing:
            if not named:  # a folder also holds other tables (the sensor logs beside simulate's output)
                continue
            raise LogError(f"{f}: not a trctl drive log (no {', '.join(missing[:3])}...)")
        used += 1
        try:
            m, n = tl.mean_speed_ratio(cols, return_count=True)
        except KeyError as e:
            raise LogError(f"{f}: {e.args[0]}") from None
        if n:
            sr_sum += m * n
            sr_n += n
        t = np.asarray(cols["time"], dtype=np.float64)
        od = np.asarray(cols["odometry"], dtype=np.float64)
        od = od[np.isfinite(od)]
        d = float(od.max() - od.min()) if od.size else 0.0
        ack = np.nan_to_num(tl.stack_wheels(cols, "f_wheel_rate_ack"))
        moving = (np.abs(ack) > 0).any(axis=1)
        dt = np.diff(t[np.isfinite(t)])
        dt = dt[dt > 0]
        period = float(np.median(dt)) if dt.size else 0.125
        drive_time += int(moving.sum()) * period
        dist_total += d
        active = np.asarray(cols.get("f_trctl_active", np.zeros(t.shape, bool)), dtype=bool)
        mode = "trctl" if moving.any() and active[moving].mean() >= 0.5 else "planar"
        own = {k: v for k, v in cols.items() if k in tl.FIELD_BY_NAME}  # the controller's fields only
        bits[mode] += compressed_size(own) * 8e-6
        dist[mode] += d
        logs[mode] += 1
    if not used:
        raise LogError("logs: no trctl drive log among the files given")
    mbit = {k: bits[k] / dist[k] for k in MODES if logs[k] and dist[k] > 0}
    return LogMeasure(
        files=used, speed_ratio=sr_sum / sr_n if sr_n else math.nan, speed_ratio_samples=sr_n,
        traverse_rate=dist_total / drive_time if drive_time > 0 else math.nan, distance=dist_total,
        driving_time=drive_time, mbit_per_m=mbit, logs=logs,
    )  # fmt: skip
