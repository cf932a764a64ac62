"""The raw sample row (``RawLayout``), its decoding to trctl frames (``decode_raw``) and ``Sensors``.

``Plant.read`` copies MuJoCo-axis quantities straight from ``mjData`` into a preallocated row of
``RAW.width`` floats, laid out by ``RAW`` (a named structure, one field per quantity); ``decode_raw``
turns stacked rows into trctl frames (conventions §2, §4, §8, §10) in one vectorised pass.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ...core.rotations import euler_zyx
from .config import PlantConfig
from .frames import from_mujoco, pose_from_qroot

__all__ = ["RawLayout", "RAW", "RAW_WIDTH", "Sensors", "decode_raw", "to_user_frame"]


class RawLayout(NamedTuple):
    """Column ranges of the raw sample row, MuJoCo axes, straight from ``mjData``; per-wheel fields are
    (6,) in trctl's wheel order.

    ``t`` simulated time; ``qroot`` free joint position (3) and quaternion w x y z (4); ``vroot`` free
    joint linear velocity (world) and angular velocity (body); ``beta``, ``rocker_right``, ``beta_dot``
    the rockers; ``rho``, ``rho_dot`` the bogies (2); ``psi`` steering angles (0 on fixed wheels);
    ``wheel_angle``, ``wheel_rate``, ``torque`` the drives; ``normal``, ``tangential``, ``resultant``
    the per-wheel ground contact forces (``Sensors``); ``hub`` the hub load cells' force magnitudes;
    ``rim_speed`` the wheel's spin about its axle times ``R_w`` and ``ground_speed`` the wheel centre's
    speed along the contact tangent (NaN off the ground), m/s; ``chassis`` 1 while the chassis touches
    ground.
    One-column fields are column indices (int), the others column slices.
    """

    t: int = 0
    qroot: slice = slice(1, 8)
    vroot: slice = slice(8, 14)
    beta: int = 14
    rocker_right: int = 15
    beta_dot: int = 16
    rho: slice = slice(17, 19)
    rho_dot: slice = slice(19, 21)
    psi: slice = slice(21, 27)
    wheel_angle: slice = slice(27, 33)
    wheel_rate: slice = slice(33, 39)
    torque: slice = slice(39, 45)
    normal: slice = slice(45, 51)
    tangential: slice = slice(51, 57)
    resultant: slice = slice(57, 63)
    hub: slice = slice(63, 69)
    rim_speed: slice = slice(69, 75)
    ground_speed: slice = slice(75, 81)
    chassis: int = 81
    width: int = 82

    def check(self) -> RawLayout:
        """The layout itself, once its fields are known to tile ``0 .. width`` in order."""
        end = 0
        for name in self._fields:
            if name == "width":
                continue
            v: int | slice = getattr(self, name)
            sl = slice(v, v + 1) if isinstance(v, int) else v
            if sl.start != end or sl.stop <= sl.start:
                raise ValueError(f"RawLayout.{name}: fields must tile the row in order")
            end = sl.stop
        if end != self.width:
            raise ValueError(f"RawLayout.width: {self.width} != {end}")
        return self


#: The raw row layout of ``Plant.read``.
RAW = RawLayout().check()
#: Floats per raw row.
RAW_WIDTH = RAW.width


@dataclass(frozen=True)
class Sensors:
    """One sensor sample, trctl frames (conventions §2, §4, §8, §10). Per-wheel arrays are (6,) in
    the order LF, RF, LM, RM, LR, RR.

    - ``t``: simulated time, s.
    - ``omega``: body angular rate in body axes (gyro, with noise and bias), rad/s.
    - ``roll``, ``pitch``, ``yaw``: attitude (Z-Y-X, §10), rad.
    - ``beta``, ``beta_dot``, ``rho`` (2,), ``rho_dot`` (2,): suspension, rad and rad/s.
    - ``rocker_right``: the right rocker's own angle (``-beta`` while the differential holds).
    - ``psi``: steering angles (0 on the middle wheels), rad.
    - ``wheel_angle``, ``wheel_rate``: drive-motor angle and rate relative to the link, rad, rad/s.
    - ``drive_torque`` (N m) and ``drive_current`` (A, estimated, ``PlantConfig.current``).
    - ``normal_force``, ``tangential_force``, ``resultant_force``: ground contact on each wheel, N:
      the sum of the wheel's contact normal forces, the magnitude of the summed tangential force, and
      the magnitude of the summed force vector (the contact resultant).
    - ``hub_force``: the magnitude of the force each wheel's hub transmits to its link (what a hub load
      cell reads: the contact force less the wheel's weight and inertia), N.
    - ``position``, ``velocity``: O in world axes (m) and its velocity in body axes (m/s): ground
      truth for slip and heading metrics.
    """

    t: float
    omega: np.ndarray
    roll: float
    pitch: float
    yaw: float
    beta: float
    beta_dot: float
    rho: np.ndarray
    rho_dot: np.ndarray
    rocker_right: float
    psi: np.ndarray
    wheel_angle: np.ndarray
    wheel_rate: np.ndarray
    drive_torque: np.ndarray
    drive_current: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    resultant_force: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    chassis_contact: bool = False
    hub_force: np.ndarray = field(default_factory=lambda: np.zeros(6))
    extra: dict[str, Any] = field(default_factory=dict)


#: Per-wheel sample keys whose sign follows the wheel's spin sense (odd under a rover's reversal, §9).
_ODD_WHEELS = ("wheel_angle", "wheel_rate", "torque", "current", "rim_speed", "ground_speed")
_EVEN_WHEELS = ("psi", "normal", "tangential", "resultant", "hub")


def to_user_frame(d: dict[str, np.ndarray], geom: Any) -> dict[str, np.ndarray]:
    """Decoded samples of a reversed rover's internal (paper-frame) model in the user's frame (§9),
    through ``trctl.core.frames``; other rovers' samples are returned unchanged.

    Parameters: ``d`` — ``decode_raw`` output (modified in place); ``geom`` — the rover.
    """
    if not getattr(geom, "reversed", False):
        return d
    from ...core import frames

    for k in _ODD_WHEELS:
        d[k] = frames.wheels_axis1(geom, d[k], odd=True)
    for k in _EVEN_WHEELS:
        d[k] = frames.wheels_axis1(geom, d[k])
    d["omega"] = frames.vector_out(geom, d["omega"])
    d["velocity"] = frames.vector_out(geom, d["velocity"])
    _, _, _, d["rho"], d["rho_dot"], _ = frames.arrays_in(
        geom, d["omega"], d["beta"], d["beta_dot"], d["rho"], d["rho_dot"], d["psi"]
    )
    d["roll"], d["pitch"], yaw = frames.attitude_out(geom, d["roll"], d["pitch"], d["yaw"])
    d["yaw"] = (yaw + np.pi) % (2 * np.pi) - np.pi
    return d


def decode_raw(raw: np.ndarray, cfg: PlantConfig, geom: Any = None) -> dict[str, np.ndarray]:
    """Raw samples (N, ``RAW.width``) to trctl frames (conventions §2, §4, §8, §10), vectorised over N.

    Parameters: ``raw`` — stacked rows of ``Plant.read``; ``cfg`` — the plant (its current model);
    ``geom`` — the rover, for a reversed one's user frame (``to_user_frame``). Keys as ``Sensors``
    (``omega`` without noise or bias, ``current`` from ``PlantConfig.current``).
    """
    L = RAW
    raw = np.asarray(raw, dtype=float).reshape(-1, L.width)
    qr, vr = raw[:, L.qroot], raw[:, L.vroot]
    pos, R = pose_from_qroot(qr)  # wd R_bd, trctl axes (C R C)
    roll, pitch, yaw = euler_zyx(R)
    v_world = from_mujoco(vr[:, 0:3])
    torque = raw[:, L.torque]

    def one(c: int) -> np.ndarray:
        return raw[:, c].copy()

    out = {
        "t": one(L.t),
        "position": pos,
        "velocity": np.einsum("nji,nj->ni", R, v_world),  # R^T v
        # free-joint angular velocity is in the body's own axes
        "omega": from_mujoco(vr[:, 3:6]),
        "roll": roll, "pitch": pitch, "yaw": yaw,
        "beta": one(L.beta), "rocker_right": one(L.rocker_right), "beta_dot": one(L.beta_dot),
        "rho": raw[:, L.rho].copy(), "rho_dot": raw[:, L.rho_dot].copy(), "psi": raw[:, L.psi].copy(),
        "wheel_angle": raw[:, L.wheel_angle].copy(), "wheel_rate": raw[:, L.wheel_rate].copy(),
        "torque": torque.copy(), "current": cfg.current(torque),
        "normal": raw[:, L.normal].copy(), "tangential": raw[:, L.tangential].copy(),
        "resultant": raw[:, L.resultant].copy(), "hub": raw[:, L.hub].copy(),
        "rim_speed": raw[:, L.rim_speed].copy(), "ground_speed": raw[:, L.ground_speed].copy(),
        "chassis_contact": raw[:, L.chassis] > 0.5,
    }  # fmt: skip
    return to_user_frame(out, geom)
