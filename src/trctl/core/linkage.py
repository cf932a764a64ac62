"""The rocker-bogie linkage as points: a geometry from measured points, and the points of a geometry.

Measured points are what a builder has: the rocker (differential) pivot D, the bogie pivot B and the
left wheel centres, in metres, in a body frame of their own choosing (trctl's axes, conventions §2, or
REP 103's, conventions §11), with any origin. ``geometry_from_measured`` moves them to the paper's
body frame (O on the ground under the middle wheels) and builds the validated ``RoverGeometry`` with
``RoverGeometry.from_points`` (Table A1, conventions §5). A rover whose bogie pivot lies ahead of the
rocker pivot carries its bogie at the front (the JPL Open Source Rover) and becomes ``reversed``
(conventions §9). ``linkage_points`` is the inverse: the user-frame points of a geometry, for drawings
and URDF export.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .config import load_config
from .geometry import WHEEL_NAMES, RoverGeometry

__all__ = [
    "AXES",
    "LinkagePoints",
    "MeasuredPoints",
    "geometry_from_measured",
    "geometry_toml",
    "linkage_points",
    "load_points",
    "parameter_table",
]

#: Axes a measured frame may use: ``trctl`` (x forward, y right, z down; conventions §2) or ``ros``
#: (REP 103: x forward, y left, z up; conventions §11).
AXES = ("trctl", "ros")
_TO_TRCTL = {"trctl": np.array([1.0, 1.0, 1.0]), "ros": np.array([1.0, -1.0, -1.0])}
_POINT_KEYS = ("differential", "bogie", "front_wheel", "middle_wheel", "rear_wheel")
_OPTIONAL = ("steer_limit", "beta_limit", "rho_limit", "rate_limit", "steerable", "name")


@dataclass(frozen=True)
class MeasuredPoints:
    """Left-side points (x, y, z) in metres in a frame with ``axes`` (``AXES``): the rocker pivot
    ``differential`` (D), the ``bogie`` pivot (B) and the wheel centres, front to rear; the wheel
    radius ``wheel_radius`` (m). The y of the pivots is not used."""

    differential: tuple[float, float, float]
    bogie: tuple[float, float, float]
    front_wheel: tuple[float, float, float]
    middle_wheel: tuple[float, float, float]
    rear_wheel: tuple[float, float, float]
    wheel_radius: float
    axes: str = "trctl"


def geometry_from_measured(
    pts: MeasuredPoints, *, height_tolerance: float = 0.01, **kw: Any
) -> tuple[RoverGeometry, list[str]]:
    """A validated geometry from measured points, and notes on what was adjusted.

    The wheel centres must share one height within ``height_tolerance`` (m) (flat ground, all angles
    0); they are set to their mean height, which keeps the flat-ground identities exact (conventions
    §5). ``kw`` are the other ``RoverGeometry`` fields (``theta_dot_max`` is required). Raises
    ``ValueError`` with a one-line message naming the bad point or parameter.
    """
    if pts.axes not in AXES:
        raise ValueError(f"axes: must be one of {AXES}, got {pts.axes!r}")
    R_w = float(pts.wheel_radius)
    if not (math.isfinite(R_w) and R_w > 0):
        raise ValueError(f"wheel_radius: must be a finite length > 0 m, got {pts.wheel_radius!r}")
    conv = _TO_TRCTL[pts.axes]
    P: dict[str, np.ndarray] = {}
    for k in _POINT_KEYS:
        v = np.asarray(getattr(pts, k), dtype=float)
        if v.shape != (3,) or not np.isfinite(v).all():
            raise ValueError(f"{k}: expected three finite coordinates [x, y, z] in metres, got {v.tolist()}")
        P[k] = v * conv
    wz = np.array([P[k][2] for k in ("front_wheel", "middle_wheel", "rear_wheel")])
    notes: list[str] = []
    spread = float(wz.max() - wz.min())
    if spread > height_tolerance:
        raise ValueError(
            f"wheel centres: heights differ by {spread * 1e3:.1f} mm (> {height_tolerance * 1e3:.1f} mm); "
            "measure on flat ground with the rocker and bogies level"
        )
    if spread > 1e-9:
        notes.append(f"wheel centre heights differed by {spread * 1e3:.3f} mm; set to their mean")
    # z down: the ground lies R_w below the centres; O is on it under the middle wheels
    origin = np.array([P["middle_wheel"][0], 0.0, float(wz.mean()) + R_w])
    Q = {k: v - origin for k, v in P.items()}
    for k in ("front_wheel", "middle_wheel", "rear_wheel"):
        Q[k][2] = -R_w
    D, B = Q["differential"], Q["bogie"]
    if not (Q["front_wheel"][0] > 0 > Q["rear_wheel"][0]):
        raise ValueError(
            "front_wheel/rear_wheel: the front wheel must lie ahead of the middle one, the rear behind"
        )
    reversed_ = bool(B[0] > D[0])
    if reversed_:
        # bogie at the front: the paper frame is the user's turned by pi about z (conventions §9)
        notes.append("bogie pivot ahead of the rocker pivot: a reversed rover (conventions §9)")
        flip = np.array([-1.0, 1.0, 1.0])
        D, B = D * flip, B * flip
        rocker_wheel, near, far = Q["rear_wheel"] * flip, Q["middle_wheel"] * flip, Q["front_wheel"] * flip
    else:
        rocker_wheel, near, far = Q["front_wheel"], Q["middle_wheel"], Q["rear_wheel"]
    if "reversed" in kw and bool(kw.pop("reversed")) != reversed_:
        raise ValueError("reversed: follows from the points (bogie pivot ahead of the rocker pivot)")
    g = RoverGeometry.from_points(
        D=(float(D[0]), float(D[2])),
        B=(float(B[0]), float(B[2])),
        front=(float(rocker_wheel[0]), float(rocker_wheel[1]), float(rocker_wheel[2])),
        middle=(float(near[0]), float(near[1]), float(near[2])),
        rear=(float(far[0]), float(far[1]), float(far[2])),
        reversed=reversed_,
        **kw,
    )
    return g.validate(), notes


def load_points(path: str | Path) -> tuple[RoverGeometry, list[str], dict[str, Any]]:
    """Read a points file (``trctl geometry new --from-points``; user guide) and build its geometry.

    Returns the geometry, the notes of ``geometry_from_measured`` and the file's raw table. Every
    problem is a ``ValueError`` naming the file and the key."""
    p = Path(path)
    data = load_config(p, "points", syntax="toml")
    known = {"points", "axes", "wheel_radius", "theta_dot_max", "height_tolerance", *_OPTIONAL}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"{p}: unknown key(s) {unknown}; known keys are {sorted(known)}")
    pts = data.get("points")
    if not isinstance(pts, dict):
        raise ValueError(f"{p}: missing [points] table ({', '.join(_POINT_KEYS)})")
    extra = sorted(set(pts) - set(_POINT_KEYS))
    if extra:
        raise ValueError(f"{p}: unknown point(s) {extra}; known points are {list(_POINT_KEYS)}")
    missing = [k for k in _POINT_KEYS if k not in pts] + [
        k for k in ("wheel_radius", "theta_dot_max") if k not in data
    ]
    if missing:
        raise ValueError(f"{p}: missing key(s) {missing}")
    try:
        coords = {k: _triple(k, pts[k]) for k in _POINT_KEYS}
        kw = {k: data[k] for k in _OPTIONAL if k in data}
        if "steerable" in kw:
            kw["steerable"] = tuple(kw["steerable"])
        mp = MeasuredPoints(
            **coords,
            wheel_radius=_number("wheel_radius", data["wheel_radius"]),
            axes=data.get("axes", "trctl"),
        )
        g, notes = geometry_from_measured(
            mp,
            height_tolerance=_number("height_tolerance", data.get("height_tolerance", 0.01)),
            theta_dot_max=_number("theta_dot_max", data["theta_dot_max"]),
            **kw,
        )
    except (ValueError, TypeError) as e:
        raise ValueError(f"{p}: {e}") from None
    return g, notes, data


def _number(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"{name}: must be a number, got {v!r}")
    return float(v)


def _triple(name: str, v: Any) -> tuple[float, float, float]:
    if not isinstance(v, list | tuple) or len(v) != 3:
        raise ValueError(f"{name}: expected [x, y, z] in metres, got {v!r}")
    x, y, z = (_number(name, c) for c in v)
    return (x, y, z)


# ---------------------------------------------------------------------------------------- the inverse
@dataclass(frozen=True)
class LinkagePoints:
    """A geometry's flat-ground points in the user's frame (trctl axes, conventions §2 and §9), m.

    ``differential`` and ``bogie`` (x, z) are the left pivots (D, B1); ``wheels`` (6, 3) the wheel
    centres in wheel order (LF, RF, LM, RM, LR, RR); ``contacts`` (6, 3) the contact points (z = 0);
    ``rocker_wheels`` / ``bogie_wheels`` name the wheels each left link carries (by index)."""

    differential: tuple[float, float]
    bogie: tuple[float, float]
    wheels: np.ndarray
    contacts: np.ndarray
    rocker_wheels: tuple[int, ...]
    bogie_wheels: tuple[int, ...]


def linkage_points(g: RoverGeometry) -> LinkagePoints:
    """The flat-ground linkage points of ``g`` in the user's frame (conventions §5, §9)."""
    c, s = math.cos, math.sin
    dx, dz = g.X_od, g.Z_od
    bx, bz = dx - g.l_db * c(g.kappa2), dz + g.l_db * s(g.kappa2)
    if g.reversed:
        dx, bx = -dx, -bx
    wheels = g.user_wheel_positions.copy()
    contacts = wheels.copy()
    contacts[:, 2] = 0.0
    rocker, bogie = ((4,), (0, 2)) if g.reversed else ((0,), (2, 4))
    return LinkagePoints((dx, dz), (bx, bz), wheels, contacts, rocker, bogie)


