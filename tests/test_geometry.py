import math

import numpy as np
import pytest

from trctl import RoverGeometry

PRESETS = ["curiosity", "perseverance", "osr"]


@pytest.mark.parametrize("preset", PRESETS)
def test_presets_satisfy_flat_ground_identities(preset):
    g = RoverGeometry.preset(preset).validate()
    c, s = math.cos, math.sin
    assert g.X_od == pytest.approx(g.l_db * c(g.kappa2) - g.l_bm * c(g.kappa3), abs=1e-12)
    for z in (
        g.Z_od + g.l_fd * s(g.kappa1),
        g.Z_od + g.l_db * s(g.kappa2) + g.l_bm * s(g.kappa3),
        g.Z_od + g.l_db * s(g.kappa2) + g.l_br * s(g.kappa4),
    ):
        assert z == pytest.approx(-g.R_w, abs=1e-12)


def test_curiosity_matches_published_link_parameters():
    g = RoverGeometry.preset("curiosity")
    expected = dict(l_fd=1.080989, kappa1=0.618077, l_db=0.788915, kappa2=0.298620,
                    l_bm=0.599061, kappa3=0.718422, l_br=0.737293, kappa4=0.564264,
                    X_od=0.303, Z_od=-0.8764)  # fmt: skip
    for k, v in expected.items():
        assert getattr(g, k) == pytest.approx(v, abs=2e-6), k
    np.testing.assert_allclose(g.wheel_positions[0], [1.184, -1.063, -0.25], atol=1e-12)
    np.testing.assert_allclose(g.wheel_positions[4], [-1.074, -1.063, -0.25], atol=1e-12)


def test_osr_preset_is_reversed_but_user_frame_is_the_osr_own():
    g = RoverGeometry.preset("osr")
    assert g.reversed
    p = g.user_wheel_positions
    # user LF is ahead and to the left; the OSR's rocker wheel is at its rear
    assert p[0, 0] > 0 and p[0, 1] < 0 and p[4, 0] < 0 and p[5, 1] > 0
    assert p[2, 0] == 0.0
    # OSR: bogie at the front, so the front wheels are closer to the middle than the rear ones
    assert p[0, 0] < -p[4, 0]


@pytest.mark.parametrize(
    ("field", "value"),
    [("X_od", 0.31), ("Z_od", -0.80), ("kappa3", 0.70), ("kappa4", 0.6), ("R_w", -1.0),
     ("theta_dot_max", 0.0), ("l_fd", float("nan")), ("steer_limit", 2.0), ("rate_limit", 0.0)],
)  # fmt: skip
def test_violations_name_the_parameter(field, value):
    g = RoverGeometry.preset("curiosity")
    with pytest.raises(ValueError, match=field):
        g.with_(**{field: value})


def test_toml_round_trip_keeps_full_precision(tmp_path):
    for name in PRESETS:
        g = RoverGeometry.preset(name)
        f = tmp_path / f"{name}.toml"
        g.save(f)
        assert RoverGeometry.load(f) == g


def test_toml_errors_are_clear(tmp_path):
    g = RoverGeometry.preset("curiosity")
    d = g.to_dict()
    f = tmp_path / "g.toml"
    import tomli_w

    f.write_text(tomli_w.dumps({**d, "wheel_count": 6}))
    with pytest.raises(ValueError, match="unknown key.*wheel_count"):
        RoverGeometry.load(f)
    del d["l_bm"]
    f.write_text(tomli_w.dumps(d))
    with pytest.raises(ValueError, match="missing key.*l_bm"):
        RoverGeometry.load(f)
    d = g.to_dict() | {"R_w": "quarter"}
    f.write_text(tomli_w.dumps(d))
    with pytest.raises(ValueError, match="R_w must be a number"):
        RoverGeometry.load(f)
    f.write_text("l_fd = [")
    with pytest.raises(ValueError, match="not valid TOML"):
        RoverGeometry.load(f)
    with pytest.raises(ValueError, match="no such geometry file"):
        RoverGeometry.load(tmp_path / "absent.toml")
    with pytest.raises(ValueError, match="unknown rover"):
        RoverGeometry.preset("sojourner")
