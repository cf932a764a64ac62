"""Contact-angle estimation (paper Sec. 2.6, eqs 10-40).

The wheel-centre velocity is composed down the rigid-body chain (eqs 16-24) from the body velocity of
O and the measured attitude and suspension rates, expressed in the wheel frame (eqs 34-39), and the
contact angle read from it (eq 40, conventions §7). The real algorithm uses the flat-ground
approximation of the body velocity (eqs 10-15); the verification entry point takes the true one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _kernel, frames
from .ackermann import planar_internal
from .geometry import RoverGeometry
from .kinematics import ON_BOGIE, SIDE, chain, contact_axes, known_motion, wheel_velocity
from .state import DriveCommand, RoverState
from .tolerances import PSI_MAX

__all__ = ["ContactAngles", "contact_angles", "contact_angles_for_velocity", "input_valid"]

#: Below this fraction of R_w * theta_dot_max the wheel-frame speed gives no usable direction.
MIN_SPEED_FRACTION = 1e-3


@dataclass(frozen=True)
class ContactAngles:
    """``eta`` (N, 6) contact angles, rad (conventions §7); ``failed`` (N, 6) True where the angle
    could not be estimated (bad input, or a wheel-frame speed too small to give a direction) and
    ``eta`` holds the caller's fallback value instead."""

    eta: np.ndarray
    failed: np.ndarray


def input_valid(geom: RoverGeometry, s: RoverState) -> np.ndarray:
    """``(N, 6)``: True where every input that wheel's kinematics uses is finite and in range.

    A wheel depends on omega, beta, beta_dot, its side's rho and rho_dot, and its own psi. Angles
    beyond ``geom.beta_limit`` / ``geom.rho_limit``, |psi| >= pi/2, and rates beyond
    ``geom.rate_limit`` are not physical and are rejected.
    """
    # |x| <= limit is False for NaN, so these comparisons also reject non-finite entries
    w = geom.rate_limit
    with np.errstate(invalid="ignore"):
        common = (np.abs(s.omega) <= w).all(axis=1) & (np.abs(s.beta_dot) <= w)
        common &= np.abs(s.beta) <= geom.beta_limit
        side = (np.abs(s.rho_dot) <= w) & (np.abs(s.rho) <= geom.rho_limit)
        psi_ok = np.isfinite(s.psi) & (np.abs(s.psi) < PSI_MAX)
    side_of_wheel = np.where(SIDE > 0, 0, 1)
    per_wheel = np.where(ON_BOGIE, side[:, side_of_wheel], True)
    return common[:, None] & per_wheel & psi_ok


def sanitized(s: RoverState) -> RoverState:
    """The state with every non-finite entry replaced by 0, so arithmetic on it raises no warnings;
    the samples it touched must be masked by ``input_valid``."""
    return RoverState(
        **{
            k: np.nan_to_num(getattr(s, k), nan=0.0, posinf=0.0, neginf=0.0)
            for k in ("omega", "beta", "beta_dot", "rho", "rho_dot", "psi")
        }
    )


def _contact_internal(
    geom: RoverGeometry,
    s: RoverState,
    v_body: np.ndarray,
    fallback: np.ndarray,
    min_speed: float,
    out: ContactAngles | None = None,
) -> ContactAngles:
    """The compiled contact-angle path, internal frame; ``v_body`` and ``fallback`` may be one row."""
    L, lim = _kernel.link_table(geom)
    res = out if out is not None else ContactAngles(np.empty((s.n, 6)), np.empty((s.n, 6), dtype=bool))
    state = (s.omega, s.beta, s.beta_dot, s.rho, s.rho_dot, s.psi)
    _kernel.contact_into(
        state, v_body, fallback, min_speed, L, lim, res.eta, res.failed, np.empty((0, 6), dtype=bool)
    )
    return res


def _contact_numpy(
    geom: RoverGeometry, s: RoverState, v_body: np.ndarray, fallback: np.ndarray, min_speed: float
) -> ContactAngles:
    """The vectorised numpy reference of the contact-angle path (the compiled kernel must agree)."""
    ok = input_valid(geom, s)
    s0 = sanitized(s)
    ch = chain(geom, s0.beta, s0.rho)
    m = known_motion(ch, s0.omega[:, 0], s0.omega[:, 1], s0.beta_dot, s0.rho_dot)
    v = np.nan_to_num(v_body, nan=0.0, posinf=0.0, neginf=0.0)
    ok &= np.isfinite(v_body).all(axis=1)[:, None]
    Vx, Vy, Vz = wheel_velocity(ch, m, v, s0.omega[:, 2])
    ax = contact_axes(ch, s0.psi, None)  # wheel frame (eqs 34-39)
    vx = ax.ex[0] * Vx + ax.ex[1] * Vy + ax.ex[2] * Vz
    vz = ax.ez[0] * Vx + ax.ez[1] * Vy + ax.ez[2] * Vz
    ok &= np.abs(vx) >= min_speed
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        eta = -np.arctan(vz / vx)  # eq 40: arctan of the ratio keeps eta in (-pi/2, pi/2) reversing
    failed = ~ok | ~np.isfinite(eta)
    fb = np.nan_to_num(fallback, nan=0.0, posinf=0.0, neginf=0.0)  # a NaN fallback must not leak out
    return ContactAngles(np.where(failed, fb, eta), failed)


