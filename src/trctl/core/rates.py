"""Idealised no-slip wheel-rate commands (paper Sec. 2.7, Appendices B and C).

Step (1): for each wheel i, put it at the cap (``theta_dot_i = sigma_i theta_dot_max``) and solve its
own x-row and z-row (``kinematics.rows``) for the body motion: (xdot, zdot) straight (omega_z = 0,
eq 76), (omega_z, zdot) with xdot = r omega_z on arcs (eq 77). The 2x2 determinant is cos(psi_i)
straight; on arcs it vanishes only where the wheel would roll perpendicular to its own motion about
the ICR (for a wheel steered along its arc: the ICR on the wheel). Nothing divides by a_i2 (the
paper's c_i, d_i, e_i route gives the same numbers otherwise). Step (2): all six rates from that motion.

The paper picks the candidate with the smallest |xdot| (|omega_z| on arcs). With the flat-ground
contact angles the six z-rows are not mutually consistent, so at that motion another wheel can exceed
the cap (about 1.18x on LR during a steep LF climb). The paper is silent; trctl decides (documented in
``docs/user-guide.md``):

1. candidates that would reverse their wheel (wrong sign) or are singular are skipped;
2. among the rest, the slowest candidate whose six rates all stay within the cap is taken — it is a
   consistent body motion with its wheel exactly at the cap;
3. if no candidate stays within the cap, the slowest one is taken and all six rates are scaled
   uniformly so the fastest wheel is at the cap (``scaled``); ratios between wheels are kept;
4. if no candidate is valid, or an input is bad, the sample falls back to the planar rates
   (``fallback``) and the wheels concerned are flagged in ``failed``.

A rate that leaves ``wheel_rates`` is always finite and within the cap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _kernel, frames
from .ackermann import planar_internal, rolling_sense
from .contact import input_valid, sanitized
from .geometry import RoverGeometry
from .kinematics import Rows, chain, known_motion, rows
from .state import DriveCommand, RoverState
from .tolerances import CAP_TOL, SINGULAR

__all__ = ["WheelRates", "wheel_rates", "wheel_rates_for_velocity"]


@dataclass(frozen=True)
class WheelRates:
    """Wheel-rate commands and the body motion behind them.

    - ``theta_dot`` (N, 6): drive-motor rates, rad/s (conventions §8), |theta_dot| <= cap.
    - ``xdot``, ``zdot``, ``omega_z`` (N,): body motion of O that the rates realise.
    - ``limiting_wheel`` (N,): index of the wheel at the cap.
    - ``failed`` (N, 6): the wheel's rate could not be computed from its inputs.
    - ``fallback`` (N,): the sample uses the planar rates (turn in place, bad input, no candidate).
    - ``scaled`` (N,): no consistent candidate stayed within the cap; rates were scaled (rule 3).
    """

    theta_dot: np.ndarray
    xdot: np.ndarray
    zdot: np.ndarray
    omega_z: np.ndarray
    limiting_wheel: np.ndarray
    failed: np.ndarray
    fallback: np.ndarray
    scaled: np.ndarray


def _rows_for(geom: RoverGeometry, s: RoverState, eta: np.ndarray) -> Rows:
    ch = chain(geom, s.beta, s.rho)
    m = known_motion(ch, s.omega[:, 0], s.omega[:, 1], s.beta_dot, s.rho_dot)
    return rows(geom, ch, m, s.psi, eta)


def _solve_candidates(
    R: Rows, cmd: DriveCommand, sigma: np.ndarray, cap: float, Rw: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step (1) for every wheel: xdot, zdot, omega_z (N, 6) with wheel i at sigma_i cap; validity."""
    rhs1 = Rw * sigma * cap - R.q
    rhs2 = -R.c
    with np.errstate(divide="ignore", invalid="ignore"):
        if cmd.is_straight:
            det = R.P * R.a2 - R.Q * R.a1
            xdot = (rhs1 * R.a2 - R.Q * rhs2) / det
            zdot = (R.P * rhs2 - R.a1 * rhs1) / det
            wz = np.zeros_like(xdot)
            key, want = xdot, float(cmd.direction)
            scale = 1.0
        else:
            r = cmd.radius
            u = R.P * r + R.S
            v = R.a1 * r + R.a3
            det = u * R.a2 - R.Q * v
            wz = (rhs1 * R.a2 - R.Q * rhs2) / det
            zdot = (u * rhs2 - v * rhs1) / det
            xdot = r * wz
            key, want = wz, cmd.direction * math.copysign(1.0, r)
            scale = max(1.0, abs(r))
    valid = (np.abs(det) > SINGULAR * scale) & (np.sign(key) == want) & np.isfinite(key)
    valid &= np.isfinite(zdot) & (sigma != 0)
    return xdot, zdot, wz, valid


