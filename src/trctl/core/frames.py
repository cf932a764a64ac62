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


def tilt_in(geom: RoverGeometry, roll, pitch):
    """The user's roll and pitch as the internal body frame's (§9: both change sign); its own inverse."""
    if not geom.reversed:
        return roll, pitch
    return -roll, -pitch


def attitude_out(geom: RoverGeometry, roll, pitch, yaw_internal):
    """Roll, pitch, yaw of the internal body frame as the user's (§9, §10)."""
    if not geom.reversed:
        return roll, pitch, yaw_internal
    return -roll, -pitch, yaw_internal - math.pi


# ---------------------------------------------------------------------------------------- ROS (REP 103)
#: REP 103 body axes (x forward, y left, z up) to trctl's (x forward, y right, z down), and back: the
#: same diagonal matrix S = diag(1, -1, -1) (conventions §11).
ROS_AXES = np.array([1.0, -1.0, -1.0])


def ros_vector_in(v: np.ndarray) -> np.ndarray:
    """A REP 103 body vector ``(..., 3)`` (angular velocity, velocity) in trctl's body axes (§11): the y
    and z components flip. Its own inverse (``ros_vector_out``)."""
    return np.asarray(v, dtype=float) * ROS_AXES


ros_vector_out = ros_vector_in


def ros_attitude_in(q_xyzw: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw (trctl, §10) of REP 103 orientations ``(N, 4)`` as ROS orders them (x, y, z, w):
    the body and world frames both turn by S (§11), ``wd R_bd = S R_ros S``, so roll is kept and pitch
    and yaw change sign."""
    from .rotations import euler_zyx, quat_to_matrix

    q = np.asarray(q_xyzw, dtype=float).reshape(-1, 4)
    R = quat_to_matrix(q[:, [3, 0, 1, 2]])
    R = R * ROS_AXES[:, None] * ROS_AXES[None, :]
    return euler_zyx(R)


def ros_attitude_out(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """REP 103 orientation quaternions ``(N, 4)`` (x, y, z, w) of trctl attitudes (§10, §11)."""
    r, p, y = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (roll, pitch, yaw))
    # S R_z(y) R_y(p) R_x(r) S = R_z(-y) R_y(-p) R_x(r): a Z-Y-X quaternion product
    hr, hp, hy = r / 2, -p / 2, -y / 2
    cr, sr, cp, sp, cy, sy = np.cos(hr), np.sin(hr), np.cos(hp), np.sin(hp), np.cos(hy), np.sin(hy)
    w = cy * cp * cr + sy * sp * sr
    x = cy * cp * sr - sy * sp * cr
    yy = cy * sp * cr + sy * cp * sr
    z = sy * cp * cr - cy * sp * sr
    return np.stack([x, yy, z, w], axis=-1)


def twist_radius(v: float, omega_z_ros: float) -> float:
    """trctl's signed turn radius (§6) of a REP 103 Twist (linear.x ``v``, angular.z ``omega_z_ros``, > 0
    turns left): trctl's omega_z is ``-omega_z_ros``, so ``r = v / omega_z = -v / omega_z_ros``
    (inf straight, 0 turn in place)."""
    if omega_z_ros == 0.0:
        return math.inf
    return -v / omega_z_ros


def twist_step(v: float, omega_z_ros: float, duration: float) -> tuple[float, float]:
    """The step (length m, delta heading rad, > 0 right; §6) of a Twist held for ``duration`` s
    (§11): ``length = v T``, ``delta_heading = -omega_z_ros T``; ``v = 0`` is a turn in place."""
    return v * duration, -omega_z_ros * duration


def step_twist(length: float, delta_heading: float, duration: float) -> tuple[float, float]:
    """The Twist (linear.x, angular.z REP 103) that drives a step in ``duration`` s; inverse of
    ``twist_step``."""
    return length / duration, -delta_heading / duration
