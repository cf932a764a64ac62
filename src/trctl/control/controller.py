"""The 8 Hz TRCTL controller: a thin stateful shell around the pure core (paper Sec. 3, 4.1, 4.3, 6).

``Controller.step(sample)`` runs once per control cycle. It keeps only what must persist between
cycles: the last good contact angle of every wheel (a wheel whose estimate fails holds it), the
suspension-rate filter, the POS integrator, the wheelie detector, the drive-step clock and odometry.
The mathematics is the core's: each cycle calls ``trctl.sample.SampleSolver`` — the one-sample path of
``trctl.contact_angles`` (with the last good angles as its fallback) and, on adaptive steps,
``trctl.wheel_rates``, proven equal to them — and planar steps take ``trctl.planar_rates``. Whether a
sample is fit to drive TRCTL is the core's own rule (``trctl.contact.input_valid``), which the solver
reports with the angles.

Modes and fallbacks, each flagged in the telemetry record (``docs/user-guide.md`` §3):

- TRCTL disabled (``trctl_enabled = false``): planar rates, ``f_trctl_active`` false.
- Idle cycles (no step, or the step done or timed out) command zero rates with ``f_trctl_active`` false;
  ``f_trctl_algorithm`` keeps the algorithm in force (the step's while it is still commanded, else the
  configured one), so counts of ADAPTIVE/PLANAR samples must be taken over active samples (as
  ``trctl info`` and ``trctl.telemetry.mean_speed_ratio`` do).
- ``f_trctl_algorithm`` PLANAR for the whole step when forced by ``algorithm = "planar"``, for a turn in
  place, an arc shorter than ``min_arc_length`` (10 cm, Sec. 6), or an ICR closer than
  ``icr_middle_threshold`` (0.5 m, Sec. 3) to a middle wheel's vertical axis; PLANAR for one sample when
  the core falls back (bad input of any wheel, no valid candidate).
- A wheel whose contact angle cannot be estimated (``f_contact_fail_*``) keeps its last good angle and
  TRCTL goes on: the other wheels are not touched. A sample whose state inputs are bad (non-finite, out
  of range, implausible rates) cannot give a consistent body motion, so all six wheels take the planar
  rates for that sample (``f_rate_fail_*`` on the wheels concerned, ``f_input_fault``): planar is the
  one motion known to be consistent, and mixing one planar wheel with five TRCTL wheels would make them
  fight.
- Implausible rates: the core rejects |omega|, |beta_dot|, |rho_dot| beyond the rover's
  ``RoverGeometry.rate_limit`` (2 rad/s for Curiosity, 20 rad/s for the faster OSR); the same check
  raises the flag.
- Repeated, backward or non-finite timestamps: no rate update and no integration for that sample (the
  last rate estimate is reused), ``f_input_fault``. A gap over ``max_dt`` resets the rate estimates to 0
  (flagged); dropped samples below it are handled by the actual dt.
- Drive-step timeout (Sec. 6): exceeding ``step_timeout`` stops the step (``f_fault_timeout``, zero
  rates until the next step).

Suspension rates (Sec. 5 "calculated rates"): when a sample carries no measured rate (NaN), it is the
backward difference of the angle, low-passed with a first-order filter ``est += a (diff - est)``,
``a = dt / (tau + dt)`` (``rate_filter_tau``; 0 gives the raw difference). Measured rates are used
as given when finite.

Speed: ``benchmarks/bench_controller.py`` measures ``step`` beside the bare one-sample core call; the
speed ratio uses ``scalar_speed_ratio``, a scalar twin of ``trctl.telemetry.speed_ratio`` (about 3 us against
40 us on a (1, 6) array), proven equal in the tests.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..core import frames
from ..core.ackermann import check_steering, planar_rates
from ..core.geometry import RoverGeometry
from ..core.rotations import world_rates
from ..core.sample import SampleSolver
from ..core.state import DriveCommand
from ..io.telemetry import FIELDS, empty_record, wheel_fields
from .params import Algorithm, ControllerParams, ControlMode, TelemMode
from .wheelie import WheelieSuppressor

__all__ = [
    "Controller",
    "ControllerOutput",
    "ControllerSample",
    "DriveStep",
    "TELEMETRY_FIELDS",
    "planar_reason",
    "step_timeout",
]

#: Nominal control period (8 Hz, Sec. 4.1); POS targets look one period ahead.
DT_NOMINAL = 0.125
_NAN = math.nan
_NAN6 = (_NAN,) * 6  # RATE mode: no wheel position targets
_NAN6_ARRAY = np.full(6, _NAN)


# ---------------------------------------------------------------------------------------------- inputs
@dataclass(frozen=True)
class DriveStep:
    """One drive primitive (conventions §6): signed ``length`` L (m, sign = direction of travel) and
    ``delta_heading`` dh (rad, > 0 turns right). The radius is ``L / dh`` (inf when dh = 0); L = 0 with
    dh != 0 is a turn in place. The step ends when the odometry (the heading change for a turn in
    place) reaches |L| (|dh|). ``step_id`` tells two otherwise equal consecutive steps apart."""

    length: float
    delta_heading: float = 0.0
    step_id: int = 0

    def __post_init__(self) -> None:
        L, dh = float(self.length), float(self.delta_heading)
        if not (math.isfinite(L) and math.isfinite(dh)):
            raise ValueError(f"drive step: length and delta_heading must be finite, got {L!r}, {dh!r}")
        if L == 0.0 and dh == 0.0:
            raise ValueError("drive step: length and delta_heading are both 0; nothing to drive")
        object.__setattr__(self, "length", L)
        object.__setattr__(self, "delta_heading", dh)
        object.__setattr__(self, "step_id", int(self.step_id))

    @classmethod
    def arc(cls, length: float, delta_heading: float = 0.0, step_id: int = 0) -> DriveStep:
        return cls(length, delta_heading, step_id)

    @classmethod
    def with_radius(cls, radius: float, length: float, step_id: int = 0) -> DriveStep:
        """An arc of signed turn ``radius`` (m, inf straight) and signed ``length`` (m)."""
        r = float(radius)
        if math.isnan(r) or r == 0.0:
            raise ValueError(f"drive step: radius must be non-zero (use turn_in_place), got {radius!r}")
        return cls(length, 0.0 if math.isinf(r) else float(length) / r, step_id)

    @classmethod
    def turn_in_place(cls, delta_heading: float, step_id: int = 0) -> DriveStep:
        return cls(0.0, delta_heading, step_id)

    @property
    def is_turn_in_place(self) -> bool:
        return self.length == 0.0

    # cached (the instance is frozen): the telemetry record reads radius and direction every cycle
    @cached_property
    def radius(self) -> float:
        if self.is_turn_in_place:
            return 0.0
        return math.inf if self.delta_heading == 0.0 else self.length / self.delta_heading

    @cached_property
    def direction(self) -> int:
        v = self.delta_heading if self.is_turn_in_place else self.length
        return 1 if v > 0 else -1

    def command(self) -> DriveCommand:
        return DriveCommand(self.radius, self.direction)


@dataclass(frozen=True)
class ControllerSample:
    """The inputs of one control cycle, user frame (conventions §4, §10).

    - ``time`` s; ``omega`` (3,) body attitude rates, rad/s; ``roll``, ``pitch``, ``yaw`` rad;
    - ``beta`` rad and ``rho`` (2,) (left, right) rad; ``beta_dot`` and ``rho_dot`` measured rates, rad/s,
      NaN (the default) when not measured: the controller computes them from the angles;
    - ``steer`` (6,) measured steering angles, rad; ``current`` (6,) drive currents, A;
    - ``step``: the active drive primitive, ``None`` when not driving.
    """

    time: float
    omega: Sequence[float] = (0.0, 0.0, 0.0)
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    beta: float = 0.0
    rho: Sequence[float] = (0.0, 0.0)
    beta_dot: float = _NAN
    rho_dot: Sequence[float] = (_NAN, _NAN)
    steer: Sequence[float] = (0.0,) * 6
    current: Sequence[float] = (0.0,) * 6
    step: DriveStep | None = None


@dataclass(frozen=True)
class ControllerOutput:
    """The result of one control cycle (user frame).

    ``theta_dot`` (6,) wheel-rate commands, rad/s, within the cap; ``steer_cmd`` (6,) corner steering
    targets, rad; ``wheel_pos_cmd`` (6,) POS-mode wheel position targets, rad (NaN in RATE mode);
    ``algorithm``, ``control_mode``; ``active`` (TRCTL commanding a drive step this cycle);
    ``driving`` (a step is being driven, TRCTL or not); ``step_done``; ``fault_timeout``, ``input_fault``
    and ``fault`` (a description, '' when none); ``telemetry``: the record of this cycle
    (``TELEMETRY_FIELDS``)."""

    theta_dot: np.ndarray
    steer_cmd: np.ndarray
    wheel_pos_cmd: np.ndarray
    algorithm: Algorithm
    control_mode: ControlMode
    active: bool
    driving: bool
    step_done: bool
    fault_timeout: bool
    input_fault: bool
    fault: str
    telemetry: dict[str, float | int | bool] = field(repr=False)


# ---------------------------------------------------------------------------------------------- helpers
def step_timeout(geom: RoverGeometry, step: DriveStep, params: ControllerParams) -> float:
    """The timeout of a drive step, s (Sec. 6): the time the planar drive would take at the cap, over
    the expected speed ratio (1 for a turn in place, always planar), times the margin, plus the pad.

    With Curiosity's preset cap (4 cm/s) a straight 1 m step gets 1.3 * 25 / 0.9 + 2 = 38.1 s."""
    tp = params.timeout
    p = planar_rates(geom, step.command())
    if step.is_turn_in_place:
        expected = abs(step.delta_heading) / abs(p.omega_z)
    else:
        expected = abs(step.length) / abs(p.xdot) / tp.expected_speed_ratio
    return tp.margin * expected + tp.pad


