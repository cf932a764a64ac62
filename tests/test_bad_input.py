"""Bad input never gives NaN out: finite planar fallback with the affected wheels flagged (issue 2)."""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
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


# ---------------------------------------------------------------------------------------- fuzzing
FUZZ_N = 4096  # samples per example; 250 examples: 1,024,000 fuzzed sensor states
_BAD_VALUES = np.array([np.nan, np.inf, -np.inf, 1e308, -1e308, 1e-300, -1e-300, 3.0, -7.5, 1e6])


def _fuzzed_state(rng: np.random.Generator, g: RoverGeometry, psi0: np.ndarray, p_bad: float) -> dict:
    n = FUZZ_N
    d = dict(
        omega=rng.normal(0, 0.05, (n, 3)) * rng.choice([0.1, 1.0, 20.0], (n, 1)),
        beta=rng.uniform(-1, 1, n) * g.beta_limit * rng.choice([0.5, 1.2], n),
        beta_dot=rng.normal(0, 0.05, n) * rng.choice([0.1, 1.0, 50.0], n),
        rho=rng.uniform(-1, 1, (n, 2)) * g.rho_limit * rng.choice([0.5, 1.1], (n, 1)),
        rho_dot=rng.normal(0, 0.05, (n, 2)) * rng.choice([0.1, 1.0, 50.0], (n, 1)),
        psi=psi0 + rng.normal(0, 0.02, (n, 6)) * rng.choice([0.0, 1.0, 100.0], (n, 1)),
    )
    for a in d.values():
        flat = a.reshape(-1)
        hit = rng.random(flat.size) < p_bad
        flat[hit] = rng.choice(_BAD_VALUES, int(hit.sum()))
    return d


def _implausible(g: RoverGeometry, d: dict) -> np.ndarray:
    """Samples with an input that no wheel can use (written from the user guide's table, independently
    of ``trctl.contact.input_valid``): non-finite, an angle beyond its limit, a rate beyond the rover's
    rate limit."""
    with np.errstate(invalid="ignore"):
        r = g.rate_limit
        bad = ~(np.abs(d["omega"]) <= r).all(axis=1) | ~(np.abs(d["beta_dot"]) <= r)
        bad |= ~(np.abs(d["beta"]) <= g.beta_limit)
        bad |= ~(np.abs(d["rho"]) <= g.rho_limit).all(axis=1) | ~(np.abs(d["rho_dot"]) <= r).all(axis=1)
        bad |= ~(np.abs(d["psi"]) < math.pi / 2).all(axis=1)
    return bad


@settings(max_examples=250, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    preset=st.sampled_from(["curiosity", "osr", "perseverance"]),
    radius=st.one_of(st.just(math.inf), st.just(0.0), st.floats(0.05, 200.0), st.floats(-200.0, -0.05)),
    direction=st.sampled_from([1, -1]),
    p_bad=st.sampled_from([0.0, 0.001, 0.02, 0.3]),
)
def test_fuzzed_sensor_states_give_finite_capped_rates_and_flag_bad_input(seed, preset, radius, direction,
                                                                          p_bad):  # fmt: skip
    """Deliver 4 of issue 9: over a million fuzzed states through the batch core (``contact_angles`` +
    ``wheel_rates``), every output finite and within the cap, and every sample with an unusable input
    flagged (planar fallback, the planar rates)."""
    g = RoverGeometry.preset(preset)
    cmd = DriveCommand(radius, direction)
    try:
        p = planar_rates(g, cmd)
    except ValueError:  # an ICR on a wheel centre: not a drivable command, rejected up front
        return
    rng = np.random.default_rng(seed)
    d = _fuzzed_state(rng, g, np.asarray(p.psi, dtype=float), p_bad)
    s = RoverState(**d)
    ca = contact_angles(g, s, cmd)
    w = wheel_rates(g, s, ca.eta, cmd)
    assert np.isfinite(ca.eta).all() and np.isfinite(w.theta_dot).all()
    assert (np.abs(w.theta_dot) <= g.theta_dot_max * (1 + 1e-12)).all()
    for k in ("xdot", "zdot", "omega_z"):
        v = getattr(w, k, None)
        if v is not None:
            assert np.isfinite(v).all(), k
    bad = _implausible(g, d)
    assert w.fallback[bad].all() and (ca.failed[bad].any(axis=1) | w.failed[bad].any(axis=1)).all()
    np.testing.assert_array_equal(
        w.theta_dot[w.fallback], np.broadcast_to(p.theta_dot, w.theta_dot[w.fallback].shape)
    )
    if p_bad == 0.3:
        assert bad.mean() > 0.5  # the fuzz reaches the bad-input paths


