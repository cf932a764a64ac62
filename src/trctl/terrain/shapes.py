"""Terrains: elevation fields ``h(x, y)`` with analytic gradients, one description for every consumer.

World frame and signs are conventions §10: world x along the rover's initial heading, y to its right,
z down; ``h`` is the elevation (positive **up**) and the surface is ``z = -h(x, y)``. Every terrain
gives, vectorised over arrays of points (metres, world frame):

- ``height(x, y) -> h``; ``gradient(x, y) -> (dh/dx, dh/dy)``; ``hessian(x, y) -> (h_xx, h_xy, h_yy)``
  (analytic for every built-in terrain; used by the settling simulator's contact search);
- ``bounds -> (xmin, xmax, ymin, ymax)``, the region of interest; ``friction`` (1.0 = high-friction
  rock or tile, lower for sand);
- ``features``: primitive features (``Feature``: hemisphere/spherical-cap rocks, smooth rocks, flat
  tiles) that the physics testbed can build as MuJoCo primitives;
- ``sample_grid(nx, ny)`` (an elevation grid) and ``to_dict()`` / ``from_dict()`` / ``save()`` /
  ``load()`` for TOML or JSON descriptions.

``make(name, geom=..., wheel=..., **params)`` builds the named terrains of the paper's tests (Sec. 3):
flat, dome (the 15 cm load-cell hemisphere), ramp (9 deg rigid ramp), slope (up to 20 deg, up / down /
across), bump (speed bump), step (rounded step), complex (the Fig. 9 tile course), rocks (seeded random
rock field) and profile (a 2D profile ``h(x)``). Features are placed relative to the rover's start pose
on a wheel's track (``geom.user_wheel_positions``: O at the world origin, heading +x).

Smoothness matters to the simulators (their finite differences): bump, step, ramp and the lateral
edges of strips are C3 (septic smootherstep; the ramp C4); a wheel of radius R_w has a unique contact
point wherever the surface's concave radius of curvature exceeds R_w (true of the defaults for every
preset). The hemisphere and spherical caps meet the ground at a kink (their edge), where a wheel's
contact point jumps from the ground to the rock.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

__all__ = [
    "Terrain",
    "Feature",
    "FEATURE_KINDS",
    "Flat",
    "Plane",
    "Strip",
    "STRIP_SHAPES",
    "Profile",
    "Composite",
    "finite_value",
    "parse_bounds",
]

Array = np.ndarray


# --------------------------------------------------------------------------------------------- helpers
def _s7(t: Array) -> tuple[Array, Array, Array]:
    """Septic smootherstep on [0, 1] (clamped outside; C3: its first three derivatives vanish at both
    ends) and its first two derivatives."""
    t = np.clip(t, 0.0, 1.0)
    t2 = t * t
    t4 = t2 * t2
    return (
        t4 * (35.0 - 84.0 * t + 70.0 * t2 - 20.0 * t2 * t),
        140.0 * t2 * t * (1.0 - t) ** 3,
        420.0 * t2 * (1.0 - t) ** 2 * (1.0 - 2.0 * t),
    )


def _s7_integral(t: Array) -> Array:
    """Integral of the clamped smootherstep from -inf to t (0 before 0, t - 1/2 after 1)."""
    tc = np.clip(t, 0.0, 1.0)
    poly = tc**5 * (7.0 - 14.0 * tc + 10.0 * tc * tc - 2.5 * tc**3)
    return np.where(t > 1.0, t - 0.5, poly)


def _arr(x: Any) -> Array:
    return np.asarray(x, dtype=float)


def finite_value(name: str, v: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name}: must be a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise ValueError(f"{name}: must be finite, got {v!r}")
    if positive and f <= 0:
        raise ValueError(f"{name}: must be > 0, got {v!r}")
    if nonneg and f < 0:
        raise ValueError(f"{name}: must be >= 0, got {v!r}")
    return f


def parse_bounds(v: Any) -> tuple[float, float, float, float]:
    try:
        b = tuple(finite_value("bounds", x) for x in v)
    except TypeError:
        raise ValueError(f"bounds: expected (xmin, xmax, ymin, ymax), got {v!r}") from None
    if len(b) != 4 or not (b[0] < b[1] and b[2] < b[3]):
        raise ValueError(f"bounds: expected (xmin, xmax, ymin, ymax) with min < max, got {v!r}")
    return b[0], b[1], b[2], b[3]


_DEFAULT_BOUNDS = (-3.0, 10.0, -3.0, 3.0)


# --------------------------------------------------------------------------------------------- base
@dataclass(frozen=True, kw_only=True)
class Terrain:
    """Base class of every terrain (see the module docstring for the contract)."""

    friction: float = 1.0
    bounds: tuple[float, float, float, float] = _DEFAULT_BOUNDS
    name: str = ""

    kind: ClassVar[str] = "terrain"

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction", finite_value("friction", self.friction, nonneg=True))
        object.__setattr__(self, "bounds", parse_bounds(self.bounds))
        if not isinstance(self.name, str):
            raise ValueError(f"name: must be a string, got {self.name!r}")

    # -- the field ------------------------------------------------------------------------------
    def height(self, x: Array, y: Array) -> Array:
        """Elevation ``h`` (m, positive up) at world points ``(x, y)``; arrays broadcast."""
        raise NotImplementedError

    def gradient(self, x: Array, y: Array) -> tuple[Array, Array]:
        """``(dh/dx, dh/dy)`` at world points ``(x, y)``."""
        raise NotImplementedError

    def hessian(self, x: Array, y: Array) -> tuple[Array, Array, Array]:
        """``(h_xx, h_xy, h_yy)``; this default differentiates ``gradient`` centrally (subclasses with
        an analytic form override it)."""
        d = 1e-6
        x, y = np.broadcast_arrays(_arr(x), _arr(y))
        gxp, gyp = self.gradient(x + d, y)
        gxm, gym = self.gradient(x - d, y)
        _, gyyp = self.gradient(x, y + d)
        _, gyym = self.gradient(x, y - d)
        return (gxp - gxm) / (2 * d), (gyp - gym) / (2 * d), (gyyp - gyym) / (2 * d)

    @property
    def features(self) -> tuple[Feature, ...]:
        """Primitive features (rocks, tiles) on top of the base surface; empty for plain surfaces."""
        return ()

    @property
    def y_invariant(self) -> bool:
        """True where ``h`` does not depend on y (a 2D profile terrain)."""
        return False

    def sample_grid(
        self, nx: int, ny: int, bounds: tuple[float, float, float, float] | None = None
    ) -> tuple[Array, Array, Array]:
        """Elevation on a regular grid: ``(x (nx,), y (ny,), h (ny, nx))`` over ``bounds`` (default
        ``self.bounds``); ``h[j, i] = height(x[i], y[j])``."""
        if int(nx) < 2 or int(ny) < 2:
            raise ValueError(f"sample_grid: nx and ny must be >= 2, got {nx}, {ny}")
        b = self.bounds if bounds is None else parse_bounds(bounds)
        xs = np.linspace(b[0], b[1], int(nx))
        ys = np.linspace(b[2], b[3], int(ny))
        X, Y = np.meshgrid(xs, ys)
        return xs, ys, self.height(X, Y)

    # -- description ----------------------------------------------------------------------------
    def _params(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "name" and not v:
                continue
            if isinstance(v, tuple):
                v = [list(e) if isinstance(e, tuple) else e for e in v]
            out[f.name] = v
        return out

    def to_dict(self) -> dict[str, Any]:
        """A plain mapping (TOML/JSON-ready) that ``from_dict`` turns back into an equal terrain."""
        return {"kind": self.kind, **self._params()}

    def save(self, path: str | Path) -> Path:
        """Write the description as TOML (``.toml``) or JSON (any other extension)."""
        p = Path(path)
        d = self.to_dict()
        if p.suffix.lower() == ".toml":
            import tomli_w

            p.write_text(tomli_w.dumps({"terrain": d}))
        else:
            p.write_text(json.dumps({"terrain": d}, indent=1))
        return p


# --------------------------------------------------------------------------------------------- features
FEATURE_KINDS = ("hemisphere", "cap", "smooth", "tile")


@dataclass(frozen=True, kw_only=True)
class Feature:
    """A primitive feature on top of the base surface (world frame, elevation up).

    - ``hemisphere``: a sphere of ``radius`` centred on the ground at ``center`` (the 15 cm load-cell
      dome); ``height`` is the radius.
    - ``cap``: an embedded rock, the part of a sphere above the ground: base ``radius`` a, ``height``
      H <= a; sphere radius ``(a^2 + H^2) / 2H``, sphere centre ``sphere_center_elevation`` = H - that
      (below ground). Its edge is a kink.
    - ``smooth``: a C2 rock ``H (1 - r^2/a^2)^3`` of base radius a; no kink (for smooth-terrain tests).
    - ``tile``: a flush, flat tile (``size`` = (lx, ly)) of its own ``friction``; no height.
    """

    kind: str
    center: tuple[float, float]
    radius: float = 0.0
    height: float = 0.0
    size: tuple[float, float] = (0.0, 0.0)
    friction: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in FEATURE_KINDS:
            raise ValueError(f"feature kind: unknown {self.kind!r}; choose one of {FEATURE_KINDS}")
        try:
            c = tuple(finite_value("feature center", v) for v in self.center)
        except TypeError:
            raise ValueError(f"feature center: expected (x, y), got {self.center!r}") from None
        if len(c) != 2:
            raise ValueError(f"feature center: expected (x, y), got {self.center!r}")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "friction", finite_value("feature friction", self.friction, nonneg=True))
        if self.kind == "tile":
            s = tuple(finite_value("tile size", v, positive=True) for v in self.size)
            if len(s) != 2:
                raise ValueError(f"tile size: expected (lx, ly), got {self.size!r}")
            object.__setattr__(self, "size", s)
            return
        a = finite_value(f"{self.kind} radius", self.radius, positive=True)
        object.__setattr__(self, "radius", a)
        if self.kind == "hemisphere":
            object.__setattr__(self, "height", a)
        H = finite_value(f"{self.kind} height", self.height, positive=True)
        if self.kind == "cap" and H > a:
            raise ValueError(f"cap height: must not exceed its base radius {a} (use a hemisphere), got {H}")
        object.__setattr__(self, "height", H)

    @property
    def sphere_radius(self) -> float:
        """Radius of the sphere a hemisphere or cap is cut from."""
        return (self.radius**2 + self.height**2) / (2.0 * self.height)

    @property
    def sphere_center_elevation(self) -> float:
        """Elevation of that sphere's centre (<= 0: on or below the ground)."""
        return self.height - self.sphere_radius

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """Bounding box (xmin, xmax, ymin, ymax) of its footprint."""
        x, y = self.center
        hx, hy = (self.size[0] / 2, self.size[1] / 2) if self.kind == "tile" else (self.radius,) * 2
        return x - hx, x + hx, y - hy, y + hy

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": self.kind, "center": list(self.center)}
        if self.kind == "tile":
            d.update(size=list(self.size), friction=self.friction)
        else:
            d.update(radius=self.radius, height=self.height)
            if self.friction != 1.0:
                d["friction"] = self.friction
        return d

    # field value, gradient, Hessian; only the points inside the footprint are passed in
    def _eval(self, dx: Array, dy: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        a, H = self.radius, self.height
        r2 = dx * dx + dy * dy
        if self.kind == "smooth":
            u = np.maximum(1.0 - r2 / (a * a), 0.0)
            h = H * u**3
            k = -6.0 * H * u**2 / (a * a)  # dh/dx = k dx
            kk = 24.0 * H * u / a**4  # d k / d(r2) * 2
            return h, k * dx, k * dy, k + kk * dx * dx, kk * dx * dy, k + kk * dy * dy
        Rs = self.sphere_radius
        zc = H - Rs
        # guard the hemisphere's vertical edge (r -> a) against a division by zero
        S = np.maximum(Rs * Rs - r2, 1e-18)
        rt = np.sqrt(S)
        h = np.maximum(zc + rt, 0.0)
        inv = 1.0 / rt
        inv3 = inv / S
        return (
            h,
            -dx * inv,
            -dy * inv,
            -inv - dx * dx * inv3,
            -dx * dy * inv3,
            -inv - dy * dy * inv3,
        )


# --------------------------------------------------------------------------------------------- surfaces
@dataclass(frozen=True, kw_only=True)
class Flat(Terrain):
    """Level ground at ``elevation`` (m)."""

    elevation: float = 0.0
    kind: ClassVar[str] = "flat"

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "elevation", finite_value("elevation", self.elevation))

    def height(self, x: Array, y: Array) -> Array:
        x, y = np.broadcast_arrays(_arr(x), _arr(y))
        return np.full(x.shape, self.elevation)

    def gradient(self, x: Array, y: Array) -> tuple[Array, Array]:
        x, _ = np.broadcast_arrays(_arr(x), _arr(y))
        return np.zeros(x.shape), np.zeros(x.shape)

    def hessian(self, x: Array, y: Array) -> tuple[Array, Array, Array]:
        x, _ = np.broadcast_arrays(_arr(x), _arr(y))
        z = np.zeros(x.shape)
        return z, z, z

    @property
    def y_invariant(self) -> bool:
        return True