def _empty(n: int) -> WheelRates:
    return WheelRates(
        np.empty((n, 6)),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n, dtype=np.int64),
        np.empty((n, 6), dtype=bool),
        np.empty(n, dtype=bool),
        np.empty(n, dtype=bool),
    )


def _check_out(out: WheelRates, n: int) -> None:
    for f, shape, dtype in (
        ("theta_dot", (n, 6), np.float64),
        ("xdot", (n,), np.float64),
        ("zdot", (n,), np.float64),
        ("omega_z", (n,), np.float64),
        ("limiting_wheel", (n,), np.int64),
        ("failed", (n, 6), np.bool_),
        ("fallback", (n,), np.bool_),
        ("scaled", (n,), np.bool_),
    ):
        a = getattr(out, f)
        if not isinstance(a, np.ndarray) or a.shape != shape or a.dtype != dtype or not a.flags.c_contiguous:
            raise ValueError(
                f"out.{f}: expected a C-contiguous {np.dtype(dtype).name} array of shape {shape}"
            )


def _rates_kernel(
    geom: RoverGeometry, s: RoverState, eta: np.ndarray, cmd: DriveCommand, out: WheelRates | None = None
) -> WheelRates:
    """The compiled rates path, internal frame; ``eta`` (N, 6) or one row (1, 6)."""
    planar = planar_internal(geom, cmd)
    L, lim = _kernel.link_table(geom)
    res = out if out is not None else _empty(s.n)
    command = (
        geom.R_w,
        cmd.cap(geom.theta_dot_max),
        cmd.is_straight,
        0.0 if cmd.is_straight else cmd.radius,
        float(cmd.direction),
    )
    _kernel.rates_into(
        (s.omega, s.beta, s.beta_dot, s.rho, s.rho_dot, s.psi),
        eta,
        L,
        lim,
        command,
        rolling_sense(geom, cmd),
        (planar.theta_dot, planar.xdot, planar.omega_z),
        (
            res.theta_dot,
            res.xdot,
            res.zdot,
            res.omega_z,
            res.limiting_wheel,
            res.failed,
            res.fallback,
            res.scaled,
        ),
    )
    return res


