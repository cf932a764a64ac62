"""Bad input never gives NaN out: finite planar fallback with the affected wheels flagged (issue 2)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from trctl import DriveCommand, RoverGeometry, RoverState, contact_angles, planar_rates, wheel_rates

FIELDS = {"omega": 3, "beta": 0, "beta_dot": 0, "rho": 2, "rho_dot": 2, "psi": 6}
# which wheels each field's entry feeds (LF, RF, LM, RM, LR, RR); None = all
AFFECTS = {
    "omega": None,
    "beta": None,
    "beta_dot": None,
    "rho": {0: [2, 4], 1: [3, 5]},
    "rho_dot": {0: [2, 4], 1: [3, 5]},
    "psi": {i: [i] for i in range(6)},
}


def base_state(n: int) -> dict:
    rng = np.random.default_rng(1)
    return dict(
        omega=rng.normal(0, 0.005, (n, 3)),
        beta=rng.uniform(-0.1, 0.1, n),
        beta_dot=rng.normal(0, 0.005, n),
        rho=rng.uniform(-0.1, 0.1, (n, 2)),
        rho_dot=rng.normal(0, 0.005, (n, 2)),
        psi=np.zeros((n, 6)),
    )


@given(
    st.sampled_from(sorted(FIELDS)),
    st.integers(0, 5),
    st.sampled_from([math.nan, math.inf, -math.inf]),
    st.sampled_from([math.inf, 4.0, -6.0]),
    st.sampled_from(["curiosity", "osr"]),
)
def test_non_finite_input_gives_finite_planar_fallback_with_wheels_flagged(field, col, bad, radius, preset):
    g = RoverGeometry.preset(preset)
    cmd = DriveCommand(radius, 1)
    p = planar_rates(g, cmd)
    n = 8
    d = base_state(n)
    d["psi"][:] = p.psi
    width = FIELDS[field]
    if width == 0:
        d[field][3] = bad
    else:
        d[field][3, col % width] = bad
    s = RoverState(**d)
    ca = contact_angles(g, s, cmd)
    w = wheel_rates(g, s, ca.eta, cmd)
    assert np.isfinite(ca.eta).all() and np.isfinite(w.theta_dot).all()
    assert (np.abs(w.theta_dot) <= g.theta_dot_max).all()
    assert w.fallback[3] and not np.delete(w.fallback, 3).any()
    np.testing.assert_array_equal(w.theta_dot[3], p.theta_dot)
    if not g.reversed:
        aff = AFFECTS[field]
        expect = np.ones(6, bool) if aff is None else np.isin(np.arange(6), aff[col % width])
        np.testing.assert_array_equal(w.failed[3], expect)
        np.testing.assert_array_equal(ca.failed[3], expect)
    else:
        assert w.failed[3].any() and ca.failed[3].any()
    assert not np.delete(w.failed, 3, axis=0).any()


def test_out_of_range_angles_are_rejected_like_non_finite():
    g = RoverGeometry.preset("curiosity")
    cmd = DriveCommand(math.inf, 1)
    for kw in (dict(beta=1.2), dict(rho=[0.0, -1.0]), dict(psi=[0, 0, 0, 0, 0, 1.6])):
        s = RoverState(**kw)
        ca = contact_angles(g, s, cmd)
        w = wheel_rates(g, s, ca.eta, cmd)
        assert w.fallback and ca.failed.any()  # one sample in, one out: (6,), no sample axis
        np.testing.assert_array_equal(w.theta_dot, g.theta_dot_max)


def test_bad_contact_angle_input_is_flagged_and_replaced_by_flat_ground():
    g = RoverGeometry.preset("curiosity")
    cmd = DriveCommand(math.inf, 1)
    eta = np.array([[np.nan, 0, 0, 0, 0, 0]])
    w = wheel_rates(g, RoverState(), eta, cmd)
    np.testing.assert_array_equal(w.failed[0], [True, False, False, False, False, False])
    assert not w.fallback[0]
    np.testing.assert_allclose(w.theta_dot[0], g.theta_dot_max)


def test_stopped_rover_flags_contact_angle_and_holds_fallback():
    """A wheel whose wheel-frame speed is ~0 has no direction: flagged, the caller's value held."""
    g = RoverGeometry.preset("curiosity")
    cmd = DriveCommand(math.inf, 1)
    # backward body motion cancelling the flat-ground forward speed at LF: spin about z
    s = RoverState()
    ca = contact_angles(g, s, cmd, fallback=0.1, min_speed=g.R_w * g.theta_dot_max * 2)
    assert ca.failed.all()
    np.testing.assert_array_equal(ca.eta, 0.1)


