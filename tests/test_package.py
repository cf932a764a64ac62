"""The package as shipped: licence, version in one place, CLI help, strict JSON."""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import trctl
from trctl.cli import main
from trctl.io.strict_json import dumps, jsonable

ROOT = Path(__file__).resolve().parents[1]


def test_license_matches_pyproject():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert meta["license"]["text"] == "Apache-2.0"
    text = (ROOT / "LICENSE").read_text()
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    assert (ROOT / "CHANGELOG.md").read_text().startswith("# Changelog")


def test_version_in_one_place():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert trctl.__version__ == meta["version"]
    src = ROOT / "src" / "trctl"
    hits = [p for p in src.rglob("*.py") if re.search(r"""__version__\s*=\s*["']\d+\.\d+""", p.read_text())]
    assert hits == [], hits
    # io sits below the package root: it must not import it (trctl/__init__ imports the controller)
    assert "from .. import" not in (src / "io" / "logs.py").read_text()


def test_help_one_liners_are_whole_sentences():
    out = CliRunner().invoke(main, ["--help"]).output
    lines = out.split("Commands:")[1].strip().splitlines()
    assert len(lines) >= 7
    for line in lines:
        verb, text = line.split(None, 1)
        assert text.endswith(".") and not text.endswith("..."), line
        assert not re.search(r"\b(Fig|Sec|Eq)\.$", text), line


def test_scenarios_lists_every_scenario():
    from trctl.sim.scenarios import SCENARIOS

    r = CliRunner().invoke(main, ["scenarios"])
    assert r.exit_code == 0
    lines = r.output.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == list(SCENARIOS)
    rows = json.loads(CliRunner().invoke(main, ["scenarios", "--json"]).output)
    assert rows[0]["name"] == "flat-straight" and isinstance(rows[0]["group"], int)


def test_strict_json():
    obj = {"a": math.inf, "b": [np.nan, np.float64(1.5), np.int64(3)], "c": np.array([1.0, -np.inf]),
           "d": (True, np.bool_(False)), "e": "x"}  # fmt: skip
    s = dumps(obj)
    assert json.loads(s, parse_constant=lambda c: pytest.fail(c)) == {
        "a": None, "b": [None, 1.5, 3], "c": [1.0, None], "d": [True, False], "e": "x"
    }  # fmt: skip
    with pytest.raises(TypeError):
        jsonable(object())


def test_info_json_typed_metadata(tmp_path):
    from trctl.io.logs import write_table
    from trctl.io.telemetry import empty_columns

    cols = empty_columns(3)
    cols["time"] = np.arange(3) * 0.125
    p = tmp_path / "t.parquet"
    md = {"scenario": "dome-straight", "trctl": "true", "run": "2", "quoted": '"once"', "path": "a b.csv",
          "nan": "NaN"}  # fmt: skip
    write_table(p, cols, metadata=md)
    r = CliRunner().invoke(main, ["info", str(p), "--json"])
    assert r.exit_code == 0, r.output
    got = json.loads(r.output, parse_constant=lambda c: pytest.fail(c))["metadata"]
    assert got == {"scenario": "dome-straight", "trctl": True, "run": 2, "quoted": "once", "path": "a b.csv",
                   "nan": "NaN"}  # fmt: skip


@pytest.mark.parametrize("rover", ["curiosity", "osr"])
def test_one_sample_in_one_sample_out(rover):
    """The README example: a state without a sample axis gives (6,) and scalars, a batch of one (1, 6)."""
    g = trctl.RoverGeometry.preset(rover)
    cmd = trctl.DriveCommand(radius=math.inf, direction=1)
    one = trctl.RoverState(omega=[0.0, 0.01, 0.0], beta=0.05, beta_dot=0.01)
    batch = trctl.RoverState(omega=[[0.0, 0.01, 0.0]], beta=[0.05], beta_dot=[0.01])
    assert one.scalar and not batch.scalar and not one.take(slice(None)).scalar
    ca1, caN = trctl.contact_angles(g, one, cmd), trctl.contact_angles(g, batch, cmd)
    assert ca1.eta.shape == ca1.failed.shape == (6,) and caN.eta.shape == (1, 6)
    w1, wN = trctl.wheel_rates(g, one, ca1.eta, cmd), trctl.wheel_rates(g, batch, caN.eta, cmd)
    assert w1.theta_dot.shape == (6,) and np.shape(w1.xdot) == () and np.shape(w1.limiting_wheel) == ()
    assert wN.theta_dot.shape == (1, 6) and wN.xdot.shape == (1,)
    np.testing.assert_array_equal(w1.theta_dot, wN.theta_dot[0])
    v1 = trctl.contact_angles_for_velocity(g, one, np.array([0.04, 0.0, 0.0]))
    r1 = trctl.wheel_rates_for_velocity(g, one, v1.eta, np.array([0.04, 0.0, 0.0]))
    assert v1.eta.shape == r1.theta_dot.shape == (6,)
