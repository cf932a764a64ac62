import math
import re
from pathlib import Path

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


# ---------------------------------------------------------------------------------------- plausibility
@pytest.mark.parametrize(
    ("field", "value"),
    [("theta_dot_max", 1e300), ("l_fd", 1e-300), ("R_w", 1e-300), ("rate_limit", 1e-300),
     ("rate_limit", 1e300), ("steer_limit", 1e-300), ("beta_limit", 1e-300), ("rho_limit", 1e-9),
     ("Y_om", 1e6), ("theta_dot_max", 1e-300), ("theta_dot_max", 90.0)],
)  # fmt: skip
def test_absurd_but_finite_values_are_rejected_naming_the_value(field, value):
    """Issue 9 #7: 1e300 rad/s or a 1e-300 m link used to be accepted (odometry 5.6e298 m)."""
    g = RoverGeometry.preset("curiosity")
    with pytest.raises(ValueError, match=field) as e:
        g.with_(**{field: value})
    assert "\n" not in str(e.value)


def test_bounds_cover_every_numeric_field_and_admit_all_presets():
    from dataclasses import fields

    from trctl.core.geometry import BOUNDS

    numeric = {f.name for f in fields(RoverGeometry)} - {"steerable", "reversed", "name"}
    assert set(BOUNDS) == numeric
    for name in PRESETS:
        g = RoverGeometry.preset(name)
        for k, (lo, hi, _) in BOUNDS.items():
            assert lo <= getattr(g, k) <= hi, (name, k)
    assert RoverGeometry.preset("osr").R_w == 0.075 and RoverGeometry.preset("curiosity").R_w == 0.25


def test_bounds_are_stated_in_the_user_guide():
    from trctl.core.geometry import BOUNDS

    guide = (Path(__file__).parents[1] / "docs" / "user-guide.md").read_text()
    section = guide[guide.index("*Plausibility bounds*") :][:2000]
    for k in BOUNDS:
        assert re.search(rf"\b{k}\b", section.replace("kappa1` … `kappa4", "kappa1 kappa2 kappa3 kappa4")), k


def test_a_400_digit_integer_is_a_one_line_error_naming_the_field(tmp_path):
    """Issue 9 #6: ``OverflowError: int too large to convert to float`` used to escape."""
    import tomli_w

    d = RoverGeometry.preset("curiosity").to_dict()
    d["l_fd"] = 10**400
    f = tmp_path / "g.toml"
    f.write_text(tomli_w.dumps(d))
    with pytest.raises(ValueError, match="l_fd") as e:
        RoverGeometry.load(f)
    assert str(f) in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(ValueError, match="l_fd"):
        RoverGeometry.from_dict(d)


@pytest.mark.parametrize(
    "data",
    [
        b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR",
        bytes(range(256)),
        b"l_fd = 1.0\x00\n",
        "R_w = 0.25 # \xe9".encode("latin-1"),
    ],
)
def test_binary_or_non_utf8_geometry_file_error_names_the_file(tmp_path, data):
    """Issue 9 #11: a binary geometry file's error named no file."""
    f = tmp_path / "rover.toml"
    f.write_bytes(data)
    with pytest.raises(ValueError) as e:
        RoverGeometry.load(f)
    msg = str(e.value)
    assert msg.startswith(str(f)) and "not a text geometry file" in msg and "\n" not in msg


def test_a_utf8_bom_and_a_folder(tmp_path):
    g = RoverGeometry.preset("osr")
    f = tmp_path / "osr.toml"
    g.save(f)
    f.write_bytes(b"\xef\xbb\xbf" + f.read_bytes())
    assert RoverGeometry.load(f) == g
    with pytest.raises(ValueError, match="is a folder"):
        RoverGeometry.load(tmp_path)
