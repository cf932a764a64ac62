"""Controller parameters: a validated TOML schema with documented defaults (paper Sec. 3, 4.1, 6).

A parameter file has up to three tables, every key optional (a missing key keeps its default)::

    [controller]
    trctl_enabled = true          # false: planar (double-Ackermann) driving, f_trctl_active false
    algorithm = "adaptive"        # "adaptive" | "planar" (forced planar, f_trctl_algorithm 1)
    control_mode = "rate"         # "rate" | "pos" (rates integrated into wheel position targets)
    telem_mode = "world"          # "world" | "rover": which attitude-rate triple telemetry carries
    icr_middle_threshold = 0.5    # m, planar while the ICR is closer than this to a middle wheel (Sec. 3)
    min_arc_length = 0.10         # m, arcs shorter than this are driven planar (Sec. 6)
    rate_filter_tau = 0.25        # s, low-pass time constant of the suspension rates from angles
    max_dt = 1.0                  # s, a gap longer than this resets the rate estimate (flagged)
    control_period = 0.125        # s, the period the controller is called at (8 Hz, Sec. 4.1)
    max_wheel_accel = 0.0         # rad/s^2, bound on a wheel command's rate of change; 0: off
    variant = "trctl"             # "trctl" | "torque_feedback" (Sec. 7.1; trctl.control.torque_feedback)
    velocity_source = "flat_ground"  # "flat_ground" (eq 10) | "measured" (VO fixes, trctl.control.velocity)
    velocity_max_age = 2.0        # s, a measured velocity older than this falls back to eq 10

    [wheelie]                     # Sec. 3 and 6; see trctl.control.wheelie
    enabled = true
    angle_threshold = 0.0873      # rad (5 deg), |rho| onset threshold
    rate_threshold = 0.0175       # rad/s (1 deg/s), |rho_dot| onset threshold, in the lifting sense
    current_threshold = 0.15      # A, the lifted wheel's |current| must be below this
    release_angle = 0.0524        # rad (3 deg), the detection holds while |rho| stays above this
    gain_angle = 2.0              # correction, fraction of the cap per rad of rho
    gain_rate = 4.0               # correction, fraction of the cap per rad/s of rho_dot
    max_correction = 0.5          # largest correction, fraction of the cap

    [torque_feedback]             # Sec. 7.1; used only with variant = "torque_feedback"
    gain = 0.25                   # correction, fraction of the cap per (m g R_w / 6) of torque error
    max_correction = 0.2          # largest correction, fraction of the cap
    filter_tau = 0.5              # s, low-pass time constant of the correction
    mass = 900.0                  # kg, the whole rover (Curiosity-like; set your rover's)
    com_x = 0.0                   # m, centre of mass from O, body axes (user frame)
    com_y = 0.0
    com_z = -0.5
    gravity = 3.71                # m/s^2 (Mars; 9.81 on Earth)
    torque_per_amp = 18.75        # N m/A at the wheel above the no-load current
    no_load_current = 0.05        # A
    objective = "resultant"       # "resultant" (least summed squared contact force) | "traction"

    [timeout]                     # Sec. 6 (Sol 1786)
    enabled = true
    expected_speed_ratio = 0.9    # the flight average was 0.899 (Sec. 4.3)
    margin = 1.3                  # multiplies the expected duration
    pad = 2.0                     # s, added to every step's timeout

Every value has a physical plausibility range (each class's schema below; the table in
``docs/user-guide.md`` §3), wide enough for the JPL Open Source Rover (7.5 cm wheels, loops of 8 Hz
or faster) and for Curiosity (25 cm wheels); a value outside it (a gain of 1e300, a negative length)
raises ``ValueError`` naming the table and key.

The flight values of the wheelie and timeout parameters are not published; these defaults are chosen
conservatively (the detector errs towards suppressing, paper Sec. 6) and the currents are Curiosity-like
(the flight average drive current was about 0.35 A, Table 4). Tune them per rover.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from enum import IntEnum
from pathlib import Path
from typing import Any

__all__ = [
    "Algorithm",
    "Objective",
    "TorqueFeedbackParams",
    "Variant",
    "VelocitySource",
    "ControlMode",
    "ControllerParams",
    "TelemMode",
    "TimeoutParams",
    "WheelieParams",
]


class Algorithm(IntEnum):
    """``f_trctl_algorithm`` (paper Table 1)."""

    ADAPTIVE = 0
    PLANAR = 1


class ControlMode(IntEnum):
    """``f_trctl_control_mode`` (paper Table 1)."""

    RATE = 0
    POS = 1


class TelemMode(IntEnum):
    """``f_trctl_telem_mode`` (paper Table 1): attitude rates in the local-level (WORLD) or body
    (ROVER) frame."""

    WORLD = 0
    ROVER = 1


class Variant(IntEnum):
    """Which rate law drives adaptive samples (``f_trctl_variant``): TRCTL's no-slip rates, or those plus
    the torque-feedback correction of Sec. 7.1 (``trctl.control.torque_feedback``)."""

    TRCTL = 0
    TORQUE_FEEDBACK = 1


class VelocitySource(IntEnum):
    """Where the contact-angle estimate takes the body velocity from (``f_velocity_source``): the
    flat-ground approximation of eq 10, or a measured velocity (``trctl.control.velocity``) while fresh."""

    FLAT_GROUND = 0
    MEASURED = 1


class Objective(IntEnum):
    """The torque-feedback objective: least summed squared resultant contact force, or least traction
    (normal and side forces weighted 1e-3), ``trctl.core.traction``."""

    RESULTANT = 0
    TRACTION = 1


def _check_number(
    source: str, name: str, v: Any, *, lo: float, hi: float = math.inf, lo_open: bool = False
) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{source}: {name} must be a finite number, got {v!r}")
    try:
        v = float(v)  # a 400-digit TOML integer overflows here
    except OverflowError:
        raise ValueError(f"{source}: {name} must be a finite number, got an integer too large") from None
    if not math.isfinite(v):
        raise ValueError(f"{source}: {name} must be a finite number, got {v!r}")
    if v < lo or (lo_open and v == lo) or v > hi:
        rng = f"{'(' if lo_open else '['}{lo}, {hi}]"
        raise ValueError(f"{source}: {name} must lie in {rng}, got {v!r}")
    return v


def _check_bool(source: str, name: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise ValueError(f"{source}: {name} must be true or false, got {v!r}")
    return v


def _check_enum(source: str, name: str, v: Any, enum: type[IntEnum]) -> IntEnum:
    if isinstance(v, enum):
        return v
    choices = [m.name.lower() for m in enum]
    if not isinstance(v, str) or v.strip().lower() not in choices:
        raise ValueError(f"{source}: {name} must be one of {choices}, got {v!r}")
    return enum[v.strip().upper()]


# name -> (kind, lower bound, lower bound open, upper bound); kinds: "bool", "num", or an IntEnum
_Spec = tuple[Any, float, bool, float]


def _validate(cls: type, data: dict[str, Any], source: str, spec: dict[str, _Spec]) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise ValueError(f"{source}: must be a table, got {type(data).__name__}")
    unknown = sorted(set(data) - set(spec))
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {unknown}; known keys are {sorted(spec)}")
    out: dict[str, Any] = {}
    for k, v in data.items():
        kind, lo, lo_open, hi = spec[k]
        if kind == "bool":
            out[k] = _check_bool(source, k, v)
        elif kind == "num":
            out[k] = _check_number(source, k, v, lo=lo, hi=hi, lo_open=lo_open)
        else:
            out[k] = _check_enum(source, k, v, kind)
    return out


@dataclass(frozen=True)
class WheelieParams:
    """Wheelie detection and suppression (paper Sec. 3, 6; ``trctl.control.wheelie``). Units: rad, rad/s, A;
    gains and ``max_correction`` are fractions of the wheel-rate cap."""

    enabled: bool = True
    angle_threshold: float = math.radians(5.0)
    rate_threshold: float = math.radians(1.0)
    current_threshold: float = 0.15
    release_angle: float = math.radians(3.0)
    gain_angle: float = 2.0
    gain_rate: float = 4.0
    max_correction: float = 0.5

    _SPEC = {
        "enabled": ("bool", 0, False, 0),
        "angle_threshold": ("num", 0.0, True, 1.0),  # rad: beyond any bogie's travel
        "rate_threshold": ("num", 0.0, False, 20.0),  # rad/s: the fastest rover's rate_limit
        "current_threshold": ("num", 0.0, True, 100.0),  # A
        "release_angle": ("num", 0.0, False, 1.0),  # rad
        "gain_angle": ("num", 0.0, False, 100.0),  # fraction of the cap per rad
        "gain_rate": ("num", 0.0, False, 100.0),  # fraction of the cap per rad/s
        "max_correction": ("num", 0.0, False, 1.0),
    }

    def __post_init__(self) -> None:
        v = _validate(type(self), asdict(self), "wheelie", self._SPEC)
        if v["release_angle"] > v["angle_threshold"]:
            raise ValueError("wheelie: release_angle must not exceed angle_threshold (it is the hysteresis)")


@dataclass(frozen=True)
class TimeoutParams:
    """Drive-step timeout (paper Sec. 6): ``margin * length / (planar speed * expected_speed_ratio)
    + pad`` seconds (``trctl.control.step.step_timeout``)."""

    enabled: bool = True
    expected_speed_ratio: float = 0.9
    margin: float = 1.3
    pad: float = 2.0

    _SPEC = {
        "enabled": ("bool", 0, False, 0),
        "expected_speed_ratio": ("num", 0.05, False, 1.0),  # below 0.05 no timeout would ever fire
        "margin": ("num", 1.0, False, 10.0),
        "pad": ("num", 0.0, False, 3600.0),  # s
    }

    def __post_init__(self) -> None:
        _validate(type(self), asdict(self), "timeout", self._SPEC)


@dataclass(frozen=True)
class TorqueFeedbackParams:
    """The torque-feedback correction (paper Sec. 7.1; ``trctl.control.torque_feedback``): ``gain``,
    ``max_correction`` (fractions of the cap), ``filter_tau`` (s), the rover's ``mass`` (kg), centre of
    mass ``com_x``, ``com_y``, ``com_z`` (m from O, body axes), ``gravity`` (m/s^2), the motor model's
    ``torque_per_amp`` (N m/A at the wheel) and ``no_load_current`` (A), and the ``objective``."""

    gain: float = 0.25
    max_correction: float = 0.2
    filter_tau: float = 0.5
    mass: float = 900.0
    com_x: float = 0.0
    com_y: float = 0.0
    com_z: float = -0.5
    gravity: float = 3.71
    torque_per_amp: float = 18.75
    no_load_current: float = 0.05
    objective: Objective = Objective.RESULTANT

    _SPEC = {
        "gain": ("num", 0.0, False, 100.0),
        "max_correction": ("num", 0.0, False, 1.0),
        "filter_tau": ("num", 0.0, False, 60.0),  # s
        "mass": ("num", 0.1, False, 1e5),  # kg: a toy rover to a crewed one
        "com_x": ("num", -5.0, False, 5.0),  # m
        "com_y": ("num", -5.0, False, 5.0),
        "com_z": ("num", -5.0, False, 5.0),
        "gravity": ("num", 0.1, False, 30.0),  # m/s^2
        "torque_per_amp": ("num", 0.0, True, 1e4),  # N m/A
        "no_load_current": ("num", 0.0, False, 100.0),  # A
        "objective": (Objective, 0, False, 0),
    }

    def __post_init__(self) -> None:
        for k, v in _validate(type(self), asdict(self), "torque_feedback", self._SPEC).items():
            object.__setattr__(self, k, v)

    @property
    def weights(self) -> tuple[float, float, float]:
        """``(w_T, w_N, w_S)`` of ``trctl.core.traction.quasi_static_forces`` for the objective."""
        return (1.0, 1.0, 1.0) if self.objective == Objective.RESULTANT else (1.0, 1e-3, 1e-3)


@dataclass(frozen=True)
class ControllerParams:
    """All parameters of ``trctl.Controller`` (module docstring for the TOML layout, defaults, units).

    ``trctl_enabled`` (false: planar driving), ``algorithm`` (adaptive / planar), ``control_mode``
    (rate / pos), ``telem_mode`` (world / rover attitude rates), ``icr_middle_threshold`` (m, Sec. 3),
    ``min_arc_length`` (m, Sec. 6), ``rate_filter_tau`` (s), ``max_dt`` (s, the longest interval that
    is not a gap), ``control_period`` (s, the loop's period: the step clock counts cycles of it),
    ``max_wheel_accel`` (rad/s^2, 0 off: the bound on a command's rate of change), ``variant`` (trctl /
    torque_feedback, Sec. 7.1), ``velocity_source`` (flat_ground eq 10 / measured), ``velocity_max_age``
    (s, the oldest usable velocity fix), ``wheelie`` (``WheelieParams``), ``timeout``
    (``TimeoutParams``) and ``torque_feedback`` (``TorqueFeedbackParams``). Every number is checked
    against its plausibility range (``_SPEC``)."""

    trctl_enabled: bool = True
    algorithm: Algorithm = Algorithm.ADAPTIVE
    control_mode: ControlMode = ControlMode.RATE
    telem_mode: TelemMode = TelemMode.WORLD
    icr_middle_threshold: float = 0.5
    min_arc_length: float = 0.10
    rate_filter_tau: float = 0.25
    max_dt: float = 1.0
    control_period: float = 0.125
    max_wheel_accel: float = 0.0
    variant: Variant = Variant.TRCTL
    velocity_source: VelocitySource = VelocitySource.FLAT_GROUND
    velocity_max_age: float = 2.0
    wheelie: WheelieParams = field(default_factory=WheelieParams)
    timeout: TimeoutParams = field(default_factory=TimeoutParams)
    torque_feedback: TorqueFeedbackParams = field(default_factory=TorqueFeedbackParams)

    _SPEC = {
        "trctl_enabled": ("bool", 0, False, 0),
        "algorithm": (Algorithm, 0, False, 0),
        "control_mode": (ControlMode, 0, False, 0),
        "telem_mode": (TelemMode, 0, False, 0),
        "icr_middle_threshold": ("num", 0.0, False, 5.0),  # m
        "min_arc_length": ("num", 0.0, False, 5.0),  # m
        "rate_filter_tau": ("num", 0.0, False, 10.0),  # s
        "max_dt": ("num", 0.0, True, 60.0),  # s
        "control_period": ("num", 0.01, False, 1.0),  # s: 1 to 100 Hz
        "max_wheel_accel": ("num", 0.0, False, 1000.0),  # rad/s^2, 0 off
        "variant": (Variant, 0, False, 0),
        "velocity_source": (VelocitySource, 0, False, 0),
        "velocity_max_age": ("num", 0.0, True, 3600.0),  # s
    }

    def __post_init__(self) -> None:
        own = {f.name: getattr(self, f.name) for f in fields(self) if f.name in self._SPEC}
        for k, v in _validate(type(self), own, "controller", self._SPEC).items():
            object.__setattr__(self, k, v)
        if self.max_dt < self.control_period:
            raise ValueError(
                f"controller: max_dt ({self.max_dt} s) must not be shorter than control_period "
                f"({self.control_period} s): every cycle would be a gap"
            )
        if not isinstance(self.wheelie, WheelieParams) or not isinstance(self.timeout, TimeoutParams):
            raise ValueError("controller: wheelie and timeout must be WheelieParams and TimeoutParams")
        if not isinstance(self.torque_feedback, TorqueFeedbackParams):
            raise ValueError("controller: torque_feedback must be TorqueFeedbackParams")

    # ------------------------------------------------------------------ TOML
    def to_dict(self) -> dict[str, Any]:
        """The three TOML tables, enums as lower-case names."""
        c = {k: getattr(self, k) for k in self._SPEC}
        for k, v in c.items():
            if isinstance(v, IntEnum):
                c[k] = v.name.lower()
        tf = asdict(self.torque_feedback)
        tf["objective"] = self.torque_feedback.objective.name.lower()
        return {"controller": c, "wheelie": asdict(self.wheelie), "timeout": asdict(self.timeout),
                "torque_feedback": tf}  # fmt: skip

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "parameters") -> ControllerParams:
        """Build from the TOML tables; unknown tables or keys and ill-typed or out-of-range values raise
        ``ValueError`` naming the file and key."""
        if not isinstance(data, dict):
            raise ValueError(f"{source}: must be a mapping of tables")
        unknown = sorted(set(data) - {"controller", "wheelie", "timeout", "torque_feedback"})
        if unknown:
            known = "controller, wheelie, timeout, torque_feedback"
            raise ValueError(f"{source}: unknown table(s) {unknown}; known are {known}")
        try:
            c = _validate(cls, data.get("controller", {}), "controller", cls._SPEC)
            w = _validate(WheelieParams, data.get("wheelie", {}), "wheelie", WheelieParams._SPEC)
            t = _validate(TimeoutParams, data.get("timeout", {}), "timeout", TimeoutParams._SPEC)
            tf_spec = TorqueFeedbackParams._SPEC
            tf = _validate(TorqueFeedbackParams, data.get("torque_feedback", {}), "torque_feedback", tf_spec)
            return cls(**c, wheelie=WheelieParams(**w), timeout=TimeoutParams(**t),
                       torque_feedback=TorqueFeedbackParams(**tf))  # fmt: skip
        except ValueError as e:
            raise ValueError(f"{source}: {e}") from None

    @classmethod
    def load(cls, path: str | Path) -> ControllerParams:
        """Load a parameter TOML file (module docstring); errors raise ``ValueError`` naming the file."""
        from ..core.config import load_config, reported

        p = Path(path)
        data = load_config(p, "parameter")
        with reported(p, "parameter"):
            return cls.from_dict(data, source=str(p))
        raise AssertionError("unreachable")  # reported() re-raises; for type checkers

    def save(self, path: str | Path) -> None:
        import tomli_w

        Path(path).write_text(tomli_w.dumps(self.to_dict()))