def planar_reason(geom: RoverGeometry, step: DriveStep, params: ControllerParams) -> str:
    """Why a step is driven planar as a whole ('' if it is not): the rules of Sec. 3 and 6."""
    if not params.trctl_enabled:
        return "trctl disabled"
    if params.algorithm == Algorithm.PLANAR:
        return "algorithm planar"
    if step.is_turn_in_place:
        return "turn in place"
    if abs(step.length) < params.min_arc_length:
        return f"arc shorter than {params.min_arc_length} m"
    r = step.radius
    if not math.isinf(r):
        mid = geom.user_wheel_positions[[2, 3]]
        d = float(np.hypot(mid[:, 0], r - mid[:, 1]).min())
        if d < params.icr_middle_threshold:
            return f"ICR {d:.3f} m from a middle wheel"
    return ""


def scalar_speed_ratio(td: list[float], ref: list[float]) -> float:
    """Sec. 4.3 for one sample, unclipped: per wheel |commanded| / |planar|, the slowest commanded wheel
    dropped (a zero planar speed counts as slowest), the median of the other five. The scalar twin of
    ``trctl.telemetry.speed_ratio`` (same tie and zero rules; checked in tests)."""
    slowness, ratios = [], []
    for i in range(6):  # indexing six items is cheaper than zip(..., strict=True)
        a, b = abs(td[i]), abs(ref[i])
        if b == 0.0:
            slowness.append(-1.0)
            ratios.append(1.0 if a == 0.0 else math.inf)
        else:
            slowness.append(a)
            ratios.append(a / b)
    del ratios[slowness.index(min(slowness))]  # the first of equally slow wheels, like a stable sort
    ratios.sort()
    return ratios[2]


