"""The 8 Hz TRCTL controller: a thin stateful shell around the pure core (paper Sec. 3, 4.1, 4.3, 6).

``Controller.step(sample)`` runs once per control cycle. It keeps only what must persist between
cycles: the last good contact angle of every wheel (a wheel whose estimate fails holds it), the
suspension-rate filter, the POS integrator, the wheelie detector, the step clock and odometry. The
mathematics is the core's: each cycle calls ``trctl.core.sample.SampleSolver`` — the one-sample path
of ``trctl.contact_angles`` (with the last good angles as its fallback) and, on adaptive steps,
``trctl.wheel_rates``, proven equal to them — and planar steps take ``trctl.planar_rates``. Whether a
sample is fit to drive TRCTL is the core's own rule (``trctl.core.contact.input_valid``), which the
solver reports with the angles.

A cycle is a fixed sequence of named steps (``Controller._cycle``): read the sample, advance the
clock, estimate the suspension rates, integrate the held command, manage the drive step, solve,
command (rates, wheelie, cap, the optional rate-of-change bound) and record. They pass their results
through one ``CycleRecord`` (``trctl.control.record``: a slotted structure with a named attribute per
quantity) from which the telemetry record is written by name (``RECORD_SCALARS``, ``RECORD_WHEELS``).
The module's size (about 800 lines, much of it the docstrings of the inputs, the outputs and
each step) is earned: the steps share one controller's state, and moving them apart would
hand that state between modules on every 8 Hz cycle; the record, the drive step, the wheelie rule, the
torque feedback and the velocity estimator live in their own modules.

Modes and fallbacks, each flagged in the telemetry record (``docs/user-guide.md`` §3):

- TRCTL disabled (``trctl_enabled = false``): planar rates, ``f_trctl_active`` false.
- Idle cycles (no step, or the step done or timed out) command zero rates with ``f_trctl_active`` false;
  ``f_trctl_algorithm`` keeps the algorithm in force (the step's while it is still commanded, else the
  configured one), so counts of ADAPTIVE/PLANAR samples must be taken over active samples (as
  ``trctl info`` and ``trctl.io.telemetry.mean_speed_ratio`` do).
- ``f_trctl_algorithm`` PLANAR for the whole step when forced by ``algorithm = "planar"``, for a turn in
  place, an arc shorter than ``min_arc_length`` (10 cm, Sec. 6), or an ICR closer than
  ``icr_middle_threshold`` (0.5 m, Sec. 3) to a middle wheel's vertical axis; PLANAR for one sample when
  the core falls back (bad input of any wheel, no valid candidate). A PLANAR sample commands exactly
  the planar rates: wheelie suppression is part of TRCTL (Sec. 3, 6) and corrects ADAPTIVE samples
  only; its detector keeps running, and ``wheel_lifted_*`` reports suspected lifted wheels on every
  driven sample.
- A wheel whose contact angle cannot be estimated (``f_contact_fail_*``) keeps its last good angle and
  TRCTL goes on: the other wheels are not touched. A sample whose state inputs are bad (non-finite, out
  of range, implausible rates) cannot give a consistent body motion, so all six wheels take the planar
  rates for that sample (``f_rate_fail_*`` on the wheels concerned, ``f_input_fault``).
- Implausible rates: the core rejects |omega|, |beta_dot|, |rho_dot| beyond the rover's
  ``RoverGeometry.rate_limit``; the same check raises the flag, and such a value never enters the rate
  filter (below).
- Time is defined once, by the step clock: a step's elapsed time is ``max(sample time since its first
  valid sample, cycles since it started x control_period)``, never wall-clock time. The step ends
  (odometry from the commanded speed held over each cycle's clock increment) and times out on it, so
  a stalled, jumping or gapped sample clock can neither hold a step forever nor outrun its timeout.
  Repeated, backward or non-finite timestamps: no rate update for that sample (the last estimate is
  reused), ``f_input_fault``. A gap over ``max_dt`` resets the rate estimates to 0 (flagged) and counts
  in full toward the timeout, but at most ``max_dt`` of it toward odometry and POS targets.
- Drive-step timeout (Sec. 6): exceeding ``step_timeout`` stops the step (``f_fault_timeout``, zero
  rates until the next step).
- ``max_wheel_accel`` > 0 bounds the change of the commands between driven cycles (all six wheels and
  the body motion blended by one factor, so they stay one motion; ``rate_change_limited``). Stops are
  never slowed. Off by default: the commands then equal the core's.

Suspension rates (Sec. 5 "calculated rates"): when a sample carries no measured rate (NaN), it is the
backward difference of the angle, low-passed with a first-order filter ``est += a (diff - est)``,
``a = dt / (tau + dt)`` (``rate_filter_tau``; 0 gives the raw difference). Measured rates are used
as given when finite. An input beyond the rate limit (a measured rate, or an angle jump implying one)
goes to the core for that sample, which flags it, but never into the filter's state: the state stays
within the limit, so one absurd value faults its own sample only (an angle spike also the sample of
its jump back), and the estimate's error then shrinks by ``tau / (tau + dt)`` a sample.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from operator import truediv
from typing import Any

import numpy as np

from ..core import frames
from ..core.ackermann import check_steering, planar_rates
from ..core.contact import contact_angles_for_velocity
from ..core.geometry import WHEEL_NAMES, RoverGeometry
from ..core.rates import wheel_rates
from ..core.rotations import world_rates
from ..core.sample import SampleSolver
from ..core.state import DriveCommand, RoverState
from ..io.telemetry import TelemetryRecord, empty_record, wheel_fields
from .params import Algorithm, ControllerParams, ControlMode, TelemMode, Variant, VelocitySource
from .record import (
    LAYOUT,
    RECORD_SCALARS,
    RECORD_WHEELS,
    TELEMETRY_FIELDS,
    CycleRecord,
    record,
)
from .step import DriveStep, planar_reason, step_timeout
from .torque_feedback import TorqueFeedback
from .velocity import VelocityEstimator
from .wheelie import WheelieSuppressor

__all__ = [
    "Controller",
    "ControllerOutput",
    "ControllerSample",
    "CycleRecord",
    "DriveStep",
    "RECORD_SCALARS",
    "RECORD_WHEELS",
    "TELEMETRY_FIELDS",
    "planar_reason",
    "record",
    "scalar_speed_ratio",
    "step_timeout",
]

_NAN = math.nan
_NAN3 = (_NAN,) * 3  # the attitude rates of the frame not recorded
_NAN6 = (_NAN,) * 6  # RATE mode: no wheel position targets
_NAN6_ARRAY = np.full(6, _NAN)
_NAN6_ARRAY.flags.writeable = False  # RATE mode's wheel_pos_cmd, shared by every output
_ALG_INT = {a: int(a) for a in Algorithm}
_ZERO6 = (0.0,) * 6
_FALSE6 = (False,) * 6
_isfinite = math.isfinite
_isinf = math.isinf


# ---------------------------------------------------------------------------------------------- inputs
@dataclass(frozen=True)
class ControllerSample:
    """The inputs of one control cycle, user frame (conventions §4, §10).

    - ``time`` s; ``omega`` (3,) body attitude rates, rad/s; ``roll``, ``pitch``, ``yaw`` rad;
    - ``beta`` rad and ``rho`` (2,) (left, right) rad; ``beta_dot`` and ``rho_dot`` measured rates, rad/s,
      NaN (the default) when not measured: the controller computes them from the angles;
    - ``steer`` (6,) measured steering angles, rad; ``current`` (6,) drive currents, A;
    - ``step``: the active drive primitive, ``None`` when not driving;
    - ``velocity_fix``: a measured body velocity that arrived this cycle (visual odometry),
      ``(t_capture, vx, vy, vz)`` in s and m/s, body axes (conventions §6), or ``None``; used with
      ``velocity_source = "measured"`` (``trctl.control.velocity``);
    - ``wheel_rate`` (6,): measured drive-wheel rates, rad/s (encoders), or ``None``: with them a wheel
      commanded at over a tenth of the cap that turns at under half its command on two cycles running,
      or under a tenth of it, or backwards, is reported stalled (``wheel_stalled_*``, ``f_input_fault``);
      commands are unchanged.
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
    velocity_fix: tuple[float, float, float, float] | None = None
    wheel_rate: Sequence[float] | None = None