# ---------------------------------------------------------------------------------------- text
_LENGTH_FIELDS = ("l_fd", "l_db", "l_bm", "l_br", "R_w", "Y_of", "Y_om", "Y_or", "X_od", "Z_od")
_ANGLE_FIELDS = ("kappa1", "kappa2", "kappa3", "kappa4", "steer_limit", "beta_limit", "rho_limit")
_MEANING = {
    "l_fd": "rocker pivot D to front wheel centre A1",
    "kappa1": "angle of D->A1 below the horizontal",
    "l_db": "rocker pivot D to bogie pivot B1",
    "kappa2": "angle of D->B1 below the horizontal (backward)",
    "l_bm": "bogie pivot B1 to middle wheel centre A3",
    "kappa3": "angle of B1->A3 below the horizontal",
    "l_br": "bogie pivot B1 to rear wheel centre A5",
    "kappa4": "angle of B1->A5 below the horizontal (backward)",
    "R_w": "wheel radius",
    "Y_of": "half track, front wheels",
    "Y_om": "half track, middle wheels",
    "Y_or": "half track, rear wheels",
    "X_od": "O to rocker pivot D along x",
    "Z_od": "O to rocker pivot D along z (down; < 0 above ground)",
    "theta_dot_max": "drive-motor rate cap (rad/s)",
    "steer_limit": "largest steering angle",
    "beta_limit": "largest accepted rocker angle",
    "rho_limit": "largest accepted bogie angle",
    "rate_limit": "largest accepted attitude/suspension rate (rad/s)",
    "steerable": "steerable wheels LF, RF, LM, RM, LR, RR",
    "reversed": "bogie at the front, paper frame turned by pi (conventions §9)",
    "name": "rover name",
}


