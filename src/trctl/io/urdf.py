"""URDF in and out for rover geometry (``trctl geometry from-urdf`` / ``to-urdf``), with yourdfpy.

A URDF is in REP 103 axes (x forward, y left, z up; conventions §11). A **joint map** (TOML) names the
joints that matter, the rest of the tree is free (fixed joints, hubs, a differential bar...)::

    [joints]
    differential = "left_rocker_joint"            # the rocker pivot D (one joint, or [left, right])
    bogies = ["left_bogie_joint", "right_bogie_joint"]
    drives = { lf = "...", rf = "...", lm = "...", rm = "...", lr = "...", rr = "..." }   # wheel centres
    steering = { lf = "...", rf = "...", lr = "...", rr = "..." }                         # optional
    wheel_radius = 0.075        # optional: else the radius of the drive link's cylinder
    theta_dot_max = 5.33        # optional: else the drive joints' velocity limit (rad/s)
    name = "my_rover"           # optional: else the URDF's robot name

At the zero configuration the joints' origins give D, B and the wheel centres, which go through
``trctl.core.linkage.geometry_from_measured`` like hand-measured points (the ground lies
``wheel_radius`` below the wheel centres). Steering joints mark the steerable wheels; their limits
give ``steer_limit``. ``write_urdf`` is the inverse: a kinematic URDF of a geometry (base_link at O,
rockers, bogies, steering and drive joints with axes such that a positive joint position is the
positive trctl angle of conventions §4), and the joint map that reads it back.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..core.config import load_config
from ..core.geometry import RoverGeometry
from ..core.linkage import MeasuredPoints, geometry_from_measured, linkage_points
from ..core.optional import MissingExtra, require

__all__ = ["JointMap", "geometry_from_urdf", "load_joint_map", "write_urdf", "urdf_joint_map"]

_WHEELS = ("lf", "rf", "lm", "rm", "lr", "rr")  # trctl wheel order (conventions §2)

JointMap = dict[str, Any]


def _yourdfpy() -> Any:
    try:
        return require("yourdfpy")
    except MissingExtra as e:
        raise ValueError(str(e)) from None


def load_joint_map(path: str | Path) -> JointMap:
    """The ``[joints]`` table of a joint-map TOML (module docstring); ``ValueError`` naming the key."""
    p = Path(path)
    data = load_config(p, "joint map", syntax="toml")
    jm = data.get("joints")
    if not isinstance(jm, dict):
        raise ValueError(f"{p}: missing [joints] table (differential, bogies, drives, steering)")
    try:
        return _check_map(jm)
    except ValueError as e:
        raise ValueError(f"{p}: {e}") from None


def _check_map(jm: Mapping[str, Any]) -> JointMap:
    known = {"differential", "bogies", "drives", "steering", "wheel_radius", "theta_dot_max", "name"}
    unknown = sorted(set(jm) - known)
    if unknown:
        raise ValueError(f"joints: unknown key(s) {unknown}; known keys are {sorted(known)}")
    for k in ("differential", "bogies", "drives"):
        if k not in jm:
            raise ValueError(f"joints.{k}: missing")
    d = jm["differential"]
    if isinstance(d, str):
        d = [d]
    if not isinstance(d, list) or not 1 <= len(d) <= 2 or not all(isinstance(x, str) for x in d):
        raise ValueError("joints.differential: a joint name, or [left, right]")
    b = jm["bogies"]
    if not isinstance(b, list) or len(b) != 2 or not all(isinstance(x, str) for x in b):
        raise ValueError("joints.bogies: [left, right] joint names")
    drives = jm["drives"]
    if not isinstance(drives, dict) or sorted(drives) != sorted(_WHEELS):
        raise ValueError(f"joints.drives: a table of the six wheels {list(_WHEELS)} -> joint name")
    steering = jm.get("steering", {})
    if not isinstance(steering, dict) or not set(steering) <= set(_WHEELS):
        raise ValueError(f"joints.steering: a table of wheels (of {list(_WHEELS)}) -> joint name")
    if steering.get("lm") or steering.get("rm"):
        raise ValueError("joints.steering: middle wheels do not steer in this model")
    out: JointMap = {"differential": d, "bogies": b, "drives": dict(drives), "steering": dict(steering)}
    for k in ("wheel_radius", "theta_dot_max"):
        if k in jm:
            v = jm[k]
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"joints.{k}: must be a number > 0, got {v!r}")
            out[k] = float(v)
    if "name" in jm:
        out["name"] = str(jm["name"])
    return out


def _load(path: Path) -> Any:
    y = _yourdfpy()
    try:
        return y.URDF.load(str(path), build_scene_graph=False, load_meshes=False, load_collision_meshes=False)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such URDF file") from None
    except Exception as e:  # yourdfpy raises lxml, KeyError, URDFError... for malformed files
        raise ValueError(
            f"{path}: not a readable URDF ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})"
        ) from None


def _joint_frames(robot: Any) -> dict[str, np.ndarray]:
    """Each joint's frame at the zero configuration, in the root link's frame (4x4)."""
    by_child = {j.child: j for j in robot.joints}
    memo: dict[str, np.ndarray] = {}

    def link_frame(link: str, depth: int = 0) -> np.ndarray:
        if link in memo:
            return memo[link]
        if depth > 10_000:
            raise ValueError("URDF: the joint tree has a cycle")
        j = by_child.get(link)
        T = np.eye(4) if j is None else link_frame(j.parent, depth + 1) @ _origin(j)
        memo[link] = T
        return T

    return {j.name: link_frame(j.child) for j in robot.joints}


def _origin(j: Any) -> np.ndarray:
    return np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)


def geometry_from_urdf(
    urdf_path: str | Path, joint_map: JointMap, *, height_tolerance: float = 0.01, **kw: Any
) -> tuple[RoverGeometry, list[str]]:
    """The validated geometry of a URDF (module docstring) and the notes of the conversion; ``kw``
    override ``RoverGeometry`` fields. Every problem is a one-line ``ValueError``."""
    p = Path(urdf_path)
    u = _load(p)
    robot = u.robot
    jm = _check_map(joint_map)
    joints = {j.name: j for j in robot.joints}
    named = [*jm["differential"], *jm["bogies"], *jm["drives"].values(), *jm["steering"].values()]
    absent = [n for n in named if n not in joints]
    if absent:
        raise ValueError(f"{p}: joint(s) {absent} not in the URDF; it has {sorted(joints)}")
    F = _joint_frames(robot)

    def pos(name: str) -> np.ndarray:
        return F[name][:3, 3].copy()

    # which side is left: REP 103 y > 0
    d = [pos(n) for n in jm["differential"]]
    left_d = max(d, key=lambda v: v[1])
    bl, br = (pos(n) for n in jm["bogies"])
    left_b = bl if bl[1] >= br[1] else br
    W = {w: pos(n) for w, n in jm["drives"].items()}
    for a, b in (("lf", "rf"), ("lm", "rm"), ("lr", "rr")):
        if not W[a][1] > W[b][1]:
            raise ValueError(f"{p}: drive joint of {a} lies right of {b}'s (REP 103: left is +y)")
    notes: list[str] = []
    R_w = jm.get("wheel_radius") or _wheel_radius(robot, jm["drives"]["lm"])
    if R_w is None:
        raise ValueError(f"{p}: no cylinder on the drive link of lm; give joints.wheel_radius in the map")
    fields: dict[str, Any] = {"name": jm.get("name") or robot.name or "custom"}
    tdm = jm.get("theta_dot_max")
    if tdm is None:
        v = [joints[n].limit.velocity for n in jm["drives"].values() if joints[n].limit is not None]
        v = [float(x) for x in v if x]
        if not v:
            raise ValueError(
                f"{p}: no velocity limit on the drive joints; give joints.theta_dot_max in the map"
            )
        tdm = min(v)
    fields["theta_dot_max"] = tdm
    # steerable wheels, in the internal order once the frame is known; limits from the steering joints
    steer_user = [w in jm["steering"] for w in _WHEELS]
    lims = [x for x in (_sym_limit(joints[n]) for n in jm["steering"].values()) if x is not None]
    if lims and 0 < min(lims) < math.pi / 2:
        fields["steer_limit"] = min(lims)
    # suspension limits and the accepted rate from the rocker and bogie joints, where they have them
    names: list[str]
    for key, names in (("beta_limit", jm["differential"]), ("rho_limit", jm["bogies"])):
        got = [_sym_limit(joints[n]) for n in names]
        vals = [x for x in got if x is not None]
        if len(vals) == len(got) and 0 < min(vals) < math.pi / 2:
            fields[key] = min(vals)
    rates = [
        joints[n].limit.velocity for n in [*jm["differential"], *jm["bogies"]] if joints[n].limit is not None
    ]
    if rates and all(r for r in rates):
        fields["rate_limit"] = float(min(rates))
    fields.update(kw)
    user_steer = tuple(steer_user)
    pts = MeasuredPoints(
        differential=_xyz(left_d),
        bogie=_xyz(left_b),
        front_wheel=_xyz(W["lf"]),
        middle_wheel=_xyz(W["lm"]),
        rear_wheel=_xyz(W["lr"]),
        wheel_radius=float(R_w),
        axes="ros",
    )
    # symmetric rover: the right side mirrors the left (conventions §5)
    for a, b in (("lf", "rf"), ("lm", "rm"), ("lr", "rr")):
        if abs(W[a][0] - W[b][0]) > height_tolerance or abs(W[a][2] - W[b][2]) > height_tolerance:
            raise ValueError(f"{p}: wheels {a} and {b} are not mirror images (beyond {height_tolerance} m)")
    g, more = geometry_from_measured(pts, height_tolerance=height_tolerance, **fields)
    if g.reversed:
        user_steer = tuple(user_steer[::-1])  # user wheel i is internal wheel 5 - i (conventions §9)
    if "steerable" not in kw:
        g = g.with_(steerable=user_steer)
    return g, notes + more


def _xyz(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _sym_limit(j: Any) -> float | None:
    lim = j.limit
    if j.type != "revolute" or lim is None or lim.lower is None or lim.upper is None:
        return None
    return float(min(abs(lim.lower), abs(lim.upper)))


def _wheel_radius(robot: Any, drive_joint: str) -> float | None:
    child = next(j.child for j in robot.joints if j.name == drive_joint)
    link = next((lk for lk in robot.links if lk.name == child), None)
    if link is None:
        return None
    for e in [*link.collisions, *link.visuals]:
        geo = e.geometry
        if geo is not None and geo.cylinder is not None:
            return float(geo.cylinder.radius)
        if geo is not None and geo.sphere is not None:
            return float(geo.sphere.radius)
    return None


# ---------------------------------------------------------------------------------------- export
def urdf_joint_map(g: RoverGeometry) -> JointMap:
    """The joint map of the URDF that ``write_urdf`` writes for ``g``."""
    steer_user = g.steerable[::-1] if g.reversed else g.steerable
    return {
        "differential": ["left_rocker_joint", "right_rocker_joint"],
        "bogies": ["left_bogie_joint", "right_bogie_joint"],
        "drives": {w: f"{w}_drive_joint" for w in _WHEELS},
        "steering": {w: f"{w}_steer_joint" for w, s in zip(_WHEELS, steer_user, strict=True) if s},
    }


def _T(xyz: np.ndarray | tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def write_urdf(g: RoverGeometry, path: str | Path, *, mass: float | None = None) -> Path:
    """Write a kinematic URDF of ``g`` (REP 103 axes, base_link at O on the ground under the middle
    wheels) with cylinder wheels; positive joint positions are positive trctl angles (conventions §4,
    §11): rockers and bogies turn nose-up, steering to the right, drives roll forward. ``mass`` (kg)
    adds nominal inertials. Returns the path; the map is ``urdf_joint_map(g)``."""
    y = _yourdfpy()
    lp = linkage_points(g)
    to_ros = np.array([1.0, -1.0, -1.0])
    W = lp.wheels * to_ros  # (6, 3) wheel centres, REP 103
    dx, dz = lp.differential[0], -lp.differential[1]
    bx, bz = lp.bogie[0], -lp.bogie[1]
    y_piv = 0.75 * float(np.min(np.abs(W[:, 1])))
    jm = urdf_joint_map(g)
    steer_user = {w for w in jm["steering"]}
    links: list[Any] = []
    joints: list[Any] = []
    cyl = y.Geometry(cylinder=y.Cylinder(radius=g.R_w, length=0.4 * g.R_w))
    turn = np.eye(4)
    turn[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]  # cylinder axis z -> y

    def link(name: str, geom: Any = None, origin: np.ndarray | None = None, m: float | None = None) -> None:
        vis = [y.Visual(name=f"{name}_visual", origin=origin, geometry=geom)] if geom is not None else []
        col = (
            [y.Collision(name=f"{name}_collision", origin=origin, geometry=geom)] if geom is not None else []
        )
        inertial = None
        if m is not None:
            inertial = y.Inertial(origin=np.eye(4), mass=m, inertia=np.eye(3) * m * 1e-2)
        links.append(y.Link(name=name, visuals=vis, collisions=col, inertial=inertial))

    def joint(name: str, kind: str, parent: str, child: str, xyz: np.ndarray, axis: tuple[float, ...],
              limit: Any = None) -> None:  # fmt: skip
        joints.append(y.Joint(name=name, type=kind, parent=parent, child=child, origin=_T(xyz),
                              axis=np.array(axis, dtype=float), limit=limit))  # fmt: skip

    mm = None if mass is None else mass
    link("base_link", m=None if mm is None else 0.5 * mm)
    wheel_of_link = {"rocker": lp.rocker_wheels, "bogie": lp.bogie_wheels}
    for side, sgn, off in (("left", 1.0, 0), ("right", -1.0, 1)):
        D = np.array([dx, sgn * y_piv, dz])
        B = np.array([bx, sgn * y_piv, bz])
        link(f"{side}_rocker", m=None if mm is None else 0.05 * mm)
        link(f"{side}_bogie", m=None if mm is None else 0.05 * mm)
        lim_b = y.Limit(effort=1e3, velocity=g.rate_limit, lower=-g.beta_limit, upper=g.beta_limit)
        lim_r = y.Limit(effort=1e3, velocity=g.rate_limit, lower=-g.rho_limit, upper=g.rho_limit)
        # nose-up about the user's y axis (right): REP 103 axis -y; the right rocker turns the other way
        joint(f"{side}_rocker_joint", "revolute", "base_link", f"{side}_rocker", D,
              (0.0, -1.0, 0.0) if side == "left" else (0.0, 1.0, 0.0), lim_b)  # fmt: skip
        joint(
            f"{side}_bogie_joint",
            "revolute",
            f"{side}_rocker",
            f"{side}_bogie",
            B - D,
            (0.0, -1.0, 0.0),
            lim_r,
        )
        for kind in ("rocker", "bogie"):
            parent, P = (f"{side}_rocker", D) if kind == "rocker" else (f"{side}_bogie", B)
            for k0 in wheel_of_link[kind]:
                k = k0 + off  # left index k0, right k0 + 1 (conventions §2)
                w = _WHEELS[k]
                A = W[k]
                mount, M = parent, P
                if w in steer_user:
                    link(f"{w}_steer", m=None if mm is None else 0.01 * mm)
                    lim_s = y.Limit(effort=1e3, velocity=2.0, lower=-g.steer_limit, upper=g.steer_limit)
                    joint(
                        f"{w}_steer_joint", "revolute", parent, f"{w}_steer", A - P, (0.0, 0.0, -1.0), lim_s
                    )
                    mount, M = f"{w}_steer", A
                link(f"{w}_wheel", cyl, turn, m=None if mm is None else 0.03 * mm)
                joint(f"{w}_drive_joint", "continuous", mount, f"{w}_wheel", A - M, (0.0, 1.0, 0.0),
                      y.Limit(effort=1e3, velocity=g.theta_dot_max))  # fmt: skip
    robot = y.Robot(name=g.name, links=links, joints=joints)
    out = Path(path)
    y.URDF(robot=robot, build_scene_graph=False, load_meshes=False).write_xml_file(str(out))
    return out