# ---------------------------------------------------------------------------------------------- telemetry
#: Every key of a telemetry record, in order: the names of ``trctl.telemetry.FIELDS`` (the one schema).
TELEMETRY_FIELDS: tuple[str, ...] = tuple(f.name for f in FIELDS)

_W = wheel_fields  # the six columns of a per-wheel prefix in trctl's wheel order (LF, RF, LM, RM, LR, RR)
_W_TD, _W_CMD, _W_ACK = _W("f_theta_dot_cmd"), _W("f_wheel_rate_cmd"), _W("f_wheel_rate_ack")

#: The fields ``Controller._record`` fills, in the order it builds their values.
_BUILT: tuple[str, ...] = (
    "time", "step_id", "f_trctl_active", "f_trctl_algorithm", "f_trctl_control_mode", "f_trctl_telem_mode",
    "f_trctl_speed_ratio", "f_differential_rate", "f_bogie_l_rate", "f_bogie_r_rate",
    "f_wheelie_lm", "f_wheelie_lr", "f_wheelie_rm", "f_wheelie_rr",
    "f_world_x_rate", "f_world_y_rate", "f_world_z_rate",
    "f_rover_x_rate", "f_rover_y_rate", "f_rover_z_rate",
    *_W("f_contact_angle"), *_W_TD, *_W_CMD, *_W_ACK, *_W("f_contact_fail"), *_W("f_rate_fail"),
    "cmd_radius", "cmd_direction", "xdot_cmd", "zdot_cmd", "omega_z_cmd", "odometry", "limiting_wheel",
    "f_fault_timeout", "f_input_fault", "roll", "pitch", "yaw", "differential", "bogie_l", "bogie_r",
    *_W("steer"), *_W("steer_cmd"), *_W("current"), *_W("wheel_pos_cmd"),
)  # fmt: skip


