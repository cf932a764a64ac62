"""The trctl <-> MuJoCo axis change, the one boundary of the physics testbed (conventions §10).

trctl's world and body frames are x forward, y right, z down (conventions §2, §10); MuJoCo's are z up.
MuJoCo (x, y, z) = trctl (x, -y, -z): a 180 deg rotation about x (``C_MJ``, det +1, its own inverse), so
positions, velocities and angular velocities map alike, and rotation matrices as ``C R C``. A yaw about
trctl's z (down) is minus the same yaw about MuJoCo's z (up). Rotation matrices come from
``trctl.core.rotations``; nothing here builds a rotation of its own.
"""

from __future__ import annotations

import math

import numpy as np

from ...core.rotations import quat_to_matrix, yaw_zyx

__all__ = [
    "C_MJ",
    "to_mujoco",
    "from_mujoco",
    "rotation_from_mujoco",
    "yaw_to_mujoco",
    "quat_of_yaw",
    "pose_from_qroot",
    "pose_one",
    "heading_from_qroot",
]

#: trctl <-> MuJoCo frame change (conventions §10): MuJoCo (x, y, z) = trctl (x, -y, -z). Its own inverse.
C_MJ = np.diag([1.0, -1.0, -1.0])
_FLIP = np.array([1.0, -1.0, -1.0])


def to_mujoco(v: np.ndarray | list[float] | tuple[float, ...]) -> np.ndarray:
    """A trctl vector ``(..., 3)`` (position, velocity or angular velocity) in MuJoCo axes (§10).

    Parameters: ``v`` — vectors in trctl axes. The change is a proper rotation (det +1), so axial vectors
    transform like polar ones; the same function maps back (``from_mujoco``).
    """
    return np.asarray(v, dtype=float) * _FLIP


from_mujoco = to_mujoco


def rotation_from_mujoco(R_mj: np.ndarray) -> np.ndarray:
    """``wd R_bd`` in trctl axes from MuJoCo's world-from-body rotation ``(..., 3, 3)``: ``C R C``.

    Parameters: ``R_mj`` — rotation matrices in MuJoCo axes.
    """
    return C_MJ @ np.asarray(R_mj, dtype=float) @ C_MJ


def yaw_to_mujoco(yaw: float) -> float:
    """The angle (rad) about MuJoCo's +z (up) of a trctl yaw about z down (conventions §10).

    Parameters: ``yaw`` — trctl heading, rad, positive turning right.
    """
    return -float(yaw)


def quat_of_yaw(yaw: float) -> list[float]:
    """MuJoCo quaternion ``(w, x, y, z)`` of a rover at trctl heading ``yaw`` with roll = pitch = 0.

    Parameters: ``yaw`` — trctl heading (rad, conventions §10).
    """
    a = 0.5 * yaw_to_mujoco(yaw)
    return [math.cos(a), 0.0, 0.0, math.sin(a)]


def pose_from_qroot(qroot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(positions ``(N, 3)`` of O in trctl world axes, ``wd R_bd`` ``(N, 3, 3)`` trctl axes) of free-joint
    coordinates.

    Parameters: ``qroot`` — ``(N, 7)`` MuJoCo free-joint positions and quaternions ``(x, y, z, w, qx, qy,
    qz)``. Attitude angles follow with ``trctl.core.rotations.euler_zyx``.
    """
    q = np.asarray(qroot, dtype=float).reshape(-1, 7)
    return from_mujoco(q[:, 0:3]), rotation_from_mujoco(quat_to_matrix(q[:, 3:7]))


def pose_one(qroot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``pose_from_qroot`` of one row, bit for bit: (position (3,), ``wd R_bd`` (1, 3, 3)), without
    numpy's per-call cost on a one-row stack (the 8 Hz loop's pose and sensors; ``_kernels.pose_row``,
    checked against ``pose_from_qroot`` in ``tests/test_physics.py``).

    Parameters: ``qroot`` — ``(7,)`` MuJoCo free-joint position and quaternion.
    """
    from ._kernels import pose_row

    out = np.empty(12)
    pose_row(np.asarray(qroot, dtype=float).reshape(7), out)
    return out[0:3], out[3:12].reshape(1, 3, 3)


def heading_from_qroot(qroot: np.ndarray) -> tuple[np.ndarray, float]:
    """(position (3,) of O in trctl world axes, trctl yaw (rad)) of one free-joint coordinate row.

    Parameters: ``qroot`` — ``(7,)`` MuJoCo free-joint position and quaternion.
    """
    pos, R = pose_one(qroot)
    return pos, float(yaw_zyx(R)[0])
