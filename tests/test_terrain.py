"""trctl.terrain: analytic gradients and Hessians, placement, descriptions and bad input (issue 3)."""

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from trctl import WHEEL_NAMES, RoverGeometry
from trctl import terrain as T

PRESETS = ["curiosity", "perseverance", "osr"]
NAMED = [
    ("flat", {}),
    ("dome", {}),
    ("ramp", {}),
    ("slope", {"direction": "across"}),
    ("bump", {}),
    ("bump", {"wheel": "RF"}),
    ("step", {"wheel": "LM", "width": 0.8}),
    ("complex", {}),
    ("rocks", {"shape": "smooth", "n": 12}),
    ("rocks", {}),
    ("profile", {}),
]


def _fd_check(t, x, y, d=1e-6):
    gx, gy = t.gradient(x, y)
    hx = (t.height(x + d, y) - t.height(x - d, y)) / (2 * d)
    hy = (t.height(x, y + d) - t.height(x, y - d)) / (2 * d)
    hxx, hxy, hyy = t.hessian(x, y)
    nxx, nxy, nyy = T.Terrain.hessian(t, x, y)  # the base class differentiates the gradient
    return (gx - hx, gy - hy, hxx - nxx, hxy - nxy, hyy - nyy)


def _away_from_kinks(t, x, y, margin=1e-4):
    """Mask of points not within ``margin`` of a feature edge nor of a crease between rocks."""
    ok = np.ones(x.shape, dtype=bool)
    feats = [f for f in t.features if f.kind != "tile"]
    inside = np.zeros(x.shape, dtype=int)
    for f in feats:
        r = np.hypot(x - f.center[0], y - f.center[1])
        ok &= np.abs(r - f.radius) > margin
        inside += r < f.radius + margin
    return ok & (inside <= 1)


@pytest.mark.parametrize("name,kw", NAMED, ids=[f"{n}-{'-'.join(map(str, k.values()))}" for n, k in NAMED])
def test_gradient_and_hessian_match_finite_differences(name, kw):
    t = T.make(name, geom=RoverGeometry.preset("curiosity"), **kw)
    rng = np.random.default_rng(3)
    x0, x1, y0, y1 = t.bounds
    x, y = rng.uniform(x0, x1, 40000), rng.uniform(y0, y1, 40000)
    # oversample the features, where the field is not trivially flat
    for f in t.features[:30]:
        a = max(f.radius, 0.3)
        x = np.r_[x, rng.uniform(f.center[0] - a, f.center[0] + a, 300)]
        y = np.r_[y, rng.uniform(f.center[1] - a, f.center[1] + a, 300)]
    gx, gy = t.gradient(x, y)
    m = _away_from_kinks(t, x, y) & (np.hypot(gx, gy) < 5.0)  # the hemisphere's side is vertical
    x, y = x[m], y[m]
    assert np.isfinite(t.height(x, y)).all()
    eg = _fd_check(t, x, y)
    assert np.abs(eg[0]).max() < 1e-6 and np.abs(eg[1]).max() < 1e-6
    assert max(np.abs(e).max() for e in eg[2:]) < 1e-3


@given(st.floats(-1.0, 4.0), st.floats(-2.0, 2.0))
def test_smooth_strips_have_continuous_derivatives(x, y):
    """Bump, step and ramp (and strip edges) are C2: derivatives agree from both sides of any point."""
    g = RoverGeometry.preset("curiosity")
    for t in (T.make("bump", geom=g, wheel="RF"), T.make("step", geom=g), T.make("ramp", geom=g)):
        d = 1e-7
        for a, b in zip(t.hessian(x - d, y), t.hessian(x + d, y), strict=True):
            assert abs(float(a) - float(b)) < 1e-3


def test_dome_is_a_15cm_hemisphere_on_the_chosen_wheel_track():
    for preset in PRESETS:
        g = RoverGeometry.preset(preset)
        for w in WHEEL_NAMES:
            t = T.make("dome", geom=g, wheel=w)
            (f,) = t.features
            p = g.user_wheel_positions[WHEEL_NAMES.index(w)]
            assert f.kind == "hemisphere" and f.radius == 0.15 and f.height == 0.15
            assert f.center[1] == pytest.approx(p[1]) and f.center[0] == pytest.approx(p[0] + 0.75)
            assert float(t.height(np.array(f.center[0]), np.array(f.center[1]))) == pytest.approx(0.15)
            assert f.sphere_center_elevation == pytest.approx(0.0)
    # OSR is reversed: its user front wheels are ahead (+x) in the user frame
    g = RoverGeometry.preset("osr")
    assert T.make("dome", geom=g, wheel="RF").features[0].center[0] > 0.2


def test_slope_gradient_is_tan_angle_toward_the_named_direction():
    for d, (ux, uy) in {"up": (1, 0), "down": (-1, 0), "across": (0, 1), "across-left": (0, -1)}.items():
        t = T.make("slope", angle_deg=20, direction=d)
        gx, gy = t.gradient(np.array([0.3]), np.array([-0.2]))
        assert float(gx[0]) == pytest.approx(ux * math.tan(math.radians(20)), abs=1e-12)
        assert float(gy[0]) == pytest.approx(uy * math.tan(math.radians(20)), abs=1e-12)