@dataclass(frozen=True, kw_only=True)
class Plane(Terrain):
    """A planar slope through ``origin`` (x, y) at elevation 0: inclination ``angle`` (rad), rising
    toward the world heading ``azimuth`` (rad; 0 = +x, pi/2 = +y, to the right)."""

    angle: float = 0.0
    azimuth: float = 0.0
    origin: tuple[float, float] = (0.0, 0.0)
    kind: ClassVar[str] = "plane"

    def __post_init__(self) -> None:
        super().__post_init__()
        a = finite_value("angle", self.angle)
        if not -math.radians(60) <= a <= math.radians(60):
            raise ValueError(f"angle: a slope must lie within +/-60 deg, got {math.degrees(a):.1f} deg")
        object.__setattr__(self, "angle", a)
        object.__setattr__(self, "azimuth", finite_value("azimuth", self.azimuth))
        object.__setattr__(self, "origin", tuple(finite_value("origin", v) for v in self.origin))

    @property
    def _g(self) -> tuple[float, float]:
        t = math.tan(self.angle)
        return t * math.cos(self.azimuth), t * math.sin(self.azimuth)

    def height(self, x: Array, y: Array) -> Array:
        gx, gy = self._g
        return gx * (_arr(x) - self.origin[0]) + gy * (_arr(y) - self.origin[1])

    def gradient(self, x: Array, y: Array) -> tuple[Array, Array]:
        x, _ = np.broadcast_arrays(_arr(x), _arr(y))
        gx, gy = self._g
        return np.full(x.shape, gx), np.full(x.shape, gy)

    def hessian(self, x: Array, y: Array) -> tuple[Array, Array, Array]:
        x, _ = np.broadcast_arrays(_arr(x), _arr(y))
        z = np.zeros(x.shape)
        return z, z, z

    @property
    def y_invariant(self) -> bool:
        return abs(math.sin(self.azimuth) * math.tan(self.angle)) < 1e-15


