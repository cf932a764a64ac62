"""The 8 Hz TRCTL controller: a thin stateful shell around the pure core (paper Sec. 3, 4.1, 4.3, 6).

``Controller.step(sample)`` runs once per control cycle. It keeps only what must persist between
cycles: the last good contact angle of every wheel (a wheel whose estimate fails holds it), the
suspension-rate filter, the POS integrator, the wheelie detector, the drive-step clock and odometry.

Modes and fallbacks, each flagged in the telemetry record (``docs/user-guide.md`` §3):

- TRCTL disabled (``trctl_enabled = false``): planar rates, ``f_trctl_active`` false.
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
- Repeated, backward or non-finite timestamps: no rate update and no integration for that sample (the
  last rate estimate is reused), ``f_input_fault``. A gap over ``max_dt`` resets the rate estimates to 0
  (flagged); dropped samples below it are handled by the actual dt.
- Drive-step timeout (Sec. 6): exceeding ``step_timeout`` stops the step (``f_fault_timeout``, zero
  rates until the next step).

Suspension rates (Sec. 5 "calculated rates"): when a sample carries no measured rate (NaN), it is the
backward difference of the angle, low-passed with a first-order filter ``est += a (diff - est)``,
``a = dt / (tau + dt)`` (``rate_filter_tau``; 0 gives the raw difference). Measured rates are used
as given when finite.

Speed: the public ``trctl.contact_angles`` + ``trctl.wheel_rates`` at N = 1 cost about 110 us
(numba core; about 750 us with the numpy path), mostly per-call set-up, over the 100 us budget of one
8 Hz cycle in Python with the rest of the controller. ``kernel="auto"`` therefore calls the core's
compiled kernels (``trctl._kernel``) directly on preallocated one-sample arrays (``_NumbaKernel``), or,
without numba, the same equations in plain floats (``_FastKernel``); ``kernel="core"`` goes through the
public functions. ``tests/test_controller.py`` proves all three equal to 1e-9 on random and bad states;
``benchmarks/bench_controller.py`` measures them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from operator import itemgetter

import numpy as np

from .ackermann import _planar_internal, check_steering, planar_rates
from .contact import _PSI_MAX, MIN_SPEED_FRACTION, contact_angles
from .geometry import REVERSED_WHEELS, RoverGeometry
from .kinematics import ON_BOGIE, SIDE, _links
from .params import Algorithm, ControllerParams, ControlMode, TelemMode
from .rates import _CAP_TOL, _SINGULAR, wheel_rates
from .state import DriveCommand, RoverState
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
_REV = [int(i) for i in REVERSED_WHEELS]
#: Telemetry wheel suffixes in Table 1 order and their wheel index (conventions §2).
_SUFFIX = (("lf", 0), ("lm", 2), ("lr", 4), ("rf", 1), ("rm", 3), ("rr", 5))
_TLM_GET = itemgetter(*(i for _, i in _SUFFIX))  # trctl wheel order -> Table 1 suffix order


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

    @property
    def radius(self) -> float:
        if self.is_turn_in_place:
            return 0.0
        return math.inf if self.delta_heading == 0.0 else self.length / self.delta_heading

    @property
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


def _speed_ratio(td: list[float], ref: list[float]) -> float:
    """Sec. 4.3 for one sample, unclipped: per wheel |commanded| / |planar|, the slowest commanded wheel
    dropped (a zero planar speed counts as slowest), the median of the other five. The scalar twin of
    ``trctl.telemetry.speed_ratio`` (same tie and zero rules; checked in tests)."""
    items = []
    for i in range(6):
        a, b = abs(td[i]), abs(ref[i])
        if b == 0.0:
            items.append((-1.0, i, 1.0 if a == 0.0 else math.inf))
        else:
            items.append((a, i, a / b))
    items.sort()
    return sorted(r for _, _, r in items[1:])[2]


def _world_rates(omega: Sequence[float], roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    """wd R_bd omega with wd R_bd = R_z(yaw) R_y(pitch) R_x(roll) (conventions §10); NaN when an
    attitude angle is not finite."""
    if not (roll + pitch + yaw) * 0.0 == 0.0:
        return _NAN, _NAN, _NAN
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    x, y, z = omega
    y1, z1 = cr * y - sr * z, sr * y + cr * z  # R_x
    x2, z2 = cp * x + sp * z1, -sp * x + cp * z1  # R_y
    return cy * x2 - sy * y1, sy * x2 + cy * y1, z2  # R_z


# ---------------------------------------------------------------------------------------------- kernel
def _peak(v: list[float]) -> float:
    """max |v|, NaN if any entry is NaN (like numpy's max)."""
    m = 0.0
    for t in v:
        a = abs(t)
        if a > m:
            m = a
        elif a != a:
            return _NAN
    return m


@dataclass
class _Cmd:
    """Per-command constants of the kernel, internal frame."""

    straight: bool
    tip: bool
    r: float
    want: float
    scale: float
    cap: float
    xdot0: float
    min_speed: float
    sigma: list[float]
    planar_td: list[float]
    planar_xdot: float
    planar_wz: float
    planar_k: int
    direction: int = 1
    arrays: tuple = ()  # the compiled kernel's per-command arrays


@dataclass
class _KOut:
    """Kernel result, user frame."""

    eta: list[float]
    contact_fail: list[bool]
    theta_dot: list[float]
    xdot: float
    zdot: float
    omega_z: float
    limiting: int
    rate_fail: list[bool]
    fallback: bool


class _FastKernel:
    """``contact_angles`` followed by ``wheel_rates`` for one sample, in plain floats: the equations of
    ``kinematics.chain``, ``known_motion``, ``rows``, ``contact._contact_internal`` and
    ``rates._rates_block`` (rules 1-4) written out per wheel. Internal (paper) frame inside."""

    def __init__(self, geom: RoverGeometry) -> None:
        L = _links(geom)
        self.g = geom
        self.rev = geom.reversed
        self.Dx, self.Dz = float(L.Dx), float(L.Dz)
        self.const = [
            (float(SIDE[i]), bool(ON_BOGIE[i]), float(L.db_x[i]), float(L.db_z[i]),
             float(L.dw_x[i]), float(L.dw_y[i]), float(L.dw_z[i]))
            for i in range(6)
        ]  # fmt: skip
        self.Rw = geom.R_w
        self.beta_lim, self.rho_lim = geom.beta_limit, geom.rho_limit

    def prepare(self, cmd: DriveCommand) -> _Cmd:
        g = self.g
        c = cmd.reversed_frame() if self.rev else cmd
        cap = c.cap(g.theta_dot_max)
        p = _planar_internal(g, c)
        td = [float(t) for t in p.theta_dot]
        straight = c.is_straight
        r = c.radius
        want = float(c.direction) if straight else float(c.direction * math.copysign(1.0, r or 1.0))
        return _Cmd(
            straight=straight, tip=c.is_turn_in_place, r=r, want=want,
            scale=1.0 if straight else max(1.0, abs(r)), cap=cap, xdot0=float(p.xdot),
            min_speed=MIN_SPEED_FRACTION * g.R_w * cap, sigma=[float(np.sign(t)) for t in td],
            planar_td=td, planar_xdot=float(p.xdot), planar_wz=float(p.omega_z),
            planar_k=int(np.argmax(np.abs(p.theta_dot))), direction=c.direction,
        )  # fmt: skip

    def run(
        self,
        C: _Cmd,
        omega: Sequence[float],
        beta: float,
        beta_dot: float,
        rho: Sequence[float],
        rho_dot: Sequence[float],
        psi: Sequence[float],
        fallback: Sequence[float],
        rates: bool,
    ) -> _KOut:
        """One sample (user frame in and out). ``fallback``: eta for wheels whose estimate fails;
        ``rates`` False skips the rate solve (planar step) and returns the planar rates.

        One pass per wheel does its chain, contact angle, x-/z-rows and step (1) candidate: a wheel's
        eta depends only on its own kinematics."""
        isf = math.isfinite
        wx, wy, wz = omega
        r1, r2 = rho
        r1d, r2d = rho_dot
        if self.rev:  # conventions §9
            wx, wy = -wx, -wy
            r1, r2, r1d, r2d = -r2, -r1, -r2d, -r1d
            psi = [psi[j] for j in _REV]
            fallback = [-fallback[j] for j in _REV]
        # input_valid, then sanitize (non-finite -> 0) as contact.sanitized does
        common = isf(wx) and isf(wy) and isf(wz) and isf(beta) and isf(beta_dot)
        common = common and abs(beta) <= self.beta_lim
        ok_l = isf(r1) and isf(r1d) and abs(r1) <= self.rho_lim
        ok_r = isf(r2) and isf(r2d) and abs(r2) <= self.rho_lim
        if not common:
            wx, wy, wz = (v if isf(v) else 0.0 for v in (wx, wy, wz))
            beta = beta if isf(beta) else 0.0
            beta_dot = beta_dot if isf(beta_dot) else 0.0
        if not (ok_l and ok_r):
            r1, r2, r1d, r2d = (v if isf(v) else 0.0 for v in (r1, r2, r1d, r2d))

        cb, sb = math.cos(beta), math.sin(beta)
        cm, sm = math.cos(-beta), math.sin(-beta)
        a_l, a_r = beta + r1, -beta + r2
        cl, sl, cr, sr = math.cos(a_l), math.sin(a_l), math.cos(a_r), math.sin(a_r)
        link = ((cb, sb), (cm, sm), (cl, sl), (cr, sr), (cl, sl), (cr, sr))
        Rw, Dx, Dz, xdot0, min_speed = self.Rw, self.Dx, self.Dz, C.xdot0, C.min_speed
        solve = rates and not C.tip
        straight, r, cap, want, thr = C.straight, C.r, C.cap, C.want, _SINGULAR * C.scale
        pi2 = math.pi / 2
        eta = [0.0] * 6
        cfail = [False] * 6
        ok_in = [False] * 6
        eta_bad = [False] * 6
        rows = []
        cands = []  # (|key|, xdot, zdot, omega_z) or None
        for i in range(6):
            side, bog, dbx, dbz, dwx, dwy, dwz = self.const[i]
            ca, sa = link[i]
            r2x = ca * dwx + sa * dwz
            r2z = -sa * dwx + ca * dwz
            if side > 0:
                crk, srk, rd, ok = cb, sb, r1d, ok_l
            else:
                crk, srk, rd, ok = cm, sm, r2d, ok_r
            if not bog:
                rd, ok = 0.0, True
            r1x = crk * dbx + srk * dbz + r2x
            r1z = -srk * dbx + crk * dbz + r2z
            Ax, Az = Dx + r1x, Dz + r1z
            wr = beta_dot * side
            Vx = wy * Az + wr * r1z + rd * r2z
            Vy = -wx * Az
            Vz = wx * dwy - wy * Ax - wr * r1x - rd * r2x
            p = psi[i]
            ok = common and ok and isf(p) and abs(p) < _PSI_MAX
            ok_in[i] = ok
            if not isf(p):
                p = 0.0
            cp, sp = math.cos(p), math.sin(p)
            # contact angle (eq 40) with the flat-ground body velocity (xdot0, 0, 0) (eq 10)
            ux = Vx + xdot0 - wz * dwy
            vx = ca * cp * ux + sp * (Vy + wz * Ax) - sa * cp * Vz
            if ok and abs(vx) >= min_speed:
                e = -math.atan((sa * ux + ca * Vz) / vx)
                if not isf(e):
                    e = fallback[i]
                    cfail[i] = True
            else:
                e = fallback[i]
                cfail[i] = True
            if not isf(e):
                e = 0.0
            eta[i] = e
            if not solve:
                continue
            # rows (kinematics.rows) at this eta
            if abs(e) >= pi2:
                eta_bad[i] = True
                e = 0.0
            ce, se = math.cos(e), math.sin(e)
            cpce, cpse = cp * ce, cp * se
            P, ex1, Q = ca * cpce - sa * se, sp * ce, -sa * cpce - ca * se
            a1, ez1, a2 = ca * cpse + sa * ce, sp * se, -sa * cpse + ca * ce
            S = -P * dwy + ex1 * Ax + Rw * (sa * sp)
            q = P * Vx + ex1 * Vy + Q * Vz + Rw * (-ca * sp * wx + cp * (wy + wr + rd))
            c = a1 * Vx + ez1 * Vy + a2 * Vz
            rows.append((P, Q, S, q))
            # step (1): this wheel at sigma_i cap, its own z-row
            sig = C.sigma[i]
            rhs1 = Rw * sig * cap - q
            if straight:
                det = P * a2 - Q * a1
                if abs(det) > thr:
                    xd = (rhs1 * a2 + Q * c) / det
                    zd = (-P * c - a1 * rhs1) / det
                    w, key = 0.0, xd
                else:
                    key = _NAN
            else:
                u, v = P * r + S, a1 * r + (-a1 * dwy + ez1 * Ax)
                det = u * a2 - Q * v
                if abs(det) > thr:
                    w = (rhs1 * a2 + Q * c) / det
                    zd = (-u * c - v * rhs1) / det
                    xd, key = r * w, w
                else:
                    key = _NAN
            good = isf(key) and sig != 0.0 and (key > 0.0 if want > 0 else key < 0.0) and isf(zd)
            cands.append((abs(key), xd, zd, w) if good else None)

        if not solve:
            out = self._planar(C, [False] * 6, True)  # planar rates cannot fail
        else:
            out = self._select(C, rows, cands, ok_in, eta_bad)
        out.eta, out.contact_fail = eta, cfail
        return self._to_user(out)

    def _planar(self, C: _Cmd, rfail: list[bool], fallback: bool) -> _KOut:
        return _KOut([], [], list(C.planar_td), C.planar_xdot, 0.0, C.planar_wz, C.planar_k, rfail, fallback)

    def _select(self, C: _Cmd, rows: list, cands: list, ok_in: list[bool], eta_bad: list[bool]) -> _KOut:
        """Rules 1-4 of ``trctl.rates`` on the six candidates."""
        Rw, cap = self.Rw, C.cap

        def rates_of(xd: float, zd: float, w: float) -> list[float]:
            return [(P * xd + Q * zd + S * w + q) / Rw for (P, Q, S, q) in rows]

        lim = cap * (1 + _CAP_TOL)
        # candidates by (key, index): the first is np.argmin's choice, the first feasible one in this
        # order is rule 2's choice (smallest key among the feasible, first index on ties)
        order = sorted((cands[j][0], j) for j in range(6) if cands[j] is not None)
        any_valid = bool(order)
        td: list[float] = []
        xd = zd = w = 0.0
        k = 0
        if any_valid:
            k = order[0][1]
            _, xd, zd, w = cands[k]
            td = rates_of(xd, zd, w)
            peak = _peak(td)
            if peak > lim:  # rule 2 (NaN compares false, as in the core, and falls back below)
                for _, j in order[1:]:
                    tj = rates_of(*cands[j][1:])
                    if _peak(tj) <= lim:
                        k, td = j, tj
                        _, xd, zd, w = cands[k]
                        break
                else:  # rule 3
                    f = cap / peak
                    td = [t * f for t in td]
                    xd, zd, w = xd * f, zd * f, w * f
                    k = max(range(6), key=lambda j: abs(td[j]))
        rfail = [(not ok_in[i]) or eta_bad[i] or not any_valid for i in range(6)]
        if not all(ok_in) or not any_valid or not math.isfinite(_peak(td)):  # rule 4
            return self._planar(C, rfail, True)
        td = [-cap if t < -cap else cap if t > cap else t for t in td]
        return _KOut([], [], td, xd, zd, w, k, rfail, False)

    def _to_user(self, o: _KOut) -> _KOut:
        if not self.rev:
            return o
        R = _REV
        o.eta = [-o.eta[j] for j in R]
        o.contact_fail = [o.contact_fail[j] for j in R]
        o.theta_dot = [-o.theta_dot[j] for j in R]
        o.rate_fail = [o.rate_fail[j] for j in R]
        o.xdot = -o.xdot
        o.limiting = R[o.limiting]
        return o


class _NumbaKernel:
    """The core's compiled kernels (``trctl._kernel``, the code behind ``contact_angles`` and
    ``wheel_rates``) called directly on preallocated one-sample arrays, skipping the public API's
    per-call set-up. Same interface and frame handling as ``_FastKernel``."""

    def __init__(self, geom: RoverGeometry) -> None:
        from . import _kernel

        self.K = _kernel
        self.L, self.lim = _kernel.link_table(geom)
        self.py = _FastKernel(geom)
        self.g, self.rev = geom, geom.reversed
        self.omega, self.beta, self.bd = np.zeros((1, 3)), np.zeros(1), np.zeros(1)
        self.rho, self.rd, self.psi, self.fb = (
            np.zeros((1, 2)),
            np.zeros((1, 2)),
            np.zeros((1, 6)),
            np.zeros((1, 6)),
        )

    def prepare(self, cmd: DriveCommand) -> _Cmd:
        C = self.py.prepare(cmd)
        v = np.array([[C.xdot0, 0.0, 0.0]])
        C.arrays = (v, np.array(C.sigma), np.array(C.planar_td))
        return C

    def run(self, C: _Cmd, omega, beta, beta_dot, rho, rho_dot, psi, fallback, rates) -> _KOut:
        wx, wy, wz = omega
        r1, r2 = rho
        r1d, r2d = rho_dot
        if self.rev:  # conventions §9
            wx, wy = -wx, -wy
            r1, r2, r1d, r2d = -r2, -r1, -r2d, -r1d
            psi = [psi[j] for j in _REV]
            fallback = [-fallback[j] for j in _REV]
        o, rh, rd = self.omega[0], self.rho[0], self.rd[0]
        o[0], o[1], o[2] = wx, wy, wz
        self.beta[0], self.bd[0] = beta, beta_dot
        rh[0], rh[1], rd[0], rd[1] = r1, r2, r1d, r2d
        self.psi[0] = psi
        self.fb[0] = fallback
        v, sigma, ptd = C.arrays
        eta, failed = self.K.contact_kernel(
            self.omega,
            self.beta,
            self.bd,
            self.rho,
            self.rd,
            self.psi,
            v,
            self.fb,
            C.min_speed,
            self.L,
            self.lim,
        )
        if rates and not C.tip:
            td, xd, zd, wzo, k, rf, fbk, _ = self.K.rates_kernel(
                self.omega, self.beta, self.bd, self.rho, self.rd, self.psi, eta, self.L, self.lim,
                self.g.R_w, C.cap, C.straight, 0.0 if C.straight else C.r, float(C.direction),
                sigma, ptd, C.planar_xdot, C.planar_wz,
            )  # fmt: skip
            out = _KOut([], [], td[0].tolist(), float(xd[0]), float(zd[0]), float(wzo[0]), int(k[0]),
                        rf[0].tolist(), bool(fbk[0]))  # fmt: skip
        else:
            out = self.py._planar(C, [False] * 6, True)
        out.eta, out.contact_fail = eta[0].tolist(), failed[0].tolist()
        return self.py._to_user(out)


class _CoreKernel:
    """The same interface on ``trctl.contact_angles`` / ``trctl.wheel_rates`` (reference path)."""

    def __init__(self, geom: RoverGeometry) -> None:
        self.g = geom

    def prepare(self, cmd: DriveCommand) -> DriveCommand:
        return cmd

    def run(self, cmd, omega, beta, beta_dot, rho, rho_dot, psi, fallback, rates) -> _KOut:
        g = self.g
        st = RoverState(omega=omega, beta=beta, beta_dot=beta_dot, rho=rho, rho_dot=rho_dot, psi=psi)
        ca = contact_angles(g, st, cmd, fallback=np.asarray(fallback, float))
        eta = [float(e) for e in ca.eta[0]]
        cfail = [bool(f) for f in ca.failed[0]]
        if rates:
            w = wheel_rates(g, st, ca.eta, cmd)
            return _KOut(eta, cfail, [float(t) for t in w.theta_dot[0]], float(w.xdot[0]), float(w.zdot[0]),
                         float(w.omega_z[0]), int(w.limiting_wheel[0]), [bool(f) for f in w.failed[0]],
                         bool(w.fallback[0]))  # fmt: skip
        p = planar_rates(g, cmd)
        return _KOut(eta, cfail, [float(t) for t in p.theta_dot], float(p.xdot), 0.0, float(p.omega_z),
                     int(np.argmax(np.abs(p.theta_dot))), [False] * 6, True)  # fmt: skip


_KERNELS = {"auto": None, "numba": _NumbaKernel, "python": _FastKernel, "core": _CoreKernel}


# ---------------------------------------------------------------------------------------------- telemetry
def _telemetry_fields() -> tuple[str, ...]:
    names = [
        "time", "step_id", "f_trctl_active", "f_trctl_algorithm", "f_trctl_control_mode",
        "f_trctl_telem_mode", "f_trctl_speed_ratio", "f_differential_rate", "f_bogie_l_rate",
        "f_bogie_r_rate", "f_wheelie_lm", "f_wheelie_lr", "f_wheelie_rm", "f_wheelie_rr",
        "f_world_x_rate", "f_world_y_rate", "f_world_z_rate", "f_rover_x_rate", "f_rover_y_rate",
        "f_rover_z_rate",
    ]  # fmt: skip
    for base in ("f_contact_angle", "f_theta_dot_cmd", "f_wheel_rate_cmd", "f_wheel_rate_ack",
                 "f_contact_fail", "f_rate_fail"):  # fmt: skip
        names += [f"{base}_{s}" for s, _ in _SUFFIX]
    names += [
        "cmd_radius", "cmd_direction", "xdot_cmd", "zdot_cmd", "omega_z_cmd", "odometry", "limiting_wheel",
        "f_fault_timeout", "f_input_fault", "roll", "pitch", "yaw", "differential", "bogie_l", "bogie_r",
    ]  # fmt: skip
    for base in ("steer", "steer_cmd", "current", "wheel_pos_cmd"):
        names += [f"{base}_{s}" for s, _ in _SUFFIX]
    return tuple(names)


#: Every key of a telemetry record, in order: paper Table 1 names and units plus the time, the command,
#: faults and the inputs (the telemetry contract shared with ``trctl.telemetry``).
TELEMETRY_FIELDS: tuple[str, ...] = _telemetry_fields()


def _f(x: object) -> float:
    try:
        return float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return _NAN


def _fseq(x: object, n: int) -> list[float]:
    """A length-n list of floats from whatever came in; malformed entries become NaN (flagged)."""
    try:
        v = [float(a) for a in x]  # type: ignore[union-attr]
    except (TypeError, ValueError):
        return [_NAN] * n
    return v if len(v) == n else [_NAN] * n


# ---------------------------------------------------------------------------------------------- controller
class Controller:
    """The 8 Hz TRCTL control loop for one rover (module docstring for modes, fallbacks and filters).

    ``step`` never raises: a bad sample or command gives a flagged, safe output (planar or zero rates).
    ``start_step`` is the command-acceptance check and raises ``ValueError`` for an undrivable step.
    """

    def __init__(
        self, geom: RoverGeometry, params: ControllerParams | None = None, *, kernel: str = "auto"
    ) -> None:
        from . import _kernel

        if kernel not in _KERNELS:
            raise ValueError(f"kernel: must be one of {sorted(_KERNELS)}, got {kernel!r}")
        if kernel == "auto":
            kernel = "numba" if _kernel.AVAILABLE else "python"
        self.geom = geom
        self.params = params if params is not None else ControllerParams()
        self.kernel = kernel
        self._kernel = _KERNELS[kernel](geom)
        self.cap = geom.theta_dot_max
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
        self._kcmd = None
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
        self._kcmd = self._kernel.prepare(cmd)
        self._steer_cmd = [float(v) for v in p.psi]
        self._ack = [float(v) for v in p.theta_dot]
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
            self._cmd = self._kcmd = None
            self._steer_cmd, self._ack = [0.0] * 6, [0.0] * 6
            self._timeout = math.inf
            return self._step_reject

    def _rates_from_angles(
        self, t: float, dt_ok: bool, gap: bool, angles, measured
    ) -> tuple[list[float], bool]:
        """Suspension rates: measured where finite, else the filtered backward difference."""
        tau, max_dt = self.params.rate_filter_tau, self.params.max_dt
        lims = (self.geom.beta_limit, self.geom.rho_limit, self.geom.rho_limit)
        out = [0.0, 0.0, 0.0]
        for j in range(3):
            a, m = angles[j], measured[j]
            valid = math.isfinite(a) and abs(a) <= lims[j]
            if math.isfinite(m):
                self._rate_est[j] = m
            elif valid and dt_ok:
                t0 = self._ang_t[j]
                h = t - t0 if math.isfinite(t0) else _NAN
                if math.isfinite(h) and 0.0 < h <= max_dt:
                    diff = (a - self._ang_last[j]) / h
                    self._rate_est[j] += (h / (tau + h)) * (diff - self._rate_est[j])
                elif gap or (math.isfinite(h) and h > max_dt):
                    self._rate_est[j] = 0.0
            if valid and dt_ok:
                self._ang_last[j], self._ang_t[j] = a, t
            out[j] = self._rate_est[j] if math.isfinite(m) or valid else _NAN
        return out, False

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
        if not (meas[0] + meas[1] + meas[2]) * 0.0 == 0.0 and any(math.isinf(m) for m in meas):
            faults.append("infinite measured rate (the rate from the angles is used)")
        (bd, r1d, r2d), _ = self._rates_from_angles(t, dt_ok, gap, (beta, rho[0], rho[1]), meas)
        lim_a, lim_s = P.max_attitude_rate, P.max_suspension_rate
        omega_k = [w if abs(w) <= lim_a else _NAN for w in omega]  # NaN fails every comparison
        bd_k, r1d_k, r2d_k = (v if abs(v) <= lim_s else _NAN for v in (bd, r1d, r2d))
        g = self.geom
        # v * 0.0 is NaN exactly for a non-finite v, so one sum tests a whole group
        if not (
            (omega_k[0] + omega_k[1] + omega_k[2] + bd_k + r1d_k + r2d_k) * 0.0 == 0.0
            and abs(beta) <= g.beta_limit
            and abs(rho[0]) <= g.rho_limit
            and abs(rho[1]) <= g.rho_limit
            and _peak(steer) < _PSI_MAX
        ):
            faults.append("bad state input")
            state_ok = False
        else:
            state_ok = True
        if not sum(v * 0.0 for v in current) + (roll + pitch + yaw) * 0.0 == 0.0:
            faults.append("non-finite current or attitude")

        # ---- odometry and step clock: the previous command held over the elapsed interval
        self.odometry += abs(self._xdot_prev) * dt_int
        self._step_odo += abs(self._xdot_prev) * dt_int
        self._step_heading += abs(self._wz_prev) * dt_int
        for i in range(6):
            self._pos[i] += self._td_prev[i] * dt_int

        # ---- drive step management
        step = s.step
        if step is None:
            if self._step is not None:
                self._step = None
                self._cmd = self._kcmd = None
                self._timeout = math.inf
                self._ack = [0.0] * 6
                self._step_reject = ""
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
        input_fault = bool(faults)
        if self._fault_timeout:
            faults.append(f"drive-step timeout ({self._timeout:.2f} s)")

        # ---- rates
        enabled = P.trctl_enabled
        wheelie = [False] * 4
        if driving:
            adaptive_step = not self._step_planar
            k = self._kernel.run(self._kcmd, omega_k, beta, bd_k, rho, (r1d_k, r2d_k), steer,
                                 self._eta_good, adaptive_step)  # fmt: skip
            for i in range(6):
                if not k.contact_fail[i]:
                    self._eta_good[i] = k.eta[i]
            algorithm = Algorithm.ADAPTIVE if (adaptive_step and not k.fallback) else Algorithm.PLANAR
            td = k.theta_dot
            f = 1.0
            if enabled and state_ok:  # never act on a bogie angle that is not to be trusted
                td, wheelie, f = self._suppress(rho, (r1d_k, r2d_k), current, td)
            elif enabled:
                self._wheelie.reset()
            xdot, zdot, wz = k.xdot * f, k.zdot * f, k.omega_z * f  # f < 1: the cap slowed all six
            td = [max(-self.cap, min(self.cap, v)) for v in td]
            eta, cfail, rfail, limiting = k.eta, k.contact_fail, k.rate_fail, k.limiting
            ack = self._ack
        else:
            algorithm = Algorithm.PLANAR if (not enabled or self._step_planar) else P.algorithm
            td = [0.0] * 6
            xdot = zdot = wz = 0.0
            eta = list(self._eta_good)
            cfail = rfail = [False] * 6
            limiting = -1
            ack = [0.0] * 6
        self._td_prev, self._xdot_prev, self._wz_prev = td, xdot, wz
        active = enabled and driving

        pos = [self._pos[i] + td[i] * DT_NOMINAL for i in range(6)]
        pos_out = pos if P.control_mode == ControlMode.POS else [_NAN] * 6
        sr = _speed_ratio(td, ack) if driving else 0.0
        fault = "; ".join(faults)
        rec = self._record(
            t, s, active, algorithm, sr, (bd, r1d, r2d), wheelie, omega, roll, pitch, yaw, eta, td, ack,
            cfail, rfail, xdot, zdot, wz, limiting, input_fault, beta, rho, steer, current, pos_out,
        )  # fmt: skip
        return ControllerOutput(
            theta_dot=np.array(td), steer_cmd=np.array(self._steer_cmd), wheel_pos_cmd=np.array(pos_out),
            algorithm=algorithm, control_mode=P.control_mode, active=active, driving=driving,
            step_done=self._done, fault_timeout=self._fault_timeout, input_fault=input_fault, fault=fault,
            telemetry=rec,
        )  # fmt: skip

    def _suppress(self, rho, rho_dot, current, td):
        """Wheelie suppression in the internal frame (``trctl.wheelie``); flags back as lm, lr, rm, rr."""
        if not self.geom.reversed:
            return self._wheelie.update(rho, rho_dot, current, td, self.cap)
        R = _REV
        rho_i = (-rho[1], -rho[0])
        rd_i = (-rho_dot[1], -rho_dot[0])
        td2, fl, f = self._wheelie.update(rho_i, rd_i, [current[j] for j in R], [-td[j] for j in R], self.cap)
        # internal right bogie is the user's left (conventions §9)
        return [-td2[j] for j in R], [fl[2], fl[3], fl[0], fl[1]], f

    def _record(self, t, s, active, algorithm, sr, rates, wheelie, omega, roll, pitch, yaw, eta, td,
                ack, cfail, rfail, xdot, zdot, wz, limiting, input_fault, beta, rho, steer, current,
                pos):  # fmt: skip
        """The telemetry record, values in ``TELEMETRY_FIELDS`` order (one zip: this runs at 8 Hz)."""
        P = self.params
        if P.telem_mode == TelemMode.WORLD:
            world, rover = _world_rates(omega, roll, pitch, yaw), (_NAN, _NAN, _NAN)
        else:
            world, rover = (_NAN, _NAN, _NAN), omega
        cm = 100.0 * self.geom.R_w
        st = self._step
        X = _TLM_GET
        v = [
            t, st.step_id if st is not None else -1, active, int(algorithm), int(P.control_mode),
            int(P.telem_mode), min(1.0, max(0.0, sr)),  # Table 1: clipped to [0, 1]
            rates[0], rates[1], rates[2], *wheelie, *world, *rover, *X(eta), *X(td),
        ]  # fmt: skip
        v += [x * cm for x in X(td)]
        v += [x * cm for x in X(ack)]
        v += X(cfail)
        v += X(rfail)
        v += [
            st.radius if st is not None else _NAN, st.direction if st is not None else 0, xdot, zdot, wz,
            self.odometry, limiting, self._fault_timeout, input_fault, roll, pitch, yaw, beta, rho[0], rho[1],
            *X(steer), *X(self._steer_cmd), *X(current), *X(pos),
        ]  # fmt: skip
        return dict(zip(TELEMETRY_FIELDS, v, strict=True))

    def _stopped(self, s: object, fault: str) -> ControllerOutput:
        """Zero rates and a complete record after an internal error."""
        self._td_prev, self._xdot_prev, self._wz_prev = [0.0] * 6, 0.0, 0.0
        nan6 = [_NAN] * 6
        t = _f(getattr(s, "time", _NAN))
        rec = {k: _NAN for k in TELEMETRY_FIELDS}
        rec.update(
            {
                k: False
                for k in TELEMETRY_FIELDS
                if k.startswith(("f_wheelie", "f_contact_fail", "f_rate_fail"))
            }
        )
        rec.update({f"f_theta_dot_cmd_{x}": 0.0 for x, _ in _SUFFIX})
        rec.update({f"f_wheel_rate_cmd_{x}": 0.0 for x, _ in _SUFFIX})
        rec.update({f"f_wheel_rate_ack_{x}": 0.0 for x, _ in _SUFFIX})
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
