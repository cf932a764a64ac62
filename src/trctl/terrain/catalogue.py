"""The named terrains of the paper's tests (Sec. 3), placed for a rover: ``make(name, geom, wheel, ...)``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .shapes import Composite, Feature, Flat, Plane, Profile, Strip, Terrain, finite_value, parse_bounds

__all__ = ["COURSE_DEFAULTS", "TERRAIN_NAMES", "make"]

TERRAIN_NAMES = (
    "flat", "dome", "ramp", "slope", "bump", "step", "complex", "complex-course", "rocks", "profile",
)  # fmt: skip

#: The random layout of ``complex-course`` (``make``): tile-position jitter (m, uniform +/-), per-side
#: rock-position jitter (m, uniform +/-) and per-side relative rock-height jitter (uniform +/-).
COURSE_DEFAULTS = {"spacing_jitter": 0.15, "rock_jitter": 0.03, "height_jitter": 0.15}


def _track(geom: Any, wheel: str | int) -> tuple[float, float]:
    """(x, y) of a wheel's centre at the start pose (O at the origin, heading +x), user frame."""
    from ..core.geometry import WHEEL_NAMES

    if isinstance(wheel, str):
        key = wheel.strip().upper()
        if key not in WHEEL_NAMES:
            raise ValueError(f"wheel: unknown {wheel!r}; choose one of {list(WHEEL_NAMES)}")
        i = WHEEL_NAMES.index(key)
    else:
        i = int(wheel)
        if not 0 <= i < 6:
            raise ValueError(f"wheel: index must be 0..5, got {wheel!r}")
    p = geom.user_wheel_positions[i]
    return float(p[0]), float(p[1])


def _rover_box(geom: Any, length: float) -> tuple[float, float, float, float]:
    p = geom.user_wheel_positions
    m = 1.5 * geom.R_w + 0.5
    return (
        float(p[:, 0].min()) - m - max(0.0, -length),
        float(p[:, 0].max()) + m + max(0.0, length),
        float(p[:, 1].min()) - m,
        float(p[:, 1].max()) + m,
    )


def _angle(params: dict[str, Any], default_deg: float) -> float:
    if "angle_deg" in params:
        if "angle" in params:
            raise ValueError("give angle (rad) or angle_deg, not both")
        return math.radians(finite_value("angle_deg", params.pop("angle_deg")))
    return finite_value("angle", params.pop("angle", math.radians(default_deg)))