def test_inconsistent_sample_counts_raise():
    with pytest.raises(ValueError, match="inconsistent sample counts"):
        RoverState(beta=np.zeros(3), rho=np.zeros((4, 2)))
    with pytest.raises(ValueError, match="psi"):
        RoverState(psi=np.zeros(5))
    with pytest.raises(ValueError, match="direction"):
        DriveCommand(math.inf, 0)
    with pytest.raises(ValueError, match="radius"):
        DriveCommand(math.nan, 1)


def test_rates_beyond_rate_limit_are_rejected_not_turned_into_commands():
    """A finite but absurd rate (a glitching gyro: 1e308 rad/s) must not drive the wheels."""
    g = RoverGeometry.preset("curiosity")
    cmd = DriveCommand(5.0, 1)
    p = planar_rates(g, cmd)
    for kw, wheels in (
        (dict(omega=[0.0, 0.0, 1e308]), slice(None)),
        (dict(omega=[0.0, 1e308, 0.0]), slice(None)),
        (dict(beta_dot=3.0), slice(None)),
        (dict(rho_dot=[0.0, -2.5]), [3, 5]),
    ):
        s = RoverState(psi=p.psi, **kw)
        ca = contact_angles(g, s, cmd)
        w = wheel_rates(g, s, ca.eta, cmd)
        assert w.fallback and w.failed[wheels].all() and ca.failed[wheels].all()
        np.testing.assert_array_equal(w.theta_dot, p.theta_dot)
    ok = RoverState(psi=p.psi, omega=[0.0, 0.9 * g.rate_limit, 0.0])
    assert not wheel_rates(g, ok, contact_angles(g, ok, cmd).eta, cmd).fallback


# ---------------------------------------------------------------------------------------- config files
def _loaders():
    from trctl import terrain as T
    from trctl.control.params import ControllerParams

    return {
        "geometry": (RoverGeometry.load, "l_fd = 1.0\nR_w = {big}\n", "R_w"),
        "parameter": (ControllerParams.load, "[controller]\nmax_dt = {big}\n", "controller.max_dt"),
        "terrain": (T.load, 'kind = "flat"\nheight = {big}\n', "height"),
    }


@pytest.mark.parametrize("what", ["geometry", "parameter", "terrain"])
def test_every_toml_loader_has_the_one_error_policy(tmp_path, what):
    """Issue 9 #6 and #11, issue 8: one loader for geometry, parameter and terrain TOML; a 400-digit
    integer, a binary file, a non-UTF-8 file, bad TOML and a missing file are each one line naming
    the file (and the key where there is one)."""
    load, template, key = _loaders()[what]
    f = tmp_path / "x.toml"
    cases = {
        "big": (template.format(big="9" * 400).encode(), [key, "400-digit"]),
        "binary": (bytes(range(256)) * 4, [f"not a text {what} file"]),
        "latin1": ("# caf\xe9\n".encode("latin-1"), [f"not a text {what} file"]),
        "nul": (b"a = 1\x00\n", [f"not a text {what} file"]),
        "toml": (b"a = 1\nb = = 2\n", ["not valid TOML", "line 2"]),
    }
    for name, (data, needles) in cases.items():
        f.write_bytes(data)
        with pytest.raises(ValueError) as e:
            load(f)
        msg = str(e.value)
        assert msg.startswith(str(f)) and "\n" not in msg, (name, msg)
        for n in needles:
            assert n in msg, (name, msg)
    with pytest.raises(ValueError, match=f"no such {what} file"):
        load(tmp_path / "absent.toml")


def test_params_file_with_a_bom_loads(tmp_path):
    from trctl.control.params import ControllerParams

    f = tmp_path / "p.toml"
    f.write_bytes(b"\xef\xbb\xbf[controller]\nmax_dt = 2.0\n")
    assert ControllerParams.load(f).max_dt == 2.0


def test_terrain_json_is_strict(tmp_path):
    from trctl import terrain as T

    f = tmp_path / "t.json"
    for text in ('{"kind": "flat", "height": NaN}', '{"kind": "flat", "height": 1e400}', "[1, 2]"):
        f.write_text(text)
        with pytest.raises(ValueError) as e:
            T.load(f)
        assert str(e.value).startswith(str(f)) and "\n" not in str(e.value)