def parameter_table(g: RoverGeometry) -> list[tuple[str, str, str]]:
    """Rows (parameter, value with unit, meaning): lengths in mm, angles in degrees (paper frame,
    Table A1), then derived flat-ground values in the user's frame."""
    rows: list[tuple[str, str, str]] = []
    for k, v in g.to_dict().items():
        if k in _LENGTH_FIELDS:
            val = f"{v * 1e3:.1f} mm"
        elif k in _ANGLE_FIELDS:
            val = f"{math.degrees(v):.2f} deg"
        elif k in ("theta_dot_max", "rate_limit"):
            val = f"{v:g} rad/s"
        elif k == "steerable":
            val = " ".join(n for n, b in zip(WHEEL_NAMES, v, strict=True) if b) or "none"
        else:
            val = str(v).lower() if isinstance(v, bool) else str(v)
        rows.append((k, val, _MEANING.get(k, "")))
    rows.append(("x_fm", f"{g.x_fm * 1e3:.1f} mm", "front to middle wheels, paper frame"))
    rows.append(("x_mr", f"{g.x_mr * 1e3:.1f} mm", "middle to rear wheels, paper frame"))
    lp = linkage_points(g)
    for i, n in enumerate(WHEEL_NAMES):
        x, y, z = lp.wheels[i] * 1e3 + 0.0  # no -0.0
        rows.append(
            (f"wheel {n}", f"({x:.1f}, {y:.1f}, {z:.1f}) mm", "centre, user frame x fwd y right z down")
        )
    return rows


def geometry_toml(g: RoverGeometry, *, source: str = "", notes: Sequence[str] = (),
                  points: Mapping[str, Any] | None = None) -> str:  # fmt: skip
    """The geometry file text (``RoverGeometry.load`` reads it): every field at full precision, with
    its value in mm or degrees and its meaning as a comment, and the derived flat-ground values and the
    measured points as comments (not read back)."""
    import tomli_w

    lines = ["# trctl rover geometry (paper Table A1, conventions §5): metres, radians, rad/s."]
    if source:
        lines.append(f"# Built from {source}; load with --geometry FILE.")
    lines += [f"# note: {n}" for n in notes]
    if g.reversed:
        lines += [
            "# Link parameters in the paper's frame, turned by pi (conventions §9): its front wheel A1",
            "# (on the rocker) is this rover's rear wheel, its rear wheel A5 this rover's front wheel.",
        ]
    lines.append("")
    table = {k: (v, m) for k, v, m in parameter_table(g)}
    for k, v in g.to_dict().items():
        if k == "steerable":
            text = f"steerable = [{', '.join('true' if b else 'false' for b in v)}]"
        else:
            text = tomli_w.dumps({k: v}).strip()
        shown, meaning = table[k]
        extra = f"{shown}; " if k in _LENGTH_FIELDS + _ANGLE_FIELDS else ""
        lines.append(f"{text}  # {extra}{meaning}")
    lines += ["", "# Derived on flat ground (comments, not read back):"]
    for k, v, m in parameter_table(g)[len(g.to_dict()) :]:
        lines.append(f"#   {k} = {v}  ({m})")
    if points:
        lines += ["", "# Measured points as given:"]
        for k, v in points.items():
            lines.append(f"#   {k} = {v}")
    return "\n".join(lines) + "\n"