def _rates_block(geom: RoverGeometry, s: RoverState, eta: np.ndarray, cmd: DriveCommand) -> WheelRates:
    """The vectorised numpy reference of steps (1)-(2) and rules 1-4 (the compiled kernel must agree)."""
    n = s.n
    cap = cmd.cap(geom.theta_dot_max)
    Rw = geom.R_w
    planar = planar_internal(geom, cmd)
    ok_in = input_valid(geom, s)
    eta_bad = ~np.isfinite(eta) | (np.abs(np.nan_to_num(eta)) >= math.pi / 2)
    eta0 = np.where(eta_bad, 0.0, eta)
    R = _rows_for(geom, sanitized(s), eta0)
    sigma = np.broadcast_to(rolling_sense(geom, cmd), (n, 6))
    xk, zk, wk, valid = _solve_candidates(R, cmd, sigma, cap, Rw)
    key = np.abs(wk if not cmd.is_straight else xk)
    rows_n = np.arange(n)

    # Paper's choice among valid candidates (rule 2 checks it first, it is almost always feasible).
    k = np.argmin(np.where(valid, key, np.inf), axis=1)
    any_valid = valid.any(axis=1)
    xd, zd, wz = xk[rows_n, k], zk[rows_n, k], wk[rows_n, k]
    td = R.rate_times_rw(xd[:, None], np.zeros((1, 1)), zd[:, None], wz[:, None]) / Rw
    over = any_valid & (np.abs(td).max(axis=1) > cap * (1 + CAP_TOL))
    if over.any():  # rule 2: look at the other candidates of those samples only
        i = np.flatnonzero(over)
        Ri = [getattr(R, f)[i] for f in ("P", "Q", "S", "q")]
        all_td = (
            Ri[0][:, None, :] * xk[i][:, :, None]
            + Ri[1][:, None, :] * zk[i][:, :, None]
            + Ri[2][:, None, :] * wk[i][:, :, None]
            + Ri[3][:, None, :]
        ) / Rw  # (n_over, candidate, wheel)
        feasible = valid[i] & (np.abs(all_td).max(axis=2) <= cap * (1 + CAP_TOL))
        has = feasible.any(axis=1)
        kf = np.argmin(np.where(feasible, key[i], np.inf), axis=1)
        j = i[has]
        k[j] = kf[has]
        xd[j], zd[j], wz[j] = xk[j, k[j]], zk[j, k[j]], wk[j, k[j]]
        td[j] = all_td[has, kf[has]]
        over[j] = False
    scaled = over.copy()
    if scaled.any():  # rule 3
        f = cap / np.abs(td[scaled]).max(axis=1)
        td[scaled] *= f[:, None]
        xd[scaled] *= f
        zd[scaled] *= f
        wz[scaled] *= f
        k[scaled] = np.argmax(np.abs(td[scaled]), axis=1)

    overflow = ~np.isfinite(td).all(axis=1)
    fallback = np.asarray(~ok_in.all(axis=1) | ~any_valid | overflow)
    # bad inputs flag their own wheels; with good inputs but no usable candidate, all six failed
    failed = ~ok_in | eta_bad | np.asarray((~any_valid | overflow) & ok_in.all(axis=1))[:, None]
    if fallback.any():  # rule 4
        td[fallback] = planar.theta_dot
        xd[fallback] = planar.xdot
        zd[fallback] = 0.0
        wz[fallback] = planar.omega_z
        k[fallback] = int(np.argmax(np.abs(planar.theta_dot)))
        scaled &= ~fallback
    np.clip(td, -cap, cap, out=td)
    return WheelRates(td, xd, zd, wz, k, failed, fallback, scaled)


def _turn_in_place(geom: RoverGeometry, n: int, cmd: DriveCommand) -> WheelRates:
    p = planar_internal(geom, cmd)
    return WheelRates(
        theta_dot=np.tile(p.theta_dot, (n, 1)),
        xdot=np.full(n, p.xdot),
        zdot=np.zeros(n),
        omega_z=np.full(n, p.omega_z),
        limiting_wheel=np.full(n, int(np.argmax(np.abs(p.theta_dot))), dtype=np.int64),
        failed=np.zeros((n, 6), dtype=bool),
        fallback=np.ones(n, dtype=bool),
        scaled=np.zeros(n, dtype=bool),
    )


def _out(geom: RoverGeometry, w: WheelRates, out: WheelRates | None = None) -> WheelRates:
    if geom.reversed:
        w = WheelRates(
            theta_dot=frames.wheels_out(geom, w.theta_dot, odd=True),
            xdot=-w.xdot,
            zdot=w.zdot,
            omega_z=w.omega_z,
            limiting_wheel=frames.wheel_index_out(geom, w.limiting_wheel),
            failed=frames.wheels_out(geom, w.failed, odd=False),
            fallback=w.fallback,
            scaled=w.scaled,
        )
    if out is None or out is w:
        return w
    for f in WheelRates.__dataclass_fields__:
        getattr(out, f)[...] = getattr(w, f)
    return out


def _one_sample(w: WheelRates, scalar: bool) -> WheelRates:
    """The single sample of ``w`` without its sample axis where the input had none (``RoverState.scalar``)."""
    return WheelRates(*(getattr(w, f)[0] for f in WheelRates.__dataclass_fields__)) if scalar else w


