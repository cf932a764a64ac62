"""Rotation helpers, the one home of every rotation the package builds (conventions §3, §10).

All follow conventions §3 (``R_x``, ``R_y``, ``R_z`` as written there) and §10 (attitude
``wd R_bd = R_z(yaw) R_y(pitch) R_x(roll)``, Z-Y-X Euler angles). Array functions broadcast over leading
sample axes; ``world_rates`` is the scalar twin the 8 Hz loop uses (plain floats: numpy's per-call cost
on a 3-vector exceeds the arithmetic).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["rotation_zyx", "euler_zyx", "yaw_zyx", "quat_to_matrix", "rotate_y", "world_rates"]


def rotation_zyx(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """``wd R_bd = R_z(yaw) R_y(pitch) R_x(roll)`` (conventions §10), shape ``(*shape, 3, 3)``.

    Parameters: ``roll``, ``pitch``, ``yaw`` — Z-Y-X Euler angles (rad), arrays of one shape.

    >>> import numpy as np
    >>> bool(np.allclose(rotation_zyx(np.zeros(1), np.zeros(1), np.zeros(1))[0], np.eye(3)))
    True
    """
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    R = np.empty((*np.shape(roll), 3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def euler_zyx(R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw of ``R = wd R_bd = R_z(yaw) R_y(pitch) R_x(roll)`` (conventions §10).

    Parameters: ``R`` — rotation matrices ``(..., 3, 3)``; pitch is taken in [-pi/2, pi/2].
    """
    pitch = -np.arcsin(np.clip(R[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    return roll, pitch, yaw_zyx(R)


def yaw_zyx(R: np.ndarray) -> np.ndarray:
    """The yaw of ``euler_zyx(R)`` alone.

    Parameters: ``R`` — rotation matrices ``(..., 3, 3)``, ``wd R_bd`` (conventions §10).
    """
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(N, 3, 3)`` of unit quaternions.

    Parameters: ``q`` — ``(N, 4)`` quaternions ``(w, x, y, z)`` (scalar first, as MuJoCo stores them).
    """
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    R = np.empty((q.shape[0], 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def rotate_y(c: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R_y(a) v`` for vectors ``v`` ``(..., 3)``, given ``c = cos a`` and ``s = sin a`` (conventions §3:
    ``(c x + s z, y, -s x + c z)``).

    Parameters: ``c``, ``s`` — cosine and sine of the angle, broadcastable to ``v[..., 0]``; ``v`` — vectors.
    """
    return np.stack([c * v[..., 0] + s * v[..., 2], v[..., 1], -s * v[..., 0] + c * v[..., 2]], axis=-1)


def world_rates(omega: Sequence[float], roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """``wd R_bd omega`` with ``wd R_bd = R_z(yaw) R_y(pitch) R_x(roll)`` (conventions §10), on floats.

    Parameters: ``omega`` — body rates ``(x, y, z)`` (rad/s); ``roll``, ``pitch``, ``yaw`` — attitude
    (rad). Returns NaNs when an attitude angle is not finite.
    """
    if not (roll + pitch + yaw) * 0.0 == 0.0:
        return math.nan, math.nan, math.nan
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    x, y, z = omega
    y1, z1 = cr * y - sr * z, sr * y + cr * z  # R_x
    x2, z2 = cp * x + sp * z1, -sp * x + cp * z1  # R_y
    return cy * x2 - sy * y1, sy * x2 + cy * y1, z2  # R_z