@dataclass(slots=True)
class ControllerOutput:
    """The result of one control cycle (user frame).

    ``theta_dot`` (6,) wheel-rate commands, rad/s, within the cap; ``steer_cmd`` (6,) corner steering
    targets, rad; ``wheel_pos_cmd`` (6,) POS-mode wheel position targets, rad (NaN in RATE mode);
    ``algorithm``, ``control_mode``; ``active`` (TRCTL commanding a drive step this cycle);
    ``driving`` (a step is being driven, TRCTL or not); ``step_done``; ``fault_timeout``, ``input_fault``
    and ``fault`` (a description, '' when none); ``telemetry``: the record of this cycle
    (``TELEMETRY_FIELDS``; a read-only ``TelemetryRecord`` mapping, ``to_dict()`` for a dict)."""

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
    telemetry: TelemetryRecord = field(repr=False)


# ---------------------------------------------------------------------------------------------- helpers
def scalar_speed_ratio(td: Sequence[float], ref: Sequence[float]) -> float:
    """Sec. 4.3 for one sample, unclipped: per wheel commanded ``td`` / planar ``ref``, signed (a wheel
    commanded against its planar direction counts negative), the slowest commanded wheel dropped (a
    zero planar speed counts as slowest), the median of the other five. The scalar twin of
    ``trctl.io.telemetry.speed_ratio`` (same sign, tie and zero rules; checked in tests)."""
    if len(td) != 6 or len(ref) != 6:
        raise ValueError(f"speed ratio: six commanded and six planar rates, got {len(td)} and {len(ref)}")
    if 0.0 not in ref:  # no zero planar speed (the usual case): a C-level pass per step
        ratios = list(map(truediv, td, ref))
        mags = list(map(abs, td))
        del ratios[mags.index(min(mags))]  # the first of equally slow wheels, like a stable sort
        ratios.sort()
        return ratios[2]
    ratios = []
    slowest, s_min = 0, math.inf
    for i in range(6):  # indexing six items is cheaper than zip(..., strict=True)
        a, b = td[i], ref[i]
        if b == 0.0:
            s, r = -1.0, (1.0 if a == 0.0 else math.inf)
        else:
            s, r = (a if a >= 0.0 else -a), a / b
        if s < s_min:  # the first of equally slow wheels, like a stable sort
            slowest, s_min = i, s
        ratios.append(r)
    del ratios[slowest]
    ratios.sort()
    return ratios[2]