def make(name: str, geom: Any = None, wheel: str | int | None = None, **params: Any) -> Terrain:
    """A named terrain placed for ``geom`` (default: the Curiosity preset) starting at the world origin.

    - ``flat``: ``elevation``.
    - ``dome``: the 15 cm hemisphere (``radius``) on ``wheel``'s track (default RF), its centre
      ``ahead`` m (default 0.75; negative: behind, for backward drives) in x from the wheel's start.
    - ``ramp``: 9 deg (``angle`` rad or ``angle_deg``) rigid ramp rising ``height`` (0.25 m), ``top``
      plateau (1 m), ``descend`` (True), starting ``ahead`` m (0.5) in front of the front wheels.
    - ``slope``: a plane of ``angle`` / ``angle_deg`` (default 20 deg), ``direction`` "up" (rises
      ahead), "down" (falls ahead) or "across" (rises to the right; "across-left" to the left).
    - ``bump``: speed bump ``height`` 0.1 m, base ``length`` 0.8 m, ``ahead`` 0.5 m in front of the
      front wheels; across the whole path, or only under ``wheel`` (strip ``width`` 0.6 m) if given.
    - ``step``: rounded step ``height`` 0.1 m over ``length`` 0.5 m, placed like the bump.
    - ``complex``: the Fig. 9 course — ``n_tiles`` (18) flush tiles (``tile_size`` 0.6 m, friction 1)
      at ``spacing`` (1 m) along the left and right wheel tracks, left/right symmetric, each with
      embedded rocks (spherical caps, heights ``rock_heights`` 0.04-0.16 m, ``rock_friction`` 1)
      drawn from ``seed``.
    - ``complex-course``: a procedural Fig. 9 course, one draw per ``seed`` (default 0): the ``complex``
      parameters, plus ``rocks_per_tile`` (1, 3) (inclusive range, uniform), ``height_distribution``
      "uniform" (default) or "loguniform" over ``rock_heights``, and the random layout
      ``spacing_jitter`` (tile centres moved along x by up to +/- 0.15 m, the same on both sides as on
      the testbed), ``rock_jitter`` (each side's rock moved by up to +/- 0.03 m in x and y) and
      ``height_jitter`` (each side's rock height scaled by up to +/- 15 %): the sides are approximately,
      not exactly, symmetric (paper Sec. 3). With the three jitters 0, ``rocks_per_tile`` (1, 3),
      uniform heights and ``seed`` 9 it is exactly ``complex`` (today's course is one draw).
    - ``rocks``: ``n`` (40) embedded rocks (caps, or ``shape`` "smooth") of heights in
      ``height_range`` (0.03, 0.15) m, uniformly over ``area`` (x0, x1, y0, y1), from ``seed``.
    - ``profile``: ``points`` [(x, h), ...] (default: a 10 cm, 1 m long hump 1 m ahead).

    Other keyword parameters (``friction``, ``bounds``, ``name``) go to the terrain itself.
    """
    from ..core.geometry import RoverGeometry

    g = RoverGeometry.preset("curiosity") if geom is None else geom
    key = name.strip().lower()
    if key not in TERRAIN_NAMES:
        raise ValueError(f"terrain: unknown {name!r}; choose one of {list(TERRAIN_NAMES)}")
    p = dict(params)
    common: dict[str, Any] = {k: p.pop(k) for k in ("friction", "name") if k in p}
    common.setdefault("name", key)
    bounds = p.pop("bounds", None)
    front_x = float(g.user_wheel_positions[:, 0].max())

    def done(
        t_kw: dict[str, Any], cls: type[Terrain], length: float, cover: tuple[float, float] | None = None
    ) -> Terrain:
        b = _rover_box(g, length) if bounds is None else tuple(bounds)
        if bounds is None and cover is not None:  # the feature must lie inside, ahead or behind
            b = (min(b[0], cover[0] - 1.0), max(b[1], cover[1] + 1.0), b[2], b[3])
        if p:
            raise ValueError(f"terrain {key}: unknown parameter(s) {sorted(p)}")
        return cls(**t_kw, **common, bounds=b)

    if key == "flat":
        return done({"elevation": p.pop("elevation", 0.0)}, Flat, 3.0)
    if key == "slope":
        ang = _angle(p, 20.0)
        d = str(p.pop("direction", "up")).lower()
        az = {"up": 0.0, "down": math.pi, "across": math.pi / 2, "across-left": -math.pi / 2}.get(d)
        if az is None:
            raise ValueError(f"direction: expected up, down, across or across-left, got {d!r}")
        return done({"angle": ang, "azimuth": az}, Plane, 3.0)
    if key == "dome":
        wx, wy = _track(g, "RF" if wheel is None else wheel)
        a = finite_value("radius", p.pop("radius", 0.15), positive=True)
        ahead = finite_value("ahead", p.pop("ahead", 0.75))
        feat = Feature(kind="hemisphere", center=(wx + ahead, wy), radius=a)
        return done({"base": Flat(), "items": (feat,)}, Composite, abs(ahead) + a + 2.0)
    if key in ("bump", "step", "ramp"):
        ahead = finite_value("ahead", p.pop("ahead", 0.5))
        kw: dict[str, Any] = {"shape": key, "start": front_x + ahead}
        if key == "ramp":
            kw["angle"] = _angle(p, 9.0)
            kw["rise"] = p.pop("height", 0.25)
            for k in ("top", "blend", "descend"):
                if k in p:
                    kw[k] = p.pop(k)
            span = kw["rise"] / math.tan(kw["angle"]) * 2 + kw.get("top", 1.0)
        else:
            kw["rise"] = p.pop("height", 0.1)
            kw["length"] = p.pop("length", 0.8 if key == "bump" else 0.5)
            span = kw["length"]
        if wheel is not None:
            kw["y_center"] = _track(g, wheel)[1]
            kw["width"] = p.pop("width", 0.6)
            if "edge" in p:
                kw["edge"] = p.pop("edge")
        return done(kw, Strip, ahead + span + 3.0, cover=(kw["start"], kw["start"] + span))
    if key == "profile":
        pts = p.pop(
            "points", [(front_x + 1.0 + 0.1 * k, 0.1 * math.sin(math.pi * k / 10) ** 2) for k in range(11)]
        )
        return done({"points": tuple(tuple(q) for q in pts)}, Profile, 4.0)
    if key == "complex":
        return _complex(g, p, common, bounds, {"spacing_jitter": 0.0, "rock_jitter": 0.0,
                                               "height_jitter": 0.0, "seed": 9})  # fmt: skip
    if key == "complex-course":
        return _complex(g, p, common, bounds, {**COURSE_DEFAULTS, "seed": 0})
    return _rocks(g, p, common, bounds)