def _record_template() -> dict[str, float | int | bool]:
    """A record of defaults in ``TELEMETRY_FIELDS`` order. Each cycle copies it and writes the ``_BUILT``
    values by name: a copied dict keeps its keys' order and needs no resizing, so this is cheaper than
    building a fresh 100-key dict in schema order (this runs at 8 Hz)."""
    unknown = sorted(set(_BUILT) - set(TELEMETRY_FIELDS))
    if unknown or len(set(_BUILT)) != len(_BUILT):
        raise RuntimeError(f"controller telemetry: not in trctl.telemetry.FIELDS or repeated: {unknown}")
    return {f.name: f.default for f in FIELDS}


_TEMPLATE = _record_template()


def _f(x: object) -> float:
    try:
        return float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return _NAN


def _fseq(x: object, n: int) -> list[float]:
    """A length-n list of floats from whatever came in; malformed entries become NaN (flagged)."""
    try:
        v = list(map(float, x))  # type: ignore[call-overload]
    except (TypeError, ValueError):
        return [_NAN] * n
    return v if len(v) == n else [_NAN] * n


# ---------------------------------------------------------------------------------------------- controller
class Controller:
    """The 8 Hz TRCTL control loop for one rover (module docstring for modes, fallbacks and filters).

    ``step`` never raises: a bad sample or command gives a flagged, safe output (planar or zero rates).
    ``start_step`` is the command-acceptance check and raises ``ValueError`` for an undrivable step.
    """

    def __init__(self, geom: RoverGeometry, params: ControllerParams | None = None) -> None:
        self.geom = geom
        self.params = params if params is not None else ControllerParams()
        self._solver = SampleSolver(geom)
        self.cap = geom.theta_dot_max
        self._angle_limits = (geom.beta_limit, geom.rho_limit, geom.rho_limit)  # beta, rho_l, rho_r
        self.internal_errors = 0
        self.reset()

    # -------------------------------------------------------------- state
    def reset(self) -> None:
        """Forget every cycle-to-cycle state (new drive)."""
        self._eta_good = [0.0] * 6
        self._t_last = _NAN
        self._ang_last = [_NAN, _NAN, _NAN]  # beta, rho_l, rho_r: last valid angle and its time
        self._ang_t = [_NAN, _NAN, _NAN]
        self._rate_est = [0.0, 0.0, 0.0]
        self._wheelie = WheelieSuppressor(self.params.wheelie)
        self._pos = [0.0] * 6
        self._td_prev = [0.0] * 6
        self._xdot_prev = 0.0
        self._wz_prev = 0.0
        self.odometry = 0.0
        self._step: DriveStep | None = None
        self._step_planar = ""
        self._step_reject = ""
        self._cmd: DriveCommand | None = None
        self._planar_motion = (0.0, 0.0, -1)  # the step's planar xdot, omega_z, fastest wheel
        self._steer_cmd = [0.0] * 6
        self._ack = [0.0] * 6
        self._timeout = math.inf
        self._elapsed = 0.0
        self._step_odo = 0.0
        self._step_heading = 0.0
        self._done = False
        self._fault_timeout = False

    def start_step(self, step: DriveStep) -> None:
        """Accept a new drive step (command acceptance): raises ``ValueError`` if the rover cannot drive
        it (steering beyond limits, ICR on a wheel). ``step`` with a new ``sample.step`` calls the same
        check and flags instead of raising."""
        if not isinstance(step, DriveStep):
            raise ValueError(f"drive step: not a valid DriveStep ({step})")
        cmd = step.command()
        check_steering(self.geom, cmd)
        p = planar_rates(self.geom, cmd)  # raises for an ICR on a wheel centre
        self._step, self._cmd = step, cmd
        self._step_reject = ""
        self._step_planar = planar_reason(self.geom, step, self.params)
        self._steer_cmd = [float(v) for v in p.psi]
        self._ack = [float(v) for v in p.theta_dot]
        self._planar_motion = (float(p.xdot), float(p.omega_z), int(np.argmax(np.abs(p.theta_dot))))
        tp = self.params.timeout
        self._timeout = (
            step_timeout(self.geom, step, self.params)
            if (tp.enabled and self.params.trctl_enabled)
            else math.inf
        )
        self._elapsed = self._step_odo = self._step_heading = 0.0
        self._done = self._fault_timeout = False
        self._td_prev = [0.0] * 6
        self._xdot_prev = self._wz_prev = 0.0
        self._wheelie.reset()

    @property
    def timeout(self) -> float:
        """The active step's timeout, s (inf when none or disabled)."""
        return self._timeout

    # -------------------------------------------------------------- the cycle
    def step(self, sample: ControllerSample) -> ControllerOutput:
        """One control cycle. Never raises; see the module docstring for every fallback."""
        try:
            return self._cycle(sample)
        except Exception as e:  # last line of defence: stop the wheels, flag, keep the loop alive
            self.internal_errors += 1
            return self._stopped(sample, f"internal error: {type(e).__name__}: {e}")

    def _new_step(self, step: object) -> str:
        try:
            self.start_step(step)  # type: ignore[arg-type]
            return ""
        except (ValueError, TypeError) as e:
            self._step = step if isinstance(step, DriveStep) else None
            self._step_reject = f"command rejected: {e}"
            self._step_planar = ""  # nothing of a rejected step is in force
            self._cmd = None
            self._steer_cmd, self._ack = [0.0] * 6, [0.0] * 6
            self._timeout = math.inf
            return self._step_reject

    def _rates_from_angles(self, t: float, dt_ok: bool, gap: bool, angles, measured) -> list[float]:
        """Suspension rates: measured where finite, else the filtered backward difference."""
        tau, max_dt = self.params.rate_filter_tau, self.params.max_dt
        est, last, last_t = self._rate_est, self._ang_last, self._ang_t  # updated in place
        isfinite = math.isfinite
        out = [0.0, 0.0, 0.0]
        for j, lim in enumerate(self._angle_limits):
            a, m = angles[j], measured[j]
            valid = isfinite(a) and abs(a) <= lim
            measured_ok = isfinite(m)
            if measured_ok:
                est[j] = m
            elif valid and dt_ok:
                t0 = last_t[j]
                h = t - t0 if isfinite(t0) else _NAN
                if isfinite(h) and 0.0 < h <= max_dt:
                    diff = (a - last[j]) / h
                    est[j] += (h / (tau + h)) * (diff - est[j])
                elif gap or (isfinite(h) and h > max_dt):
                    est[j] = 0.0
            if valid and dt_ok:
                last[j], last_t[j] = a, t
            out[j] = est[j] if measured_ok or valid else _NAN
        return out

    def _cycle(self, s: ControllerSample) -> ControllerOutput:
        P = self.params
        faults: list[str] = []
        t = _f(s.time)
        omega = _fseq(s.omega, 3)
        rho = _fseq(s.rho, 2)
        rho_m = _fseq(s.rho_dot, 2)
        steer = _fseq(s.steer, 6)
        current = _fseq(s.current, 6)
        beta, beta_m = _f(s.beta), _f(s.beta_dot)
        roll, pitch, yaw = _f(s.roll), _f(s.pitch), _f(s.yaw)

        # ---- time
        t_last = self._t_last
        dt_ok, gap, dt_int = False, False, 0.0
        if not math.isfinite(t):
            faults.append("non-finite time")
        elif not math.isfinite(t_last):
            dt_ok = True  # first sample: nothing to integrate yet
        elif t <= t_last:
            faults.append("repeated or backward time")
        else:
            dt_ok = True
            dt_int = t - t_last
            if dt_int > P.max_dt:
                gap = True
                faults.append(f"time gap {dt_int:.3g} s")
                dt_int = P.max_dt
        if dt_ok:
            self._t_last = t

        # ---- suspension rates (measured or from angles), plausibility of all rates
        meas = (beta_m, rho_m[0], rho_m[1])
        if any(map(math.isinf, meas)):
            faults.append("infinite measured rate (the rate from the angles is used)")
        bd, r1d, r2d = self._rates_from_angles(t, dt_ok, gap, (beta, rho[0], rho[1]), meas)
        # (roll + pitch + yaw) * 0.0 is NaN exactly when an angle is not finite (or they overflow)
        if not (all(map(math.isfinite, current)) and (roll + pitch + yaw) * 0.0 == 0.0):
            faults.append("non-finite current or attitude")

        # ---- odometry and step clock: the previous command held over the elapsed interval
        ds = abs(self._xdot_prev) * dt_int
        self.odometry += ds
        self._step_odo += ds
        self._step_heading += abs(self._wz_prev) * dt_int
        pos_mode = P.control_mode == ControlMode.POS
        if pos_mode:  # only POS mode has wheel position targets (RATE mode reports NaN)
            self._pos = [self._pos[i] + self._td_prev[i] * dt_int for i in range(6)]

        # ---- drive step management
        step = s.step
        if step is None:
            if self._step is not None:
                self._step = None
                self._cmd = None
                self._timeout = math.inf
                self._ack = [0.0] * 6
                self._step_reject = self._step_planar = ""  # idle: the configured algorithm is in force
                self._done = self._fault_timeout = False
        elif step is not self._step and step != self._step:
            r = self._new_step(step)
            if r:
                faults.append(r)
        elif self._step_reject:
            faults.append(self._step_reject)
        driving = self._cmd is not None and not self._done and not self._fault_timeout
        if driving and self._step is not None:
            st = self._step
            if st.is_turn_in_place:
                self._done = self._step_heading >= abs(st.delta_heading)
            else:
                self._done = self._step_odo >= abs(st.length)
            if not self._done and dt_ok and self._cmd is not None:
                self._elapsed += dt_int
                if self._elapsed > self._timeout:
                    self._fault_timeout = True
            driving = not self._done and not self._fault_timeout
        # the core decides whether the sample is fit for TRCTL (finite, angles and rates within the
        # geometry's limits, |psi| < 90 deg) and estimates the contact angles in the same call; every
        # wheel whose estimate fails holds its last good angle (the fallback)
        adaptive_step = not self._step_planar
        res = self._solver.solve(
            self._cmd if driving else None,
            omega,
            beta,
            bd,
            rho,
            (r1d, r2d),
            steer,
            self._eta_good,
            rates=adaptive_step,
        )
        state_ok = all(res.inputs_valid.tolist())  # a Python list: numpy's .all() costs more on six
        if not state_ok:
            faults.append("bad state input")
        input_fault = bool(faults)
        if self._fault_timeout:
            faults.append(f"drive-step timeout ({self._timeout:.2f} s)")

        # ---- rates
        enabled = P.trctl_enabled
        wheelie = [False] * 4
        if driving and self._cmd is not None:
            eta, cfail = res.eta.tolist(), res.contact_failed.tolist()
            good = self._eta_good
            self._eta_good = [good[i] if cfail[i] else eta[i] for i in range(6)]  # a failed wheel holds
            if adaptive_step:
                td, rfail = res.theta_dot.tolist(), res.rate_failed.tolist()
                kx, kz, kw = res.xdot, res.zdot, res.omega_z
                limiting, core_fallback = res.limiting_wheel, res.fallback
            else:  # planar step: the step's planar rates (start_step); nothing of the rate solve can fail
                td, rfail = list(self._ack), [False] * 6
                kx, kw, limiting = self._planar_motion
                kz, core_fallback = 0.0, True
            algorithm = Algorithm.ADAPTIVE if (adaptive_step and not core_fallback) else Algorithm.PLANAR
            f = 1.0
            if enabled and state_ok:  # never act on a bogie angle that is not to be trusted
                td, wheelie, f = self._suppress(rho, (r1d, r2d), current, td)
            elif enabled:
                self._wheelie.reset()
            xdot, zdot, wz = kx * f, kz * f, kw * f  # f < 1: the cap slowed all six
            # within the cap; conditionals cost a fifth of max/min calls (a NaN would go to +cap either way)
            cap = self.cap
            td = [-cap if v < -cap else (v if v <= cap else cap) for v in td]
            ack = self._ack
        else:  # not driving: the algorithm in force (the step's while it is still commanded, done or
            # timed out; with no step the configured one); f_trctl_active false marks the sample idle
            algorithm = Algorithm.PLANAR if (not enabled or self._step_planar) else P.algorithm
            td = [0.0] * 6
            xdot = zdot = wz = 0.0
            eta = list(self._eta_good)
            cfail = rfail = [False] * 6
            limiting = -1
            ack = [0.0] * 6
        self._td_prev, self._xdot_prev, self._wz_prev = td, xdot, wz
        active = enabled and driving

        if pos_mode:
            pos_out = [self._pos[i] + td[i] * DT_NOMINAL for i in range(6)]
            pos_arr = np.array(pos_out)
        else:
            pos_out, pos_arr = _NAN6, _NAN6_ARRAY.copy()  # a copy: faster than np.array of a list
        sr = scalar_speed_ratio(td, ack) if driving else 0.0
        fault = "; ".join(faults)
        rec = self._record(
            t, s, active, algorithm, sr, (bd, r1d, r2d), wheelie, omega, roll, pitch, yaw, eta, td, ack,
            cfail, rfail, xdot, zdot, wz, limiting, input_fault, beta, rho, steer, current, pos_out,
        )  # fmt: skip
        return ControllerOutput(
            theta_dot=np.array(td), steer_cmd=np.array(self._steer_cmd), wheel_pos_cmd=pos_arr,
            algorithm=algorithm, control_mode=P.control_mode, active=active, driving=driving,
            step_done=self._done, fault_timeout=self._fault_timeout, input_fault=input_fault, fault=fault,
            telemetry=rec,
        )  # fmt: skip

    def _suppress(self, rho, rho_dot, current, td):
        """Wheelie suppression in the internal frame (``trctl.wheelie``); flags back as lm, lr, rm, rr."""
        g = self.geom
        if not g.reversed:
            return self._wheelie.update(rho, rho_dot, current, td, self.cap)
        td2, fl, f = self._wheelie.update(
            frames.pair_in(g, rho), frames.pair_in(g, rho_dot), frames.wheel_list(g, current, odd=False),
            frames.wheel_list(g, td, odd=True), self.cap,
        )  # fmt: skip
        # the internal right bogie is the user's left (conventions §9): flags (lm, lr, rm, rr) swap sides
        return frames.wheel_list(g, td2, odd=True), [fl[2], fl[3], fl[0], fl[1]], f

    def _record(self, t, s, active, algorithm, sr, rates, wheelie, omega, roll, pitch, yaw, eta, td,
                ack, cfail, rfail, xdot, zdot, wz, limiting, input_fault, beta, rho, steer, current,
                pos):  # fmt: skip
        """The telemetry record in ``TELEMETRY_FIELDS`` order: values built in ``_BUILT`` order (per-wheel
        values in trctl's wheel order), written by name into a copy of the template."""
        P = self.params
        if P.telem_mode == TelemMode.WORLD:
            world, rover = world_rates(omega, roll, pitch, yaw), (_NAN, _NAN, _NAN)
        else:
            world, rover = (_NAN, _NAN, _NAN), omega
        cm = 100.0 * self.geom.R_w
        st = self._step
        v = [
            t, st.step_id if st is not None else -1, active, int(algorithm), int(P.control_mode),
            int(P.telem_mode), 1.0 if sr >= 1.0 else (sr if sr > 0.0 else 0.0),  # Table 1: within [0, 1]
            rates[0], rates[1], rates[2], *wheelie, *world, *rover, *eta, *td,
        ]  # fmt: skip
        v += [x * cm for x in td]
        v += [x * cm for x in ack]
        v += cfail
        v += rfail
        v += [
            st.radius if st is not None else _NAN, st.direction if st is not None else 0, xdot, zdot, wz,
            self.odometry, limiting, self._fault_timeout, input_fault, roll, pitch, yaw, beta, rho[0], rho[1],
            *steer, *self._steer_cmd, *current, *pos,
        ]  # fmt: skip
        rec = _TEMPLATE.copy()
        rec.update(zip(_BUILT, v, strict=True))
        return rec

    def _stopped(self, s: object, fault: str) -> ControllerOutput:
        """Zero rates and a complete record after an internal error."""
        self._td_prev, self._xdot_prev, self._wz_prev = [0.0] * 6, 0.0, 0.0
        nan6 = [_NAN] * 6
        t = _f(getattr(s, "time", _NAN))
        rec = empty_record()  # NaN floats, False flags
        rec.update(dict.fromkeys((*_W_TD, *_W_CMD, *_W_ACK), 0.0))
        P = self.params
        rec.update(time=t, step_id=-1, f_trctl_active=False, f_trctl_algorithm=int(Algorithm.PLANAR),
                   f_trctl_control_mode=int(P.control_mode), f_trctl_telem_mode=int(P.telem_mode),
                   f_trctl_speed_ratio=0.0, cmd_direction=0, limiting_wheel=-1,
                   f_fault_timeout=self._fault_timeout, f_input_fault=True, odometry=self.odometry,
                   xdot_cmd=0.0, zdot_cmd=0.0, omega_z_cmd=0.0)  # fmt: skip
        return ControllerOutput(
            theta_dot=np.zeros(6), steer_cmd=np.array(self._steer_cmd), wheel_pos_cmd=np.array(nan6),
            algorithm=Algorithm.PLANAR, control_mode=self.params.control_mode, active=False, driving=False,
            step_done=self._done, fault_timeout=self._fault_timeout, input_fault=True, fault=fault,
            telemetry=rec,
        )  # fmt: skip