def _f(x: object) -> float:
    try:
        return float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        return _NAN


def _fseq(x: object, n: int) -> list[float]:
    """A length-n list of floats from whatever came in; malformed entries become NaN (flagged)."""
    try:
        v = list(map(float, x))  # type: ignore[call-overload]
    except (TypeError, ValueError, OverflowError):
        return [_NAN] * n
    return v if len(v) == n else [_NAN] * n


# ---------------------------------------------------------------------------------------------- controller
class Controller:
    """The 8 Hz TRCTL control loop for rover ``geom`` under ``params`` (defaults when ``None``); the
    module docstring gives the modes, fallbacks, clock and filters.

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
        """Forget every cycle-to-cycle state (new drive); reads ``params`` and ``geom`` again."""
        P, g = self.params, self.geom  # read every cycle: kept as attributes
        self._period, self._max_dt, self._tau = P.control_period, P.max_dt, P.rate_filter_tau
        self._rate_lim, self._cm = g.rate_limit, 100.0 * g.R_w
        self._pos_mode, self._world = P.control_mode == ControlMode.POS, P.telem_mode == TelemMode.WORLD
        self._enabled, self._accel, self._control_mode = P.trctl_enabled, P.max_wheel_accel, P.control_mode
        self._cy = CycleRecord(
            control_mode=int(P.control_mode), telem_mode=int(P.telem_mode), variant=int(P.variant)
        )
        tf = P.torque_feedback
        self._tf = (
            TorqueFeedback(
                self.geom,
                gain=tf.gain,
                max_correction=tf.max_correction,
                filter_tau=tf.filter_tau,
                mass=tf.mass,
                com=(tf.com_x, tf.com_y, tf.com_z),
                gravity=tf.gravity,
                torque_per_amp=tf.torque_per_amp,
                no_load_current=tf.no_load_current,
                weights=tf.weights,
            )  # fmt: skip
            if P.variant == Variant.TORQUE_FEEDBACK
            else None
        )
        self._vel = (
            VelocityEstimator(P.velocity_max_age) if P.velocity_source == VelocitySource.MEASURED else None
        )
        self._dt_cycle = 0.0
        self._faults: list[str] = []
        self._eta_good = [0.0] * 6
        self._t_last = _NAN
        self._ang_last = [_NAN, _NAN, _NAN]  # beta, rho_l, rho_r: last valid angle and its time
        self._ang_t = [_NAN, _NAN, _NAN]
        self._rate_est = [0.0, 0.0, 0.0]
        self._wheelie = WheelieSuppressor(P.wheelie)
        self._pos = [0.0] * 6
        self._td_prev: list[float] = [0.0] * 6
        self._td_prev2: list[float] = [0.0] * 6
        self._slow = [False] * 6
        self._xdot_prev = self._zdot_prev = self._wz_prev = 0.0
        self.odometry = 0.0
        self._step: DriveStep | None = None
        self._step_planar = ""
        self._step_reject = ""
        self._cmd: DriveCommand | None = None
        self._step_cap = self.cap
        self._planar_motion: tuple[float, float, int] = (0.0, 0.0, -1)  # planar xdot, omega_z, fastest
        self._steer_cmd: list[float] = [0.0] * 6
        self._steer_arr = np.zeros(6)
        self._ack: list[float] = [0.0] * 6
        self._ack_cm: list[float] = [0.0] * 6
        self._timeout = math.inf
        self._clock_restart(_NAN)
        self._step_odo = 0.0
        self._step_heading = 0.0
        self._goal = 0.0  # |L| (|dh| for a turn in place) of the accepted step
        self._done = False
        self._fault_timeout = False

    def start_step(self, step: DriveStep) -> None:
        """Accept a new drive ``step`` (command acceptance): raises ``ValueError`` if the rover cannot
        drive it (steering beyond limits, ICR on a wheel, a cap above the rover's). ``step`` with a new
        ``sample.step`` calls the same check and flags instead of raising."""
        if not isinstance(step, DriveStep):
            raise ValueError(f"drive step: not a valid DriveStep ({step})")
        cmd = step.command()
        cap = cmd.cap(self.cap)
        if cap > self.cap:
            raise ValueError(f"drive step: theta_dot_max {cap!r} rad/s exceeds the rover's cap {self.cap!r}")
        check_steering(self.geom, cmd)
        p = planar_rates(self.geom, cmd)  # raises for an ICR on a wheel centre
        if not (step.is_turn_in_place or abs(p.xdot) > 0.0):  # a radius so small O would not move
            raise ValueError(f"drive step: radius {step.radius!r} m is too small to drive as an arc")
        self._step, self._cmd, self._step_cap = step, cmd, cap
        self._goal = abs(step.delta_heading) if step.is_turn_in_place else abs(step.length)
        self._step_reject = ""
        self._step_planar = planar_reason(self.geom, step, self.params)
        self._steer_cmd = p.psi.tolist()
        self._steer_arr = np.array(p.psi, dtype=float)
        self._steer_arr.flags.writeable = False  # shared by the outputs of the step
        self._ack = p.theta_dot.tolist()
        cm = 100.0 * self.geom.R_w
        self._ack_cm = [x * cm for x in self._ack]
        self._planar_motion = (float(p.xdot), float(p.omega_z), int(np.argmax(np.abs(p.theta_dot))))
        tp = self.params.timeout
        self._timeout = (
            step_timeout(self.geom, step, self.params)
            if (tp.enabled and self.params.trctl_enabled)
            else math.inf
        )
        self._clock_restart(self._t_last)
        self._step_odo = self._step_heading = 0.0
        self._done = self._fault_timeout = False
        self._td_prev = [0.0] * 6
        self._td_prev2 = [0.0] * 6
        self._slow = [False] * 6
        self._xdot_prev = self._zdot_prev = self._wz_prev = 0.0
        self._wheelie.reset()
        if self._tf is not None:
            self._tf.reset()

    @property
    def timeout(self) -> float:
        """The active step's timeout, s (inf when none or disabled)."""
        return self._timeout

    @property
    def step_elapsed(self) -> float:
        """The step clock, s: max(sample time since the step's first valid sample, cycles since it
        started x ``control_period``)."""
        return self._elapsed

    # -------------------------------------------------------------- the cycle
    def step(self, sample: ControllerSample) -> ControllerOutput:
        """One control cycle on ``sample``. Never raises; see the module docstring for every fallback."""
        try:
            return self._cycle(sample)
        except Exception as e:  # last line of defence: stop the wheels, flag, keep the loop alive
            self.internal_errors += 1
            return self._stopped(sample, f"internal error: {type(e).__name__}: {e}")

    def _cycle(self, s: ControllerSample) -> ControllerOutput:
        cy = self._cy
        self._faults = faults = []
        t = self._read(s, cy)
        t_prev = self._t_last
        dt_ok, gap = self._sample_time(t)
        self._dt_cycle = t - t_prev if (dt_ok and t_prev == t_prev) else 0.0
        if self._vel is not None:
            self._measured_velocity(s, t)
        self._stall_check(s, cy)
        self._suspension_rates(cy, t, dt_ok, gap)
        self._integrate(self._clock_tick(t, dt_ok))
        driving = self._manage_step(s.step)
        res = self._solve(cy, driving)
        state_ok = all(res[1][6:12])  # every wheel's inputs valid
        if not state_ok:
            faults.append("bad state input")
        cy.input_fault = input_fault = bool(faults)
        if self._fault_timeout:
            faults.append(f"drive-step timeout ({self._timeout:.2f} s)")
        if driving:
            algorithm = self._command(cy, res, state_ok)
        else:
            algorithm = self._idle(cy)
        active = self._enabled and driving
        return self._output(cy, algorithm, active, driving, input_fault)

    # ---- 1. inputs
    def _read(self, s: ControllerSample, cy: CycleRecord) -> float:
        """The sample's values as floats in ``cy`` (malformed ones NaN, flagged); returns the time."""
        try:  # the well-formed sample in one pass; any malformed field takes the field-by-field path
            rho, rho_m, omega, steer, current = s.rho, s.rho_dot, s.omega, s.steer, s.current
            if len(rho) != 2 or len(rho_m) != 2 or len(omega) != 3 or len(steer) != 6 or len(current) != 6:
                raise ValueError("shape")
            v = list(map(float, (s.time, s.beta, s.roll, s.pitch, s.yaw, s.beta_dot, *rho, *rho_m, *omega,
                                 *steer, *current)))  # fmt: skip
            t, beta, roll, pitch, yaw, self._beta_m, r0, r1, m0, m1, w0, w1, w2 = v[:13]
            rho, self._rho_m, omega, steer, current = [r0, r1], [m0, m1], [w0, w1, w2], v[13:19], v[19:25]
        except (TypeError, ValueError, OverflowError):
            t, beta, roll, pitch, yaw = _f(s.time), _f(s.beta), _f(s.roll), _f(s.pitch), _f(s.yaw)
            self._beta_m = _f(s.beta_dot)
            rho, steer, current = _fseq(s.rho, 2), _fseq(s.steer, 6), _fseq(s.current, 6)
            omega, self._rho_m = _fseq(s.omega, 3), _fseq(s.rho_dot, 2)
        cy.time, cy.beta, cy.rho, cy.steer, cy.current = t, beta, rho, steer, current
        cy.roll, cy.pitch, cy.yaw = roll, pitch, yaw
        if self._world:
            cy.world_rates, cy.rover_rates = world_rates(omega, roll, pitch, yaw), _NAN3
        else:
            cy.world_rates, cy.rover_rates = _NAN3, omega
        self._omega = omega
        # (roll + pitch + yaw) * 0.0 is NaN exactly when an angle is not finite (or they overflow)
        if not (all(map(_isfinite, current)) and (roll + pitch + yaw) * 0.0 == 0.0):
            self._faults.append("non-finite current or attitude")
        return t

    def _stall_check(self, s: ControllerSample, cy: CycleRecord) -> None:
        """Wheels turning far slower than they were commanded (measured ``wheel_rate`` only): under half
        of the smaller of the last two commands on two cycles running (a servo still following a changed
        command is not a stalled wheel), or under a tenth of it at once."""
        prev = self._td_prev
        older, self._td_prev2 = self._td_prev2, prev
        if s.wheel_rate is None:
            cy.stalled = _FALSE6
            return
        w = _fseq(s.wheel_rate, 6)
        lo = 0.1 * self.cap
        slow, stalled = [], []
        for i in range(6):
            c = prev[i] if abs(prev[i]) <= abs(older[i]) else older[i]
            # progress along the command; a wheel that tracks keeps it near 1
            p = w[i] * c / (c * c) if c * prev[i] > 0 and abs(c) > lo and _isfinite(w[i]) else 1.0
            slow.append(p < 0.5)
            stalled.append(p < 0.1 or (p < 0.5 and self._slow[i]))  # a gross stall at once
        cy.stalled = st = stalled
        self._slow = slow
        if any(st):
            names = ", ".join(n for n, x in zip(WHEEL_NAMES, st, strict=True) if x)
            self._faults.append(f"drive wheel(s) {names} stalled")

    def _measured_velocity(self, s: ControllerSample, t: float) -> None:
        """Feed the gyro and any new velocity fix to the estimator (``velocity_source = measured``)."""
        vel = self._vel
        assert vel is not None
        vel.gyro(t, self._omega)
        fix = s.velocity_fix
        if fix is not None:
            try:
                tc, vx, vy, vz = (float(v) for v in fix)
            except (TypeError, ValueError):
                self._faults.append("malformed velocity fix")
                return
            if not vel.fix(tc, (vx, vy, vz)):
                self._faults.append("velocity fix rejected (non-finite, out of order or from the future)")

    # ---- 2. time
    def _sample_time(self, t: float) -> tuple[bool, bool]:
        """Whether sample time ``t`` moves on from the last valid one (``dt_ok``) and whether it jumped
        by more than ``max_dt`` (``gap``); repeated, backward and non-finite times are flagged."""
        t_last = self._t_last
        if not _isfinite(t):
            self._faults.append("non-finite time")
            return False, False
        if not _isfinite(t_last):
            self._t_last = t  # first sample: nothing to integrate yet
            return True, False
        if t <= t_last:
            self._faults.append("repeated or backward time")
            return False, False
        self._t_last = t
        if t - t_last > self._max_dt:
            self._faults.append(f"time gap {t - t_last:.3g} s")
            return True, True
        return True, False

    def _clock_restart(self, t: float) -> None:
        """Start the step clock at this cycle; ``t`` the latest valid sample time (NaN: none yet)."""
        self._t0 = t
        self._cycles = 0
        self._elapsed = 0.0

    def _clock_tick(self, t: float, dt_ok: bool) -> float:
        """Advance the step clock by one cycle; returns its increment, s (>= 0)."""
        self._cycles += 1
        t0 = self._t0
        if t0 != t0:  # no valid sample time since the start yet: this one (if any) starts it
            if dt_ok:
                self._t0 = t
            t_el = 0.0
        else:
            t_el = self._t_last - t0
        el = self._cycles * self._period
        if t_el > el:
            el = t_el
        d = el - self._elapsed
        self._elapsed = el
        return d

    # ---- 3. suspension rates
    def _suspension_rates(self, cy: CycleRecord, t: float, dt_ok: bool, gap: bool) -> None:
        """Suspension rates into ``cy``: measured where finite, else the filtered backward difference
        of the angles (module docstring: nothing beyond the rate limit enters the filter's state)."""
        rho, rho_m = cy.rho, self._rho_m
        measured = (self._beta_m, rho_m[0], rho_m[1])
        angles = (cy.beta, rho[0], rho[1])
        tau, max_dt, lim, lims = self._tau, self._max_dt, self._rate_lim, self._angle_limits
        est, last, last_t = self._rate_est, self._ang_last, self._ang_t  # updated in place
        out = [0.0, 0.0, 0.0]
        inf_flagged = False
        for j in (0, 1, 2):
            a, m = angles[j], measured[j]
            valid = -lims[j] <= a <= lims[j]  # false for NaN
            if m - m == 0.0:  # finite: measured
                if -lim <= m <= lim:
                    est[j] = m
                out[j] = m  # beyond the limit: the core flags the sample
            else:
                if m == m and not inf_flagged:  # infinite (NaN means not measured)
                    self._faults.append("infinite measured rate (the rate from the angles is used)")
                    inf_flagged = True
                if not (valid and dt_ok):
                    out[j] = est[j] if valid else _NAN
                    continue
                h = t - last_t[j]  # NaN before the first valid angle: every comparison false
                if 0.0 < h <= max_dt:
                    diff = (a - last[j]) / h
                    if -lim <= diff <= lim:
                        e = est[j]
                        est[j] = out[j] = e + (h / (tau + h)) * (diff - e)
                    else:
                        out[j] = diff  # an angle jump: flagged by the core, kept out of the filter
                else:
                    if gap or h > max_dt:
                        est[j] = 0.0
                    out[j] = est[j]
                last[j], last_t[j] = a, t
                continue
            if valid and dt_ok:
                last[j], last_t[j] = a, t
        cy.beta_dot, cy.rho_dot_l, cy.rho_dot_r = out

    # ---- 4. odometry and POS targets
    def _integrate(self, d: float) -> None:
        """The previous command held over the clock increment ``d`` (at most ``max_dt`` of a gap)."""
        if d > self._max_dt:
            d = self._max_dt
        if d == 0.0:
            return
        ds = abs(self._xdot_prev) * d
        self.odometry += ds
        self._step_odo += ds
        self._step_heading += abs(self._wz_prev) * d
        if self._pos_mode:
            prev = self._td_prev
            self._pos = [self._pos[i] + prev[i] * d for i in range(6)]

    # ---- 5. drive step
    def _manage_step(self, step: object) -> bool:
        """Follow ``sample.step`` (a new step is accepted or rejected, ``None`` withdraws it), end the
        step at its length (heading) and time it out; returns whether a step is driven this cycle."""
        if step is None:
            if self._step is not None or self._step_reject:
                self._withdraw()
        elif step is not self._step and step != self._step:
            r = self._new_step(step)
            if r:
                self._faults.append(r)
        elif self._step_reject:
            self._faults.append(self._step_reject)
        st = self._step
        if st is None or self._cmd is None or self._done or self._fault_timeout:
            return False
        self._done = (self._step_heading if st.length == 0.0 else self._step_odo) >= self._goal
        if self._done:
            return False
        if self._elapsed > self._timeout:
            self._fault_timeout = True
            return False
        return True

    def _withdraw(self) -> None:
        """No step: idle, the configured algorithm in force."""
        self._step = None
        self._cmd = None
        self._step_cap = self.cap
        self._timeout = math.inf
        self._ack, self._ack_cm = [0.0] * 6, [0.0] * 6
        self._step_reject = self._step_planar = ""
        self._done = self._fault_timeout = False

    def _new_step(self, step: object) -> str:
        try:
            self.start_step(step)  # type: ignore[arg-type]
            return ""
        except (ValueError, TypeError) as e:
            self._step = step if isinstance(step, DriveStep) else None
            self._step_reject = f"command rejected: {e}"
            self._step_planar = ""  # nothing of a rejected step is in force
            self._cmd = None
            self._step_cap = self.cap
            self._steer_cmd, self._ack, self._ack_cm = [0.0] * 6, [0.0] * 6, [0.0] * 6
            self._steer_arr = np.zeros(6)
            self._timeout = math.inf
            self._clock_restart(self._t_last)
            return self._step_reject

    # ---- 6. the core
    def _solve(self, cy: CycleRecord, driving: bool) -> tuple[list[float], list[bool]]:
        """The core decides whether the sample is fit for TRCTL (finite, angles and rates within the
        geometry's limits, |psi| < 90 deg) and estimates the contact angles in the same call; with a
        fresh measured velocity the angles (and rates) come from it instead of eq 10. The results
        as ``SampleSolver.solve_lists`` lays them out."""
        res = self._solver.solve_lists(
            self._cmd if driving else None,
            self._omega,
            cy.beta,
            cy.beta_dot,
            cy.rho,
            (cy.rho_dot_l, cy.rho_dot_r),
            cy.steer,
            self._eta_good,
            not self._step_planar,
        )
        cy.velocity_source = 0
        if self._vel is None or not driving or self._step_planar or self._cmd is None:
            return res
        v = self._vel.estimate(self._t_last)
        if v is None or not all(res[1][6:12]):
            return res
        cy.velocity_source = 1
        return self._solve_for_velocity(cy, res, v)

    def _solve_for_velocity(
        self, cy: CycleRecord, res: tuple[list[float], list[bool]], v: tuple[float, float, float]
    ) -> tuple[list[float], list[bool]]:
        """Contact angles for the measured body velocity ``v`` (``contact_angles_for_velocity``) and the
        TRCTL rates on them (``wheel_rates``): the batch core on one sample, laid out as ``res``."""
        assert self._cmd is not None
        st = RoverState(
            omega=np.array(self._omega), beta=np.array([cy.beta]), beta_dot=np.array([cy.beta_dot]),
            rho=np.array(cy.rho), rho_dot=np.array([cy.rho_dot_l, cy.rho_dot_r]), psi=np.array(cy.steer),
        )  # fmt: skip
        ca = contact_angles_for_velocity(self.geom, st, np.array(v), fallback=np.array(self._eta_good))
        w = wheel_rates(self.geom, st, ca.eta, self._cmd)
        f = [*ca.eta[0].tolist(), *w.theta_dot[0].tolist(), float(w.xdot[0]), float(w.zdot[0]),
             float(w.omega_z[0]), float(w.limiting_wheel[0])]  # fmt: skip
        b = [*ca.failed[0].tolist(), *res[1][6:12], *w.failed[0].tolist(), bool(w.fallback[0]),
             bool(w.scaled[0])]  # fmt: skip
        return f, b

    # ---- 7. commands
    def _command(self, cy: CycleRecord, res: tuple[list[float], list[bool]], state_ok: bool) -> Algorithm:
        """The wheel rates of a driven cycle into ``cy``: TRCTL's (or the planar ones), the wheelie
        correction on ADAPTIVE samples, the cap, the optional rate-of-change bound; ``res`` as
        ``SampleSolver.solve_lists`` lays it out."""
        rf, rb = res
        eta, cfail = rf[0:6], rb[0:6]
        if True in cfail:  # a failed wheel holds its last good angle
            good = self._eta_good
            self._eta_good = [good[i] if cfail[i] else eta[i] for i in range(6)]
        else:
            self._eta_good = eta
        td: Sequence[float]
        rfail: Sequence[bool]
        if not self._step_planar:
            td, rfail = rf[6:12], rb[12:18]
            kx, kz, kw = rf[12], rf[13], rf[14]
            limiting, adaptive = int(rf[15]), not rb[18]
        else:  # planar step: the step's planar rates (start_step); nothing of the rate solve can fail
            td, rfail = self._ack, _FALSE6
            kx, kw, limiting = self._planar_motion
            kz, adaptive = 0.0, False
        cap = self._step_cap
        if self._tf is not None:
            td = self._torque_feedback(cy, td, eta, cap, adaptive and state_ok)
        wheelie: Sequence[bool] = (False,) * 4
        lifted: Sequence[bool] = (False,) * 4
        f = 1.0
        if state_ok:  # never act on a bogie angle that is not to be trusted
            td, wheelie, lifted, f = self._wheelie_step(cy, td, cap, adaptive)
        else:
            self._wheelie.reset()
        xdot, zdot, wz = kx * f, kz * f, kw * f  # f < 1: the cap slowed all six
        # within the cap; conditionals cost a fifth of max/min calls (a NaN would go to +cap either way)
        td = [-cap if v < -cap else (v if v <= cap else cap) for v in td]
        limited = False
        if self._accel > 0.0:
            td, xdot, zdot, wz, limited = self._limit_change(td, xdot, zdot, wz)
        self._td_prev, self._xdot_prev, self._zdot_prev, self._wz_prev = td, xdot, zdot, wz
        cy.eta, cy.contact_fail, cy.rate_fail = eta, cfail, rfail
        cy.theta_dot, cy.xdot, cy.zdot, cy.omega_z = td, xdot, zdot, wz
        cy.limiting_wheel, cy.wheelie, cy.lifted, cy.rate_change_limited = limiting, wheelie, lifted, limited
        cy.ack_cm_s = self._ack_cm
        cy.speed_ratio = scalar_speed_ratio(td, self._ack)
        return Algorithm.ADAPTIVE if adaptive else Algorithm.PLANAR

    def _torque_feedback(
        self, cy: CycleRecord, td: Sequence[float], eta: list[float], cap: float, apply: bool
    ) -> list[float]:
        """The torque-feedback correction of TRCTL's rates (``trctl.control.torque_feedback``), its
        telemetry into ``cy``; only on adaptive samples with good inputs (``apply``)."""
        tf = self._tf
        assert tf is not None
        r = tf.update(
            td, cap, self._dt_cycle, eta=eta, beta=cy.beta, rho=cy.rho, psi=cy.steer, roll=cy.roll,
            pitch=cy.pitch, current=cy.current, apply=apply,
        )  # fmt: skip
        cy.torque_desired, cy.torque_measured, cy.torque_correction = r.desired, r.measured, r.correction
        cy.tf_fail = r.failed
        if r.failed:
            self._faults.append("torque feedback off: a drive current is not finite")
        return r.theta_dot

    def _wheelie_step(
        self, cy: CycleRecord, td: Sequence[float], cap: float, correct: bool
    ) -> tuple[Sequence[float], list[bool], list[bool], float]:
        """Wheelie detection (and, if ``correct``, suppression) in the internal frame
        (``trctl.control.wheelie``); rates back in the user frame, flags as ``[lm, lr, rm, rr]``."""
        g, w = self.geom, self._wheelie
        rho, rho_dot = cy.rho, (cy.rho_dot_l, cy.rho_dot_r)
        if not g.reversed:
            td2, fl, f = w.update(rho, rho_dot, cy.current, td, cap, correct)
            return td2, fl, w.lifted, f
        td2, fl, f = w.update(
            frames.pair_in(g, (rho[0], rho[1])), frames.pair_in(g, rho_dot),
            frames.wheel_list(g, cy.current, odd=False), frames.wheel_list(g, td, odd=True), cap, correct,
        )  # fmt: skip
        # the internal right bogie is the user's left (conventions §9): flags (lm, lr, rm, rr) swap sides
        li = w.lifted
        td_user = frames.wheel_list(g, td2, odd=True)
        return td_user, [fl[2], fl[3], fl[0], fl[1]], [li[2], li[3], li[0], li[1]], f

    def _limit_change(
        self, td: list[float], xdot: float, zdot: float, wz: float
    ) -> tuple[list[float], float, float, float, bool]:
        """Bound the change from the previous command to ``max_wheel_accel * control_period`` per wheel,
        moving all six wheels and the body motion by one factor (they stay one blended motion)."""
        P = self.params
        step_max = P.max_wheel_accel * P.control_period
        prev = self._td_prev
        big = max(abs(td[i] - prev[i]) for i in range(6))
        if not big > step_max:
            return td, xdot, zdot, wz, False
        k = step_max / big
        td = [prev[i] + k * (td[i] - prev[i]) for i in range(6)]
        xdot = self._xdot_prev + k * (xdot - self._xdot_prev)
        zdot = self._zdot_prev + k * (zdot - self._zdot_prev)
        wz = self._wz_prev + k * (wz - self._wz_prev)
        return td, xdot, zdot, wz, True

    def _idle(self, cy: CycleRecord) -> Algorithm:
        """Zero commands into ``cy``; the algorithm in force (the step's while it is still commanded,
        done or timed out; with no step the configured one)."""
        P = self.params
        self._td_prev = list(_ZERO6)
        self._xdot_prev = self._zdot_prev = self._wz_prev = 0.0
        cy.eta = self._eta_good
        cy.contact_fail = cy.rate_fail = _FALSE6
        cy.theta_dot = cy.ack_cm_s = _ZERO6
        cy.xdot = cy.zdot = cy.omega_z = 0.0
        cy.limiting_wheel = -1
        cy.wheelie = cy.lifted = (False,) * 4
        cy.rate_change_limited = False
        cy.speed_ratio = 0.0
        cy.torque_desired, cy.torque_measured, cy.torque_correction = _NAN6, _NAN6, _ZERO6
        cy.tf_fail = False
        cy.velocity_source = 0
        if self._tf is not None:
            self._tf.reset()
        return Algorithm.PLANAR if (not P.trctl_enabled or self._step_planar) else P.algorithm

    # ---- 8. output and record
    def _output(
        self, cy: CycleRecord, algorithm: Algorithm, active: bool, driving: bool, input_fault: bool
    ) -> ControllerOutput:
        td = cy.theta_dot
        if self._pos_mode:
            dt = self._period  # the target looks one period ahead
            pos = self._pos
            cy.wheel_pos = pos_out = [pos[i] + td[i] * dt for i in range(6)]
            pos_arr = np.array(pos_out)
        else:
            cy.wheel_pos, pos_arr = _NAN6, _NAN6_ARRAY  # read-only, shared
        st = self._step
        if st is not None:
            cy.step_id, cy.radius, cy.direction = st.step_id, st.radius, st.direction
            cy.step_length, cy.step_delta_heading = st.length, st.delta_heading
        else:
            cy.step_id, cy.radius, cy.direction = -1, _NAN, 0
            cy.step_length = cy.step_delta_heading = _NAN
        cy.step_elapsed, cy.cap, cy.odometry = self._elapsed, self._step_cap, self.odometry
        cy.active, cy.algorithm, cy.fault_timeout = active, _ALG_INT[algorithm], self._fault_timeout
        cy.steer_cmd = self._steer_cmd
        sr = cy.speed_ratio
        cy.speed_ratio = 1.0 if sr >= 1.0 else (sr if sr > 0.0 else 0.0)  # Table 1: within [0, 1]
        cm = self._cm
        cy.rate_cm_s = [x * cm for x in td]
        return ControllerOutput(
            np.array(td), self._steer_arr, pos_arr, algorithm, self._control_mode, active, driving,
            self._done, self._fault_timeout, input_fault, "; ".join(self._faults), record(cy),
        )  # fmt: skip

    def _stopped(self, s: object, fault: str) -> ControllerOutput:
        """Zero rates and a complete record after an internal error."""
        self._td_prev = list(_ZERO6)
        self._xdot_prev = self._zdot_prev = self._wz_prev = 0.0
        t = _f(getattr(s, "time", _NAN))
        rec: dict[str, Any] = empty_record()  # NaN floats, False flags
        rec.update(dict.fromkeys((*wheel_fields("f_theta_dot_cmd"), *wheel_fields("f_wheel_rate_cmd"),
                                  *wheel_fields("f_wheel_rate_ack")), 0.0))  # fmt: skip
        P = self.params
        rec.update(time=t, step_id=-1, f_trctl_active=False, f_trctl_algorithm=int(Algorithm.PLANAR),
                   f_trctl_control_mode=int(P.control_mode), f_trctl_telem_mode=int(P.telem_mode),
                   f_trctl_speed_ratio=0.0, cmd_direction=0, limiting_wheel=-1,
                   f_fault_timeout=self._fault_timeout, f_input_fault=True, odometry=self.odometry,
                   xdot_cmd=0.0, zdot_cmd=0.0, omega_z_cmd=0.0, step_elapsed=self._elapsed,
                   theta_dot_cap=self._step_cap)  # fmt: skip
        return ControllerOutput(
            theta_dot=np.zeros(6), steer_cmd=np.array(self._steer_cmd), wheel_pos_cmd=np.full(6, _NAN),
            algorithm=Algorithm.PLANAR, control_mode=self.params.control_mode, active=False, driving=False,
            step_done=self._done, fault_timeout=self._fault_timeout, input_fault=True, fault=fault,
            telemetry=LAYOUT.record(rec),
        )  # fmt: skip