def _fallback_internal(geom: RoverGeometry, fallback: np.ndarray | float, n: int) -> np.ndarray:
    """The caller's fallback angles as (N, 6) or one row (1, 6), internal frame; non-finite entries
    count as 0 (the kernel and the numpy path both replace them)."""
    if isinstance(fallback, float | int):
        return np.full((1, 6), -float(fallback) if geom.reversed else float(fallback))
    f = np.asarray(fallback, dtype=float)
    if f.ndim < 2 or f.shape[0] != n:
        f = np.broadcast_to(f, (n, 6))[:1] if n > 0 else np.broadcast_to(f, (0, 6))
    return frames.wheels_in(geom, f, odd=True)


def _check_out(out: ContactAngles, n: int) -> None:
    if out.eta.shape != (n, 6) or out.eta.dtype != np.float64 or not out.eta.flags.c_contiguous:
        raise ValueError(f"out.eta: expected a C-contiguous float64 array of shape ({n}, 6)")
    if out.failed.shape != (n, 6) or out.failed.dtype != np.bool_ or not out.failed.flags.c_contiguous:
        raise ValueError(f"out.failed: expected a C-contiguous bool array of shape ({n}, 6)")


def _out(geom: RoverGeometry, c: ContactAngles, out: ContactAngles | None = None) -> ContactAngles:
    if not geom.reversed:
        return c
    eta, failed = frames.wheels_out(geom, c.eta, odd=True), frames.wheels_out(geom, c.failed, odd=False)
    if out is None:
        return ContactAngles(eta, failed)
    out.eta[...] = eta
    out.failed[...] = failed
    return out


def _one_sample(c: ContactAngles, scalar: bool) -> ContactAngles:
    """The single sample of ``c`` without its sample axis where the input had none (``RoverState.scalar``)."""
    return ContactAngles(c.eta[0], c.failed[0]) if scalar else c


def contact_angles(
    geom: RoverGeometry,
    state: RoverState,
    cmd: DriveCommand,
    *,
    fallback: np.ndarray | float = 0.0,
    min_speed: float | None = None,
    out: ContactAngles | None = None,
) -> ContactAngles:
    """Estimate each wheel's contact angle with the flat-ground velocity approximation (Sec. 2.6).

    The velocity of O is taken as ``(xdot_0, 0, 0)`` (eq 10): ``dir R_w theta_dot_max`` straight
    (eq 11), scaled by |r| over the farthest wheel's distance from the ICR on arcs (eqs 12-15), 0 for
    a turn in place; attitude and suspension rates are the measured ones (eqs 16-24). Wheels whose
    inputs are bad or whose wheel-frame speed is below ``min_speed`` (default 1e-3 R_w theta_dot_max)
    are flagged in ``failed`` and given ``fallback`` (scalar, (6,) or (N, 6); the controller passes the
    last good estimate). ``out``: a ``ContactAngles`` of C-contiguous arrays (N, 6) (float64, bool) to
    write the results into and return, instead of new arrays.

    Parameters: ``geom`` — the rover; ``state`` — the sensed state, N samples (conventions §4);
    ``cmd`` — the drive command (conventions §6); ``fallback`` — angle (rad) of a wheel that cannot be
    estimated; ``min_speed`` — wheel-frame speed (m/s) below which a wheel's direction is unusable;
    ``out`` — arrays to write into (above).
    Returns ``ContactAngles``: ``eta`` (N, 6), rad, > 0 climbing (conventions §7), and ``failed``;
    (6,) each for a ``state.scalar`` state (one sample without a sample axis) and no ``out``.
    """
    s = frames.state_in(geom, state)
    if out is not None:
        _check_out(out, s.n)
    xdot0 = planar_internal(geom, frames.cmd_in(geom, cmd)).xdot
    v = np.array([[xdot0, 0.0, 0.0]])  # the same for every sample
    ms = MIN_SPEED_FRACTION * geom.R_w * cmd.cap(geom.theta_dot_max) if min_speed is None else min_speed
    res = _contact_internal(
        geom, s, v, _fallback_internal(geom, fallback, s.n), ms, None if geom.reversed else out
    )
    return _one_sample(_out(geom, res, out), state.scalar and out is None and np.ndim(fallback) <= 1)


def contact_angles_for_velocity(
    geom: RoverGeometry,
    state: RoverState,
    v_body: np.ndarray,
    *,
    fallback: np.ndarray | float = 0.0,
    min_speed: float = 1e-9,
) -> ContactAngles:
    """Contact angles for a *given* body velocity of O, ``v_body`` (N, 3) or (3,), m/s (Sec. 2.8).

    This is the verification entry point: fed a simulator's true body velocity it must reproduce the
    geometric no-slip contact angles. omega (including omega_z) and the suspension rates come from
    ``state``.

    Parameters: ``geom`` — the rover; ``state`` — the sensed state; ``v_body`` — velocity of O in body
    axes (conventions §6); ``fallback`` — angle of a wheel that cannot be estimated; ``min_speed`` —
    wheel-frame speed (m/s) below which a wheel's direction is unusable.
    """
    s = frames.state_in(geom, state)
    v = np.asarray(v_body, dtype=float)
    v = frames.vector_in(geom, v.reshape(1, 3) if v.shape == (3,) else np.broadcast_to(v, (s.n, 3)))
    res = _contact_internal(geom, s, v, _fallback_internal(geom, fallback, s.n), min_speed)
    return _one_sample(_out(geom, res), state.scalar and np.ndim(v_body) <= 1 and np.ndim(fallback) <= 1)
