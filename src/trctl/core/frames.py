"""Conversion between the user's frame and the internal (paper) frame of a reversed rover (§9).

For ``geom.reversed`` the internal frame is the user's turned 180 deg about z. Every public function of
the core converts its inputs with ``*_in`` and its outputs with ``*_out``; for other rovers these are
identities that return their argument unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import REVERSED_WHEELS, RoverGeometry
from .state import DriveCommand, RoverState

_FLIP_XY = np.array([-1.0, -1.0, 1.0])


def arrays_in(
    geom: RoverGeometry, omega, beta, beta_dot, rho, rho_dot, psi
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The state fields (leading sample axis) in the internal frame (§9); unchanged if not reversed."""
    if not geom.reversed:
        return omega, beta, beta_dot, rho, rho_dot, psi
    return omega * _FLIP_XY, beta, beta_dot, -rho[:, ::-1], -rho_dot[:, ::-1], psi[:, REVERSED_WHEELS]


def state_in(geom: RoverGeometry, s: RoverState) -> RoverState:
    if not geom.reversed:
        return s
    o, b, bd, r, rd, p = arrays_in(geom, s.omega, s.beta, s.beta_dot, s.rho, s.rho_dot, s.psi)
    return RoverState(omega=o, beta=b, beta_dot=bd, rho=r, rho_dot=rd, psi=p)


def cmd_in(geom: RoverGeometry, c: DriveCommand) -> DriveCommand:
    return c.reversed_frame() if geom.reversed else c


def vector_in(geom: RoverGeometry, v: np.ndarray) -> np.ndarray:
    """A body-frame vector (…, 3) such as v_body; the transform is its own inverse."""
    return v * _FLIP_XY if geom.reversed else v


vector_out = vector_in


def wheels_in(geom: RoverGeometry, a: np.ndarray, *, odd: bool) -> np.ndarray:
    """A per-wheel array (…, 6); ``odd`` quantities change sign with the frame (eta, theta_dot)."""
    if not geom.reversed:
        return a
    a = a[..., REVERSED_WHEELS]
    return -a if odd else a


wheels_out = wheels_in


def scalar_x(geom: RoverGeometry, x: np.ndarray | float) -> np.ndarray | float:
    """A scalar along body x or y (xdot, ydot): sign flips for a reversed rover."""
    return -x if geom.reversed else x


def wheel_index_out(geom: RoverGeometry, k: np.ndarray) -> np.ndarray:
    return REVERSED_WHEELS[k] if geom.reversed else k


_REV_LIST = [int(i) for i in REVERSED_WHEELS]


def pair_in(geom: RoverGeometry, lr: tuple[float, float]) -> tuple[float, float]:
    """A (left, right) bogie quantity (rho, rho_dot) as plain floats; its own inverse."""
    return lr if not geom.reversed else (-lr[1], -lr[0])


def wheel_list(geom: RoverGeometry, seq, *, odd: bool) -> list:
    """A per-wheel sequence as a plain list (the 8 Hz loop's lists); its own inverse."""
    if not geom.reversed:
        return list(seq)
    r = [seq[j] for j in _REV_LIST]
    return [-x for x in r] if odd else r


def wheels_axis1(geom: RoverGeometry, a: np.ndarray, *, odd: bool = False) -> np.ndarray:
    """A per-wheel array with the wheel on axis 1, ``(N, 6, ...)``; its own inverse."""
    if not geom.reversed:
        return a
    a = a[:, REVERSED_WHEELS]
    return -a if odd else a


def yaw_in(geom: RoverGeometry, yaw):
    """The user's heading as the internal body frame's (§9: turned by pi about z)."""
    return yaw + math.pi if geom.reversed else yaw


def attitude_out(geom: RoverGeometry, roll, pitch, yaw_internal):
    """Roll, pitch, yaw of the internal body frame as the user's (§9, §10)."""
    if not geom.reversed:
        return roll, pitch, yaw_internal
    return -roll, -pitch, yaw_internal - math.pi