STRIP_SHAPES = ("bump", "step", "ramp")


@dataclass(frozen=True, kw_only=True)
class Strip(Terrain):
    """A feature across the path, ``h = p(x) w(y)``: a profile ``p`` along world x times a lateral
    window ``w`` (1 everywhere when ``width`` is None, else 1 over ``|y - y_center| <= (width -
    edge) / 2`` falling smoothly to 0 over ``edge``).

    - ``bump`` (speed bump): ``p = rise (1 - t^2)^4``, ``t = (x - start) / (length/2) - 1``, i.e. a
      C3 hump of base ``length`` starting at ``start``.
    - ``step`` (rounded step): ``p = rise S((x - start) / length)``, S the septic (C3) smootherstep.
    - ``ramp``: slope rising at ``angle`` to ``rise``, a ``top`` plateau, then (``descend``) back
      down; the slope itself is blended in and out over ``blend`` (so h is C4 and the 9 deg is reached
      when the rise is longer than ``blend``).
    """

    shape: str = "bump"
    start: float = 1.0
    rise: float = 0.1
    length: float = 0.8
    angle: float = math.radians(9.0)
    top: float = 1.0
    blend: float = 0.3
    descend: bool = True
    y_center: float = 0.0
    width: float | None = None
    edge: float = 0.15
    kind: ClassVar[str] = "strip"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.shape not in STRIP_SHAPES:
            raise ValueError(f"shape: unknown {self.shape!r}; choose one of {STRIP_SHAPES}")
        for n in ("start", "rise", "y_center"):
            object.__setattr__(self, n, finite_value(n, getattr(self, n)))
        for n in ("length", "blend", "edge"):
            object.__setattr__(self, n, finite_value(n, getattr(self, n), positive=True))
        object.__setattr__(self, "top", finite_value("top", self.top, nonneg=True))
        a = finite_value("angle", self.angle)
        if self.shape == "ramp" and not 0 < abs(a) < math.radians(60):
            raise ValueError(f"angle: a ramp needs 0 < |angle| < 60 deg, got {math.degrees(a):.2f} deg")
        object.__setattr__(self, "angle", a)
        if not isinstance(self.descend, bool):
            raise ValueError(f"descend: must be true or false, got {self.descend!r}")
        if self.width is not None:
            w = finite_value("width", self.width, positive=True)
            if w <= self.edge:
                raise ValueError(f"width: must exceed edge ({self.edge} m), got {w}")
            object.__setattr__(self, "width", w)

    def _params(self) -> dict[str, Any]:
        d = super()._params()
        if self.width is None:
            del d["width"]  # TOML has no null
        return d

    @property
    def y_invariant(self) -> bool:
        return self.width is None

    def _profile(self, x: Array) -> tuple[Array, Array, Array]:
        if self.shape == "bump":
            half = self.length / 2
            t = (x - self.start) / half - 1.0
            u = np.maximum(1.0 - t * t, 0.0)
            H = self.rise
            return H * u**4, -8.0 * H * t * u**3 / half, H * (48.0 * t * t * u**2 - 8.0 * u**3) / half**2
        if self.shape == "step":
            L = self.length
            s, ds, dds = _s7((x - self.start) / L)
            return self.rise * s, self.rise * ds / L, self.rise * dds / L**2
        # ramp: slope = tan(angle) [S((x-a)/b) - S((x-a-L)/b)] - (descend) same shifted
        tg = math.tan(self.angle)
        run = self.rise / tg
        b = self.blend
        pulses = [(self.start, 1.0)]
        if self.descend:
            pulses.append((self.start + run + b + self.top, -1.0))
        h = np.zeros_like(x)
        g = np.zeros_like(x)
        k = np.zeros_like(x)
        for a0, sign in pulses:
            for a, sgn in ((a0, 1.0), (a0 + run, -1.0)):
                t = (x - a) / b
                s, ds, _ = _s7(t)
                h += sign * sgn * tg * b * _s7_integral(t)
                g += sign * sgn * tg * s
                k += sign * sgn * tg * ds / b
        return h, g, k

    def _window(self, y: Array) -> tuple[Array, Array, Array]:
        if self.width is None:
            one = np.ones_like(y)
            return one, np.zeros_like(y), np.zeros_like(y)
        e = self.edge
        d = y - self.y_center
        sg = np.where(d >= 0, 1.0, -1.0)
        s, ds, dds = _s7((self.width / 2 - np.abs(d)) / e + 0.5)
        return s, -sg * ds / e, dds / e**2

    def height(self, x: Array, y: Array) -> Array:
        x, y = np.broadcast_arrays(_arr(x), _arr(y))
        return self._profile(x)[0] * self._window(y)[0]

    def gradient(self, x: Array, y: Array) -> tuple[Array, Array]:
        x, y = np.broadcast_arrays(_arr(x), _arr(y))
        p, dp, _ = self._profile(x)
        w, dw, _ = self._window(y)
        return dp * w, p * dw

    def hessian(self, x: Array, y: Array) -> tuple[Array, Array, Array]:
        x, y = np.broadcast_arrays(_arr(x), _arr(y))
        p, dp, ddp = self._profile(x)
        w, dw, ddw = self._window(y)
        return ddp * w, dp * dw, p * ddw


