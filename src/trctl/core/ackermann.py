"""Planar (double-Ackermann) baseline: how the rover drives without TRCTL (paper Sec. 1, eqs 11-15).

Each wheel's rolling direction is perpendicular to the line from the instantaneous centre of rotation
(ICR, body (0, r), conventions §6) to its flat-ground centre; its speed is proportional to that
distance; the farthest wheel turns at the cap. Eqs 12-15 assume equal front and rear lateral offsets
and use x_fm, x_mr; here every wheel's own flat-ground position is used, which is the same where the
paper's assumptions hold and correct where they do not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import frames
from .geometry import WHEEL_NAMES, RoverGeometry
from .state import DriveCommand

__all__ = ["PlanarRates", "check_steering", "planar_rates"]


@dataclass(frozen=True)
class PlanarRates:
    """Steering angles ``psi`` (6,), wheel rates ``theta_dot`` (6,), and the body motion they make:
    ``xdot`` (m/s) and ``omega_z`` (rad/s). Wheel order LF, RF, LM, RM, LR, RR; user frame."""

    psi: np.ndarray
    theta_dot: np.ndarray
    xdot: float
    omega_z: float


@lru_cache(maxsize=256)
def planar_internal(geom: RoverGeometry, cmd: DriveCommand) -> PlanarRates:
    """Planar rates in the internal frame; cached (the controller asks for the same command every
    cycle), so the arrays are read-only."""
    res = _planar_uncached(geom, cmd)
    for a in (res.psi, res.theta_dot):
        a.flags.writeable = False
    return res


@lru_cache(maxsize=256)
def rolling_sense(geom: RoverGeometry, cmd: DriveCommand) -> np.ndarray:
    """Sign of each wheel's planar rate, internal frame: the sense TRCTL may not reverse (rule 1)."""
    s = np.sign(planar_internal(geom, cmd).theta_dot)
    s.flags.writeable = False
    return s


def _planar_uncached(geom: RoverGeometry, cmd: DriveCommand) -> PlanarRates:
    cap = cmd.cap(geom.theta_dot_max)
    p = geom.wheel_positions
    x, y = p[:, 0], p[:, 1]
    if cmd.is_straight:
        td = np.full(6, cmd.direction * cap)
        return PlanarRates(np.zeros(6), td, cmd.direction * geom.R_w * cap, 0.0)
    r = cmd.radius
    lateral = r - y  # ICR - A = (-x, r - y); the wheel moves along omega_z (r - y, x)
    dist = np.hypot(x, lateral)
    if np.any(dist == 0.0):
        raise ValueError(f"radius: {r} m puts the ICR on a wheel centre; it cannot roll")
    with np.errstate(divide="ignore"):
        psi = np.arctan(np.divide(x, lateral))
    # The speed-to-rate sign: +1 where the wheel's x axis points along omega_z (r - y, x)
    along = np.where(lateral != 0.0, np.sign(lateral), 1.0)
    w_mag = geom.R_w * cap / dist.max()
    omega_z = (cmd.direction if cmd.is_turn_in_place else cmd.direction * math.copysign(1.0, r)) * w_mag
    td = np.clip(omega_z * along * dist / geom.R_w, -cap, cap)  # rounding must not cross the cap
    return PlanarRates(psi, td, r * omega_z, omega_z)


def check_steering(geom: RoverGeometry, cmd: DriveCommand) -> None:
    """Raise ``ValueError`` if ``cmd`` needs steering beyond the rover's (``geom.steer_limit``, fixed
    middle wheels). Check a command before it is driven; the control loop never raises."""
    psi = planar_internal(geom, frames.cmd_in(geom, cmd)).psi
    radius = cmd.radius
    fixed = ~geom.steerable_mask
    bad_fixed = fixed & (np.abs(psi) > 1e-12)
    bad_steer = ~fixed & (np.abs(psi) > geom.steer_limit)
    for i in np.flatnonzero(bad_fixed | bad_steer):
        raise ValueError(
            f"radius: {radius} m needs {math.degrees(psi[i]):.1f} deg of steering on "
            f"{WHEEL_NAMES[i]}, beyond its limit of "
            f"{0.0 if fixed[i] else math.degrees(geom.steer_limit):.1f} deg"
        )


def planar_rates(geom: RoverGeometry, cmd: DriveCommand) -> PlanarRates:
    """Double-Ackermann steering angles and wheel rates for ``cmd``, the fastest wheel at the cap.

    Straight: ``theta_dot = direction * theta_dot_max`` for all wheels (eq 11). Arcs: eqs 12-15,
    generalised to each wheel's own distance from the ICR. Turn in place: the ICR at O. The
    steering is returned whatever the rover's steering range; ``check_steering`` tells whether it
    can be driven.

    Parameters: ``geom`` — the rover; ``cmd`` — the drive command (signed radius and direction,
    conventions §6).

    >>> import math, trctl
    >>> p = trctl.planar_rates(trctl.RoverGeometry.preset("curiosity"), trctl.DriveCommand(math.inf, 1))
    >>> bool((p.psi == 0).all())
    True
    """
    res = planar_internal(geom, frames.cmd_in(geom, cmd))
    if not geom.reversed:
        return res
    return PlanarRates(
        psi=frames.wheels_out(geom, res.psi, odd=False),
        theta_dot=frames.wheels_out(geom, res.theta_dot, odd=True),
        xdot=-res.xdot,
        omega_z=res.omega_z,
    )
