"""Terrain to MuJoCo ground: surface patches (``patches_from_terrain``) and their geoms (``add_ground``).

A ``SurfacePatch`` is a piece of ground in trctl world axes (conventions §10: z down, h up) with its
contact properties; ``add_ground`` adds the patches to a model spec as MuJoCo geoms (MuJoCo axes through
``frames.to_mujoco``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .config import PlantConfig
from .frames import to_mujoco, yaw_to_mujoco

__all__ = [
    "SurfacePatch",
    "TerrainLike",
    "patches_from_terrain",
    "add_ground",
    "ground_geom_names",
    "contact_params",
    "GROUND_PRIORITY",
    "SOIL_SOLREF",
    "SOIL_SOLIMP",
]


@dataclass(frozen=True)
class SurfacePatch:
    """A piece of MuJoCo ground in trctl world axes (conventions §10: z down, h up).

    ``kind``: ``"plane"`` (``h = centre[2] + gradient . ((x, y) - centre[:2])``), ``"hfield"``
    (``heights`` (ny, nx) elevations h over ``bounds``), ``"profile"`` (``heights`` (n, 2) vertices
    (x, h) of a polyline, x increasing, extruded over ``bounds[2]..bounds[3]`` in y: a chain of
    ``thickness``-deep boxes whose top faces are the polyline), ``"sphere"``,
    ``"ellipsoid"``, ``"box"`` (``centre`` (x, y, h) and ``size`` half-extents, ``yaw`` rad).
    ``friction`` is the sliding coefficient; ``soft`` marks the soil/sand approximation
    (``SOIL_SOLREF``); ``solref``/``solimp``, when given, are the patch's own contact softness.
    ``max_error``: the largest vertical distance (m) between this patch's surface and the terrain's
    ``height`` that ``patches_from_terrain`` measured where the patch stands for the terrain (0 when
    exact).
    """

    kind: str
    friction: float = 0.8
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # xmin, xmax, ymin, ymax
    heights: np.ndarray | None = None
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size: tuple[float, ...] = (0.0,)
    yaw: float = 0.0
    gradient: tuple[float, float] = (0.0, 0.0)  # plane: (dh/dx, dh/dy)
    soft: bool = False
    label: str = ""
    thickness: float = 0.3  # profile: depth of its boxes below the polyline, m
    max_error: float = 0.0
    solref: tuple[float, float] | None = None  # contact softness; None: soil if soft, else the plant's
    solimp: tuple[float, float, float] | None = None


def patches_from_terrain(
    terrain: Any,
    *,
    resolution: float = 0.02,
    tolerance: float = 5e-4,
    soft_below: float = 0.7,
    profile_boxes: bool = True,
) -> list[SurfacePatch]:
    """MuJoCo ground for a ``trctl.terrain.Terrain`` (conventions §10).

    Flat and planar bases become (tilted) planes. A profile terrain ``h = p(x)`` (a strip across the
    whole path: bump, step, ramp; a ``Profile``) becomes a plane at the profile's lowest level plus a
    ``"profile"`` chain of boxes whose top faces follow ``p`` within ``tolerance`` m vertically over the
    stretch where ``p`` changes, extended flat on whichever side lies above the plane; its measured error
    is ``SurfacePatch.max_error``. Other bases (a strip under one wheel track, a base with smooth rocks)
    become a height field at ``resolution`` m over the terrain's bounds, with a plane 0.5 m below its
    lowest point around it; so do profile terrains with ``profile_boxes=False`` (the previous model,
    kept as the benchmark's baseline).

    Why boxes and not a height field where the shape allows: MuJoCo collides a wheel cylinder with a
    height field prism by prism (general convex collision with each of the ~1000 prisms under a wheel
    at 2 cm, up to 50 contacts per wheel), which made the ramp, bump and dune run at ~1x real time;
    cylinder-box and cylinder-plane are dedicated pairs (two contacts per wheel, as on flat ground).

    Features become primitives: the hemisphere dome and embedded spherical-cap rocks are spheres
    (exact), smooth rocks are sampled into the height field, tiles are 2 mm-proud boxes carrying their
    own friction (MuJoCo takes the larger friction of a contact pair). A surface whose friction is below
    ``soft_below`` is taken for loose soil or sand and gets the soft contact (``SurfacePatch.soft``,
    ``SOIL_SOLREF``): an approximation, MuJoCo has no deformable soil. Rocks (spheres) take the larger of
    their own and the base's friction and the hard contact; tiles their own friction, hard.
    """
    from ... import terrain as T

    if not (math.isfinite(tolerance) and 1e-5 <= tolerance <= 0.02):
        raise ValueError(f"patches_from_terrain: tolerance must lie in [1e-5, 0.02] m, got {tolerance!r}")
    base = getattr(terrain, "base", terrain)
    feats = tuple(getattr(terrain, "features", ()))
    mu = float(terrain.friction)
    soft = mu < soft_below
    sand = "soil/sand (approximation)" if soft else ""
    out: list[SurfacePatch] = []
    smooth = [f for f in feats if f.kind == "smooth"]
    x0, x1, y0, y1 = terrain.bounds
    if isinstance(base, (T.Flat, T.Plane)) and not smooth:
        h0 = float(base.height(np.array(0.0), np.array(0.0)))
        gx, gy = (float(np.asarray(v)) for v in base.gradient(np.array(0.0), np.array(0.0)))
        out.append(SurfacePatch("plane", friction=mu, centre=(0.0, 0.0, h0), gradient=(gx, gy), soft=soft,
                                label=sand))  # fmt: skip
    elif profile_boxes and isinstance(base, (T.Strip, T.Profile)) and base.y_invariant and not smooth:
        verts, err, floor = _profile_polyline(base, (x0, x1), tolerance)
        out.append(SurfacePatch("plane", friction=mu, centre=(0.0, 0.0, floor), soft=soft, label=sand))
        # the strip is unbounded in y: the boxes reach well beyond the region of interest
        yb = (float(verts[0, 0]), float(verts[-1, 0]), y0 - 5.0, y1 + 5.0)
        out.append(SurfacePatch("profile", friction=mu, bounds=yb, heights=verts, soft=soft, label=sand,
                                max_error=err))  # fmt: skip
    else:
        nx = max(2, int(round((x1 - x0) / resolution)) + 1)
        ny = max(2, int(round((y1 - y0) / resolution)) + 1)
        xs, ys = np.linspace(x0, x1, nx), np.linspace(y0, y1, ny)
        X, Y = np.meshgrid(xs, ys)
        h = np.asarray(base.height(X, Y), dtype=float)
        for f in smooth:
            dx, dy = X - f.center[0], Y - f.center[1]
            u = np.maximum(1.0 - (dx * dx + dy * dy) / (f.radius**2), 0.0)
            h = np.maximum(h, np.asarray(base.height(X, Y)) + f.height * u**3)
        out.append(SurfacePatch("hfield", friction=mu, bounds=(x0, x1, y0, y1), heights=h, soft=soft,
                                label=sand))  # fmt: skip
        # outside the sampled region the rover stands on the base's level at the edge: a plane below
        out.append(SurfacePatch("plane", friction=mu, centre=(0.0, 0.0, float(h.min()) - 0.5), soft=soft))
    for f in feats:
        cx, cy = f.center
        hb = float(base.height(np.array(cx), np.array(cy)))
        if f.kind in ("hemisphere", "cap"):
            zc = hb + f.sphere_center_elevation
            out.append(SurfacePatch("sphere", friction=max(f.friction, mu), centre=(cx, cy, zc),
                                    size=(f.sphere_radius,), label=f.kind))  # fmt: skip
        elif f.kind == "tile":
            t = 0.05
            out.append(SurfacePatch("box", friction=f.friction, centre=(cx, cy, hb + 0.002 - t),
                                    size=(f.size[0] / 2, f.size[1] / 2, t), label="tile"))  # fmt: skip
    return out


#: Sample spacing (m) at which a profile is fitted and its polyline error measured; a profile's
#: curvature (< 10 /m for the built-in terrains) makes the error between samples < 2e-6 m.
_PROFILE_DX = 1e-3
#: How far (m) the flat ends of a profile's polyline reach beyond the region of interest.
_PROFILE_REACH = 100.0


def _profile_range(base: Any, bounds_x: tuple[float, float]) -> tuple[float, float]:
    """An x range that holds the whole non-constant stretch of a y-invariant strip or profile."""
    lo, hi = bounds_x
    if hasattr(base, "points"):
        xs = [q[0] for q in base.points]
        return min(lo, xs[0]) - 1.0, max(hi, xs[-1]) + 1.0
    run = abs(base.rise / math.tan(base.angle))
    reach = 2.0 * (run + base.blend) + base.top + base.length + 1.0
    return min(lo, base.start - reach), max(hi, base.start + reach)


def _profile_polyline(
    base: Any, bounds_x: tuple[float, float], tol: float
) -> tuple[np.ndarray, float, float]:
    """(vertices (n, 2) of (x, h), max vertical error, floor level) of a polyline through ``p(x)``, the
    profile of a y-invariant terrain, within ``tol`` (Douglas-Peucker on vertical distance, at
    ``_PROFILE_DX`` samples). The ends run flat ``_PROFILE_REACH`` m out where the profile's end level lies
    above its lowest point (the floor, where the ground plane goes); ends at the floor are left to it."""
    lo, hi = _profile_range(base, bounds_x)
    xs = np.linspace(lo, hi, int(math.ceil((hi - lo) / _PROFILE_DX)) + 1)
    hs = np.asarray(base.height(xs, np.zeros_like(xs)), dtype=float)
    if not np.isfinite(hs).all():
        raise ValueError("patches_from_terrain: the terrain's profile is not finite")
    moving = np.flatnonzero(np.abs(np.diff(hs)) > 1e-12)  # not round-off on a level stretch
    floor = float(hs.min())
    if moving.size == 0:
        return np.array([[lo, hs[0]], [hi, hs[0]]]), 0.0, floor
    i0, i1 = int(moving[0]), int(moving[-1]) + 1  # p is constant outside xs[i0..i1]
    keep = {i0, i1}
    stack = [(i0, i1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        chord = hs[i] + (hs[j] - hs[i]) * (xs[i + 1 : j] - xs[i]) / (xs[j] - xs[i])
        e = np.abs(chord - hs[i + 1 : j])
        k = int(np.argmax(e))
        if e[k] > tol:
            m = i + 1 + k
            keep.add(m)
            stack += [(i, m), (m, j)]
    idx = np.array(sorted(keep))
    err = float(np.max(np.abs(np.interp(xs[i0 : i1 + 1], xs[idx], hs[idx]) - hs[i0 : i1 + 1])))
    verts = np.column_stack([xs[idx], hs[idx]])
    if hs[i0] > floor + 1e-9:
        verts = np.vstack([[xs[i0] - _PROFILE_REACH, hs[i0]], verts])
    if hs[i1] > floor + 1e-9:
        verts = np.vstack([verts, [xs[i1] + _PROFILE_REACH, hs[i1]]])
    return verts, err, floor


class TerrainLike(Protocol):
    """What the testbed needs of a terrain (``trctl.terrain.Terrain`` provides it)."""

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray: ...


#: Ground geoms collide with the rover's (contype 2) and not with each other (conventions of ``model``).
GROUND_CONTYPE, GROUND_CONAFFINITY = 1, 2
#: Ground geoms outrank the rover's (priority 0): a contact takes the ground's friction and softness.
GROUND_PRIORITY = 1
#: Loose soil and sand (``SurfacePatch.soft``), a labelled approximation: MuJoCo has no deformable soil.
#: A soft, lossy contact (time constant 0.05 s, damping ratio 0.6; impedance 0.5 -> 0.95 over 5 cm)
#: that lets a loaded wheel sink about 1-2 cm, the order of Curiosity's sinkage in loose sand
#: (Arvidson et al. 2017, J. Field Robotics 34(3)); friction comes from the terrain (about 0.6: dry
#: sand's internal friction angle of 30-35 deg, Wong, "Theory of Ground Vehicles", 4th ed., Table 2.3).
SOIL_SOLREF = (0.05, 0.6)
SOIL_SOLIMP = (0.5, 0.95, 0.05)
_RGBA = {"tile": (0.6, 0.6, 0.62, 1.0), "cap": (0.45, 0.35, 0.3, 1.0), "hemisphere": (0.8, 0.8, 0.85, 1.0)}


def ground_geom_names(k: int, patch: SurfacePatch) -> list[str]:
    """The MuJoCo geom names ``add_ground`` gives patch ``k``: one, or one box per profile segment.

    Parameters: ``k`` — the patch's index in the list; ``patch`` — the patch.
    """
    n = len(np.asarray(patch.heights)) - 1 if patch.kind == "profile" else 1
    return [f"ground{k}" + (f"_{i}" if i else "") for i in range(n)]


def contact_params(p: SurfacePatch, cfg: PlantConfig) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(solref, solimp) a contact on patch ``p`` uses: the patch's own, else soil for a soft patch, else
    the plant's hard contact.

    Parameters: ``p`` — the patch; ``cfg`` — the plant (``solref``, ``solimp``).
    """
    if p.solref is not None and p.solimp is not None:
        return tuple(p.solref), tuple(p.solimp)
    if p.soft:
        return SOIL_SOLREF, SOIL_SOLIMP
    return tuple(cfg.solref), tuple(cfg.solimp)


def _contact(g: Any, p: SurfacePatch, cfg: PlantConfig) -> None:
    """Contact properties of a ground geom: the patch's friction and softness, at ``GROUND_PRIORITY``
    so that every rover-ground contact uses them (MuJoCo takes a contact's friction, solref and solimp
    from the geom of higher priority)."""
    g.contype, g.conaffinity, g.condim = GROUND_CONTYPE, GROUND_CONAFFINITY, 3
    g.priority = GROUND_PRIORITY
    g.friction = [p.friction, 0.005, 0.0001]
    ref, imp = contact_params(p, cfg)
    g.solref = list(ref)
    g.solimp = [*imp, 0.5, 2.0]


def add_ground(spec: Any, patches: list[SurfacePatch], cfg: PlantConfig) -> list[np.ndarray]:
    """Add ``patches`` to ``spec`` (a ``mujoco.MjSpec`` with radian angles) as geoms of its world body.

    Parameters: ``spec`` — the model spec; ``patches`` — the ground; ``cfg`` — the plant (hard-contact
    softness). Returns the height-field data (normalised to [0, 1], MuJoCo row order), one array per
    height field in order, to copy into ``model.hfield_data`` after compiling.
    """
    import mujoco

    G = mujoco.mjtGeom
    wb = spec.worldbody
    data: list[np.ndarray] = []
    for k, p in enumerate(patches):
        name = f"ground{k}"
        if p.kind == "plane":
            gx, gy = p.gradient
            g = wb.add_geom(name=name, type=G.mjGEOM_PLANE, size=[0.0, 0.0, 1.0],
                            pos=to_mujoco([p.centre[0], p.centre[1], -p.centre[2]]))  # fmt: skip
            # surface z_mj = h(x, -y_mj): its upward normal in MuJoCo axes is (-dh/dx, +dh/dy, 1)
            g.alt.type = mujoco.mjtOrientation.mjORIENTATION_ZAXIS
            g.alt.zaxis = [-gx, gy, 1.0]
            g.rgba = [0.75, 0.6, 0.45, 1.0]
            _contact(g, p, cfg)
        elif p.kind == "hfield":
            h = np.asarray(p.heights, dtype=float)
            if h.ndim != 2 or min(h.shape) < 2 or not np.isfinite(h).all():
                raise ValueError(f"terrain patch {k}: heights must be a finite (ny, nx) grid, nx, ny >= 2")
            x0, x1, y0, y1 = p.bounds
            if not (x1 > x0 and y1 > y0):
                raise ValueError(f"terrain patch {k}: empty bounds {p.bounds}")
            hmin, hmax = float(h.min()), float(h.max())
            span = max(hmax - hmin, 1e-6)
            # MuJoCo rows run along its +y = trctl -y: flip the rows of the (y-ascending) grid.
            data.append(((h - hmin) / span)[::-1, :].astype(np.float32).ravel())
            spec.add_hfield(name=f"hf{k}", nrow=h.shape[0], ncol=h.shape[1],
                            size=[0.5 * (x1 - x0), 0.5 * (y1 - y0), span, 0.5])  # fmt: skip
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            g = wb.add_geom(name=name, type=G.mjGEOM_HFIELD, hfieldname=f"hf{k}",
                            pos=to_mujoco([cx, cy, -hmin]))  # fmt: skip
            g.rgba = [0.7, 0.55, 0.4, 1.0]
            _contact(g, p, cfg)
        elif p.kind == "profile":
            _add_profile(wb, k, p, cfg)
        elif p.kind in ("sphere", "ellipsoid", "box"):
            cx, cy, ch = p.centre
            kind = {"sphere": G.mjGEOM_SPHERE, "ellipsoid": G.mjGEOM_ELLIPSOID, "box": G.mjGEOM_BOX}[p.kind]
            g = wb.add_geom(name=name, type=kind, pos=to_mujoco([cx, cy, -ch]))
            size = [float(v) for v in p.size]
            g.size = size + [0.0] * (3 - len(size))
            g.alt.type = mujoco.mjtOrientation.mjORIENTATION_EULER
            g.alt.euler = [0.0, 0.0, yaw_to_mujoco(p.yaw)]
            g.rgba = list(_RGBA.get(p.label, (0.8, 0.7, 0.5, 1.0)))
            _contact(g, p, cfg)
        else:
            raise ValueError(f"terrain patch {k}: unknown kind {p.kind!r}")
    return data


def _add_profile(wb: Any, k: int, p: SurfacePatch, cfg: PlantConfig) -> None:
    """One box per polyline segment, its top face on the segment, ``p.thickness`` deep, pitched about
    MuJoCo y (a segment rising by theta along +x is a rotation by -theta about MuJoCo +y)."""
    import mujoco

    v = np.asarray(p.heights, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 2 or not np.isfinite(v).all():
        raise ValueError(f"terrain patch {k}: profile vertices must be a finite (n >= 2, 2) array")
    dxs = np.diff(v[:, 0])
    if np.any(dxs <= 0):
        raise ValueError(f"terrain patch {k}: profile vertices must have increasing x")
    _, _, ya, yb = p.bounds
    t = float(p.thickness)
    if not (yb > ya and math.isfinite(t) and t > 0):
        raise ValueError(f"terrain patch {k}: profile needs y bounds ya < yb and a thickness > 0")
    theta = np.arctan2(np.diff(v[:, 1]), dxs)
    half = 0.5 * np.hypot(dxs, np.diff(v[:, 1]))
    mx, mh = 0.5 * (v[1:, 0] + v[:-1, 0]), 0.5 * (v[1:, 1] + v[:-1, 1])
    # the box centre lies t below the segment's midpoint along its upward normal (-sin, cos) in (x, h)
    cx, ch = mx + t * np.sin(theta), mh - t * np.cos(theta)
    y_mj = -0.5 * (ya + yb)
    for i, name in enumerate(ground_geom_names(k, p)):
        g = wb.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[half[i], 0.5 * (yb - ya), t],
                        pos=[cx[i], y_mj, ch[i]])  # fmt: skip
        g.alt.type = mujoco.mjtOrientation.mjORIENTATION_EULER
        g.alt.euler = [0.0, -float(theta[i]), 0.0]
        g.rgba = [0.7, 0.55, 0.4, 1.0]
        _contact(g, p, cfg)