def wheel_rates(
    geom: RoverGeometry,
    state: RoverState,
    eta: np.ndarray,
    cmd: DriveCommand,
    *,
    out: WheelRates | None = None,
) -> WheelRates:
    """TRCTL wheel-rate commands, the fastest wheel at the cap (Sec. 2.7 steps 1 and 2).

    ``eta`` (N, 6) or (6,) are the contact angles (from ``contact_angles``). A turn in place always
    uses the planar rates (Sec. 6). See the module docstring for the cap and fallback rules. ``out``: a
    ``WheelRates`` of C-contiguous arrays of the shapes and dtypes above (float64; ``limiting_wheel``
    int64; flags bool) to write the results into and return, instead of new arrays.

    Parameters: ``geom`` — the rover; ``state`` — the sensed state, N samples (conventions §4);
    ``eta`` — contact angles, rad (conventions §7); ``cmd`` — the drive command (conventions §6);
    ``out`` — arrays to write into (above).
    Returns ``WheelRates``: ``theta_dot`` (N, 6), rad/s (conventions §8), the chosen body motion and
    the flags; for a ``state.scalar`` state (one sample without a sample axis) with (6,) ``eta`` and no
    ``out``: (6,) and scalars.
    """
    s = frames.state_in(geom, state)
    if out is not None:
        _check_out(out, s.n)
    c = frames.cmd_in(geom, cmd)
    e = np.asarray(eta, dtype=float)
    if e.shape != (s.n, 6):
        e = np.broadcast_to(e, (s.n, 6))[:1] if s.n > 0 else np.broadcast_to(e, (0, 6))
    e = frames.wheels_in(geom, e, odd=True)
    one = state.scalar and out is None and np.ndim(eta) <= 1
    if c.is_turn_in_place:
        return _one_sample(_out(geom, _turn_in_place(geom, s.n, c), out), one)
    return _one_sample(_out(geom, _rates_kernel(geom, s, e, c, None if geom.reversed else out), out), one)


def wheel_rates_for_velocity(
    geom: RoverGeometry, state: RoverState, eta: np.ndarray, v_body: np.ndarray
) -> WheelRates:
    """All six no-slip rates for a *given* body velocity ``v_body`` (N, 3) (ydot included) and the
    state's omega_z (Sec. 2.8 verification entry point).

    No cap is applied: these are the ideal rates of a known motion, compared against a simulator.
    ``failed`` marks wheels with bad inputs (their rate is NaN); ``limiting_wheel`` is the fastest.

    Parameters: ``geom`` — the rover; ``state`` — the sensed state; ``eta`` — contact angles (N, 6),
    rad (conventions §7); ``v_body`` — velocity of O in body axes, m/s (conventions §6).
    """
    s = frames.state_in(geom, state)
    e = frames.wheels_in(geom, np.broadcast_to(np.asarray(eta, dtype=float), (s.n, 6)), odd=True)
    v = frames.vector_in(geom, np.broadcast_to(np.asarray(v_body, dtype=float), (s.n, 3)))
    ok = input_valid(geom, s) & np.isfinite(e) & np.isfinite(v).all(axis=1)[:, None]
    R = _rows_for(geom, sanitized(s), np.nan_to_num(e))
    wz = s.omega[:, 2]
    td = R.rate_times_rw(v[:, 0:1], v[:, 1:2], v[:, 2:3], wz[:, None]) / geom.R_w
    td = np.where(ok, td, np.nan)
    n = s.n
    out = WheelRates(
        theta_dot=td,
        xdot=v[:, 0].copy(),
        zdot=v[:, 2].copy(),
        omega_z=wz.copy(),
        limiting_wheel=np.argmax(np.abs(np.nan_to_num(td)), axis=1),
        failed=~ok,
        fallback=np.zeros(n, dtype=bool),
        scaled=np.zeros(n, dtype=bool),
    )
    return _one_sample(_out(geom, out), state.scalar and np.ndim(eta) <= 1 and np.ndim(v_body) <= 1)