def test_ramp_reaches_its_angle_and_height_and_comes_back_down():
    t = T.make("ramp", angle_deg=9.0, height=0.25)
    x = np.linspace(*t.bounds[:2], 20001)
    h = t.height(x, np.zeros_like(x))
    gx = t.gradient(x, np.zeros_like(x))[0]
    assert h.max() == pytest.approx(0.25, abs=1e-12)
    assert gx.max() == pytest.approx(math.tan(math.radians(9.0)), rel=1e-9)
    assert gx.min() == pytest.approx(-math.tan(math.radians(9.0)), rel=1e-9)
    assert abs(h[-1]) < 1e-12 and abs(h[0]) < 1e-12


def test_complex_course_has_18_tiles_at_1m_symmetric_left_right():
    g = RoverGeometry.preset("curiosity")
    t = T.make("complex", geom=g)
    tiles = [f for f in t.features if f.kind == "tile"]
    rocks = [f for f in t.features if f.kind == "cap"]
    assert len(tiles) == 18 and all(f.friction == 1.0 for f in tiles)
    xs = sorted({round(f.center[0], 9) for f in tiles})
    assert len(xs) == 9 and np.allclose(np.diff(xs), 1.0)
    left = sorted((f.center[0], -f.center[1], f.radius, f.height) for f in rocks if f.center[1] < 0)
    right = sorted((f.center[0], f.center[1], f.radius, f.height) for f in rocks if f.center[1] > 0)
    assert len(left) == len(right) > 9
    np.testing.assert_allclose(left, right, atol=1e-12)
    # every rock lies inside a tile, and the surface is mirror-symmetric
    for f in rocks:
        assert any(
            abs(f.center[0] - s.center[0]) <= 0.3 and abs(f.center[1] - s.center[1]) <= 0.3 for s in tiles
        )
    x = np.random.default_rng(0).uniform(0, 12, 5000)
    y = np.random.default_rng(1).uniform(-2, 2, 5000)
    np.testing.assert_allclose(t.height(x, y), t.height(x, -y), atol=1e-12)
    assert t.height(x, y).max() > 0.03


def test_rock_field_is_reproducible_from_its_seed():
    a, b, c = T.make("rocks", seed=4), T.make("rocks", seed=4), T.make("rocks", seed=5)
    assert a == b and a != c and len(a.features) == 40


@pytest.mark.parametrize("name,kw", NAMED, ids=[f"{n}-{'-'.join(map(str, k.values()))}" for n, k in NAMED])
def test_description_round_trips_through_dict_toml_and_json(name, kw, tmp_path):
    t = T.make(name, **kw)
    assert T.from_dict(t.to_dict()) == t
    assert T.load(t.save(tmp_path / "t.toml")) == t
    assert T.load(t.save(tmp_path / "t.json")) == t
    json.dumps(t.to_dict())  # plain data only


def test_load_accepts_a_named_terrain_description(tmp_path):
    p = tmp_path / "dome.toml"
    p.write_text('[terrain]\nmake = "dome"\nwheel = "LF"\ngeometry = "perseverance"\nahead = 1.0\n')
    t = T.load(p)
    g = RoverGeometry.preset("perseverance")
    assert t.features[0].center == pytest.approx(
        (g.user_wheel_positions[0, 0] + 1.0, g.user_wheel_positions[0, 1])
    )


def test_sample_grid_matches_height():
    t = T.make("bump", wheel="RF")
    xs, ys, h = t.sample_grid(50, 20)
    assert h.shape == (20, 50)
    assert h[7, 31] == pytest.approx(float(t.height(np.array(xs[31]), np.array(ys[7]))))


@pytest.mark.parametrize(
    "bad",
    [
        {"kind": "lava"},
        {"kind": "flat", "elevation": float("nan")},
        {"kind": "flat", "colour": "red"},
        {"kind": "flat", "friction": -1},
        {"kind": "flat", "bounds": [1, 0, 0, 1]},
        {"kind": "plane", "angle": 2.0},
        {"kind": "strip", "shape": "wave"},
        {"kind": "strip", "width": 0.1, "edge": 0.2},
        {"kind": "profile", "points": [[0, 0], [0, 1]]},
        {"kind": "composite", "items": [{"kind": "cap", "center": [0, 0], "radius": 0.1, "height": 0.2}]},
        {"kind": "composite", "items": [{"kind": "cap", "center": [0], "radius": 0.1, "height": 0.05}]},
        {"kind": "composite", "items": [{"kind": "tile", "center": [0, 0], "size": [0, 1]}]},
        ["not", "a", "table"],
    ],
)
def test_bad_descriptions_raise_clear_errors(bad):
    with pytest.raises(ValueError):
        T.from_dict(bad)


def test_bad_files_and_names_raise_clear_errors(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text("[terrain\nkind=")
    with pytest.raises(ValueError, match="not valid TOML"):
        T.load(p)
    with pytest.raises(ValueError, match="no such"):
        T.load(tmp_path / "missing.json")
    with pytest.raises(ValueError, match="unknown"):
        T.make("moon")
    with pytest.raises(ValueError, match="wheel"):
        T.make("dome", wheel="XX")
    with pytest.raises(ValueError, match="unknown parameter"):
        T.make("bump", colour=3)


@pytest.mark.parametrize("name", ["ramp", "bump", "step"])
@pytest.mark.parametrize("ahead", [-7.5, -1.0, 0.5])
def test_strip_bounds_cover_the_feature_ahead_or_behind(name, ahead):
    """Backward drives place the strip behind the rover: the region of interest must still hold it."""
    t = T.make(name, ahead=ahead)
    x0, x1 = t.start, t.start + (t.rise / math.tan(t.angle) * 2 + t.top if name == "ramp" else t.length)
    assert t.bounds[0] < x0 and t.bounds[1] > x1