# ---------------------------------------------------------------------------------------- reader fuzz
def _seed_files(tmp: Path) -> dict[str, Path]:
    """One valid file per reader."""
    import tomli_w

    from trctl import terrain as T
    from trctl.control.params import ControllerParams
    from trctl.io.logs import write_table

    rng = np.random.default_rng(0)
    cols = {
        "time": np.arange(40) / 8.0,
        "x": rng.normal(size=40),
        "k": np.arange(40),
        "f": rng.random(40) < 0.5,
    }
    out = {
        ext: write_table(tmp / f"seed{ext}", cols, metadata={"rover": "osr"})
        for ext in (".csv", ".parquet", ".mcap")
    }
    out["plain.csv"] = tmp / "plain.csv"
    out["plain.csv"].write_text("time,beta,ok\n0.0,0.1,true\n0.125,,false\n")
    out["geometry"] = tmp / "geometry.toml"
    RoverGeometry.preset("curiosity").save(out["geometry"])
    out["params"] = tmp / "params.toml"
    out["params"].write_text(tomli_w.dumps(ControllerParams().to_dict()))
    out["terrain.toml"] = tmp / "terrain.toml"
    out["terrain.toml"].write_text('[terrain]\nmake = "dome"\ngeometry = "curiosity"\n')
    terrain = T.make("bump", geom=RoverGeometry.preset("curiosity"))
    out["terrain.json"] = terrain.save(tmp / "terrain.json")
    return out


def _reader(kind: str):
    from trctl import terrain as T
    from trctl.control.params import ControllerParams
    from trctl.io.logs import read_table

    return {"geometry": RoverGeometry.load, "params": ControllerParams.load, "terrain.toml": T.load,
            "terrain.json": T.load}.get(kind, read_table)  # fmt: skip


@st.composite
def _mutation(draw, size: int):
    kind = draw(st.sampled_from(["truncate", "flip", "insert", "splice", "garbage"]))
    if kind == "truncate":
        return kind, draw(st.integers(0, max(size - 1, 0))), b""
    if kind == "garbage":
        return kind, 0, draw(st.binary(min_size=0, max_size=300))
    pos = draw(st.integers(0, max(size - 1, 0)))
    return kind, pos, draw(st.binary(min_size=1, max_size=16))


def _mutate(data: bytes, m) -> bytes:
    kind, pos, blob = m
    if kind == "truncate":
        return data[:pos]
    if kind == "garbage":
        return blob
    if kind == "flip":
        return data[:pos] + bytes(b ^ 0xFF for b in blob[: len(data) - pos]) + data[pos + len(blob) :]
    if kind == "insert":
        return data[:pos] + blob + data[pos:]
    return data[:pos] + blob + data[pos + len(blob) :]


_KINDS = [".csv", "plain.csv", ".parquet", ".mcap", "geometry", "params", "terrain.toml", "terrain.json"]


@pytest.mark.parametrize("kind", _KINDS)
def test_fuzzed_files_give_a_result_or_a_one_line_error_never_another_exception(tmp_path, kind):
    """Deliver 4 of issue 9: a bounded fuzz of every file reader (CSV, Parquet, MCAP, geometry TOML,
    params TOML, terrain TOML/JSON): truncated, flipped, inserted, spliced and random bytes give either
    a result or ``LogError``/``ValueError`` with one line naming the file."""
    from hypothesis import HealthCheck

    seeds = _seed_files(tmp_path)
    src = seeds[kind]
    data = src.read_bytes()
    read = _reader(kind)
    target = tmp_path / (
        "fuzz" + ("".join(src.suffixes) if kind not in ("terrain.toml", "terrain.json") else src.suffix)
    )

    @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.lists(_mutation(len(data)), min_size=1, max_size=3))
    def fuzz(ms):
        b = data
        for m in ms:
            b = _mutate(b, m)
        target.write_bytes(b)
        try:
            read(target)
        except ValueError as e:  # LogError is a ValueError
            msg = str(e)
            assert "\n" not in msg and msg.startswith(str(target)), msg

    fuzz()


_json_values = st.recursive(
    st.one_of(
        st.booleans(), st.integers(-(10**400), 10**400), st.floats(allow_nan=False), st.text(max_size=8)
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)


@pytest.mark.parametrize("kind", ["geometry", "params", "terrain.toml", "terrain.json"])
def test_fuzzed_config_values_give_a_result_or_a_one_line_error(tmp_path, kind):
    """Structured fuzz of the configuration readers: any key of a valid file given any TOML/JSON value
    (wrong types, nested tables, 400-digit integers), or a key added, is a result or one line."""
    import json

    import tomli_w
    from hypothesis import HealthCheck

    seeds = _seed_files(tmp_path)
    read = _reader(kind)
    base = tomllib_or_json(seeds[kind])
    inner = base.get("terrain", base) if kind.startswith("terrain") else base
    tables = [inner] + [v for v in inner.values() if isinstance(v, dict)]
    target = tmp_path / ("fz.json" if kind == "terrain.json" else "fz.toml")

    @settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.data())
    def fuzz(data):
        doc = json.loads(json.dumps(base))  # a deep copy
        t = doc.get("terrain", doc) if kind.startswith("terrain") else doc
        table = data.draw(st.sampled_from([t] + [v for v in t.values() if isinstance(v, dict)]))
        key = data.draw(st.sampled_from(sorted(table) + ["extra_key"]))
        table[key] = data.draw(_json_values)
        try:
            text = json.dumps(doc) if kind == "terrain.json" else tomli_w.dumps(doc)
        except (TypeError, ValueError):
            return
        target.write_text(text)
        try:
            read(target)
        except ValueError as e:
            msg = str(e)
            assert "\n" not in msg and msg.startswith(str(target)), msg

    assert tables
    fuzz()


def tomllib_or_json(p: Path) -> dict:
    import json
    import tomllib

    return json.loads(p.read_text()) if p.suffix == ".json" else tomllib.loads(p.read_text())