@dataclass(frozen=True, kw_only=True)
class Profile(Terrain):
    """A 2D profile terrain: ``h(x)`` through ``points`` ((x, h) pairs, x increasing) by a C2 cubic
    spline with zero end slopes, level beyond the ends; the same for every y."""

    points: tuple[tuple[float, float], ...] = ((0.0, 0.0), (1.0, 0.0))
    kind: ClassVar[str] = "profile"

    def __post_init__(self) -> None:
        super().__post_init__()
        try:
            pts = tuple((finite_value("points", p[0]), finite_value("points", p[1])) for p in self.points)
        except (TypeError, IndexError):
            raise ValueError(f"points: expected a list of (x, h) pairs, got {self.points!r}") from None
        if len(pts) < 2:
            raise ValueError("points: a profile needs at least two (x, h) points")
        xs = np.array([p[0] for p in pts])
        if np.any(np.diff(xs) <= 0):
            raise ValueError("points: x must be strictly increasing")
        object.__setattr__(self, "points", pts)
        from scipy.interpolate import CubicSpline

        hs = np.array([p[1] for p in pts])
        sp = CubicSpline(xs, hs, bc_type=((1, 0.0), (1, 0.0)))
        object.__setattr__(self, "_sp", (sp, sp.derivative(1), sp.derivative(2), xs[0], xs[-1]))

    @property
    def y_invariant(self) -> bool:
        return True

    def _eval(self, x: Array, k: int) -> Array:
        sp = self._sp  # type: ignore[attr-defined]
        xc = np.clip(x, sp[3], sp[4])
        v = sp[k](xc)
        return v if k == 0 else np.where((x < sp[3]) | (x > sp[4]), 0.0, v)

    def height(self, x: Array, y: Array) -> Array:
        x, _ = np.broadcast_arrays(_arr(x), _arr(y))
        return self._eval(x, 0)

    def gradient(self, x: Array, y: Array) -> tuple[Array, Array]:
        x, _ = np.broadcast_arrays(_arr(x), _arr(y))
        return self._eval(x, 1), np.zeros(x.shape)

    def hessian(self, x: Array, y: Array) -> tuple[Array, Array, Array]:
        x, _ = np.broadcast_arrays(_arr(x), _arr(y))
        z = np.zeros(x.shape)
        return self._eval(x, 2), z, z