def _complex(
    g: Any, p: dict[str, Any], common: dict[str, Any], bounds: Any, defaults: dict[str, float]
) -> Terrain:
    """The Fig. 9 course generator behind ``complex`` and ``complex-course`` (``make``). The tile and
    rock draws come from ``seed``'s first stream in the order of the original fixed course; the jitters
    from a second stream, so a zero jitter leaves the first draw untouched."""
    n_tiles = int(p.pop("n_tiles", 18))
    if n_tiles < 2 or n_tiles % 2:
        raise ValueError(f"n_tiles: must be an even number >= 2 (left and right), got {n_tiles}")
    spacing = finite_value("spacing", p.pop("spacing", 1.0), positive=True)
    size = finite_value("tile_size", p.pop("tile_size", 0.6), positive=True)
    hmin, hmax = (finite_value("rock_heights", v, positive=True) for v in p.pop("rock_heights", (0.04, 0.16)))
    if hmin > hmax:
        raise ValueError("rock_heights: min must not exceed max")
    ahead = finite_value("ahead", p.pop("ahead", 0.75))
    tile_friction = finite_value("tile_friction", p.pop("tile_friction", 1.0), nonneg=True)
    rock_friction = finite_value("rock_friction", p.pop("rock_friction", 1.0), nonneg=True)
    rpt = p.pop("rocks_per_tile", (1, 3))
    if (
        not isinstance(rpt, (list, tuple))
        or len(rpt) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in rpt)
        or not 0 <= rpt[0] <= rpt[1]
    ):
        raise ValueError(f"rocks_per_tile: expected two integers 0 <= min <= max, got {rpt!r}")
    dist = str(p.pop("height_distribution", "uniform"))
    if dist not in ("uniform", "loguniform"):
        raise ValueError(f"height_distribution: expected uniform or loguniform, got {dist!r}")
    jit = {k: finite_value(k, p.pop(k, v), nonneg=True) for k, v in defaults.items() if k != "seed"}
    if jit["spacing_jitter"] >= spacing / 2:
        raise ValueError(f"spacing_jitter: must be below half the spacing ({spacing / 2} m)")
    if jit["height_jitter"] >= 1.0:
        raise ValueError("height_jitter: must be below 1 (a fraction of the height)")
    seed = p.pop("seed", defaults["seed"])
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: must be an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)
    lay = np.random.default_rng([seed, 1])  # the layout jitters: a separate stream
    if p:
        raise ValueError(f"terrain complex: unknown parameter(s) {sorted(p)}")
    pos = g.user_wheel_positions
    y_track = float(np.mean(np.abs(pos[:, 1])))  # between the front/rear and middle tracks
    x0 = float(pos[:, 0].max()) + ahead + size / 2
    items: list[Feature] = []
    for k in range(n_tiles // 2):
        xc = x0 + k * spacing
        if jit["spacing_jitter"]:
            xc += float(lay.uniform(-jit["spacing_jitter"], jit["spacing_jitter"]))
        # the same rocks on both sides (mirrored in y, up to the jitters), so yawing off course hits alike
        n_rocks = int(rng.integers(rpt[0], rpt[1] + 1))
        rocks = []
        for _ in range(n_rocks):
            u = float(rng.uniform(0.0, 1.0)) if dist == "loguniform" else float(rng.uniform(hmin, hmax))
            H = hmin * (hmax / hmin) ** u if dist == "loguniform" else u
            a = float(min(size / 2 * 0.9, H * rng.uniform(1.2, 2.0)))
            dx = float(rng.uniform(-(size / 2 - a), size / 2 - a)) if a < size / 2 else 0.0
            dy = float(rng.uniform(-(size / 2 - a), size / 2 - a)) if a < size / 2 else 0.0
            rocks.append((dx, dy, a, min(H, a)))
        for side in (-1.0, 1.0):
            items.append(
                Feature(kind="tile", center=(xc, side * y_track), size=(size, size), friction=tile_friction)
            )
            for dx, dy, a, H in rocks:
                if jit["rock_jitter"] or jit["height_jitter"]:
                    lim = max(0.0, size / 2 - a)
                    rj, hj = jit["rock_jitter"], jit["height_jitter"]
                    dx = float(np.clip(dx + lay.uniform(-rj, rj), -lim, lim))
                    dy = float(np.clip(dy + lay.uniform(-rj, rj), -lim, lim))
                    H = min(a, H * float(1.0 + lay.uniform(-hj, hj)))
                items.append(
                    Feature(kind="cap", center=(xc + dx, side * (y_track + dy)), radius=a, height=H,
                            friction=rock_friction)
                )  # fmt: skip
    length = x0 + (n_tiles // 2) * spacing
    b = _rover_box(g, length + 1.0) if bounds is None else tuple(bounds)
    return Composite(base=Flat(), items=tuple(items), bounds=b, **common)


def _rocks(g: Any, p: dict[str, Any], common: dict[str, Any], bounds: Any) -> Terrain:
    n = int(p.pop("n", 40))
    if n < 0:
        raise ValueError(f"n: must be >= 0, got {n}")
    hmin, hmax = (finite_value("height_range", v, positive=True) for v in p.pop("height_range", (0.03, 0.15)))
    if hmin > hmax:
        raise ValueError("height_range: min must not exceed max")
    shape = str(p.pop("shape", "cap"))
    if shape not in ("cap", "smooth"):
        raise ValueError(f"shape: expected cap or smooth, got {shape!r}")
    pos = g.user_wheel_positions
    xf, yw = float(pos[:, 0].max()), 1.6 * float(np.abs(pos[:, 1]).max())
    default_area = (xf + 0.5, xf + 8.0, -yw, yw)
    area = parse_bounds(p.pop("area", default_area))
    rng = np.random.default_rng(int(p.pop("seed", 0)))
    if p:
        raise ValueError(f"terrain rocks: unknown parameter(s) {sorted(p)}")
    H = rng.uniform(hmin, hmax, n)
    a = H * rng.uniform(1.2, 2.5, n)
    x = rng.uniform(area[0], area[1], n)
    y = rng.uniform(area[2], area[3], n)
    items = tuple(
        Feature(kind=shape, center=(float(x[k]), float(y[k])), radius=float(a[k]), height=float(H[k]))
        for k in range(n)
    )
    b = _rover_box(g, area[1] + 1.0) if bounds is None else tuple(bounds)
    return Composite(base=Flat(), items=items, bounds=b, **common)