@dataclass(frozen=True, kw_only=True)
class Composite(Terrain):
    """A base surface with features on top: ``h = h_base + max(0, max_k h_k)`` (embedded rocks do not
    add up where they overlap; the highest wins). Tiles add no height, only their friction."""

    base: Terrain = field(default_factory=Flat)
    items: tuple[Feature, ...] = ()
    kind: ClassVar[str] = "composite"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.base, Terrain) or isinstance(self.base, Composite):
            raise ValueError("base: must be a plain terrain (flat, plane, strip or profile)")
        items = tuple(f if isinstance(f, Feature) else Feature(**f) for f in self.items)
        object.__setattr__(self, "items", items)
        solid = [f for f in items if f.kind != "tile"]
        ext = np.array([f.extent for f in solid]).reshape(-1, 4)
        object.__setattr__(self, "_solid", (solid, ext))

    @property
    def features(self) -> tuple[Feature, ...]:
        return self.items

    @property
    def y_invariant(self) -> bool:
        return self.base.y_invariant and not self._solid[0]  # type: ignore[attr-defined]

    def _params(self) -> dict[str, Any]:
        d = super()._params()
        d["base"] = self.base.to_dict()
        d["items"] = [f.to_dict() for f in self.items]
        return d

    def _top(self, x: Array, y: Array) -> tuple[Array, ...]:
        """Feature field: value and derivatives of the highest feature at each point (0 where none)."""
        x, y = np.broadcast_arrays(_arr(x), _arr(y))
        shape = x.shape
        xf, yf = x.ravel(), y.ravel()
        best = np.zeros((6, xf.size))
        solid, ext = self._solid  # type: ignore[attr-defined]
        if solid:
            # cull by bounding box first: only the points over a feature are evaluated for it
            inx = (xf[None, :] >= ext[:, 0:1]) & (xf[None, :] <= ext[:, 1:2])
            for k in np.flatnonzero(inx.any(axis=1)):
                f = solid[k]
                m = inx[k] & (yf >= ext[k, 2]) & (yf <= ext[k, 3])
                idx = np.flatnonzero(m)
                if idx.size == 0:
                    continue
                dx, dy = xf[idx] - f.center[0], yf[idx] - f.center[1]
                inside = dx * dx + dy * dy < f.radius * f.radius
                idx, dx, dy = idx[inside], dx[inside], dy[inside]
                vals = np.array(f._eval(dx, dy))
                better = vals[0] > best[0, idx]
                best[:, idx[better]] = vals[:, better]
        return tuple(b.reshape(shape) for b in best)

    def height(self, x: Array, y: Array) -> Array:
        return self.base.height(x, y) + self._top(x, y)[0]

    def gradient(self, x: Array, y: Array) -> tuple[Array, Array]:
        gx, gy = self.base.gradient(x, y)
        t = self._top(x, y)
        return gx + t[1], gy + t[2]

    def hessian(self, x: Array, y: Array) -> tuple[Array, Array, Array]:
        a, b, c = self.base.hessian(x, y)
        t = self._top(x, y)
        return a + t[3], b + t[4], c + t[5]

    def friction_at(self, x: Array, y: Array) -> Array:
        """Friction at world points: a tile's own where the point lies on it, else ``self.friction``."""
        x, y = np.broadcast_arrays(_arr(x), _arr(y))
        mu = np.full(x.shape, self.friction)
        for f in self.items:
            if f.kind == "tile":
                x0, x1, y0, y1 = f.extent
                mu = np.where((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1), f.friction, mu)
        return mu
