"""trctl simulate writes the sensor log it fed the controller; replaying it reproduces the commands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from trctl.analysis.replay import OPTIONAL_COLUMNS, SENSOR_COLUMNS
from trctl.cli import main
from trctl.io.logs import read_table


def test_simulate_sensor_log_replays_to_the_same_commands(tmp_path: Path):
    out = tmp_path / "run.parquet"
    r = CliRunner().invoke(
        main, ["simulate", "--scenario", "dome-shallow-arc", "--length-scale", "0.1", "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    side = json.loads((tmp_path / "run.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert side["scenario"] == "dome-shallow-arc" and side["steps"]
    md = read_table(out).metadata  # strings once, other values as strict JSON
    assert md["scenario"] == "dome-shallow-arc" and json.loads(md["trctl"]) is True
    sens = tmp_path / "run.sensors.parquet"
    t = read_table(sens)
    assert list(t.columns)[: len(SENSOR_COLUMNS)] == list(SENSOR_COLUMNS)
    assert set(OPTIONAL_COLUMNS) <= set(t.columns) and t.topic == "sensors" and "params" in t.metadata
    run = read_table(out).columns
    assert t.n_rows == len(run["time"]) > 20
    # gyro rates are the plant's (not differentiated attitude); steps carry length and heading change
    assert np.abs(t.columns["omega_z"]).max() > 0 and (t.columns["step_id"] >= 0).any()
    rep = tmp_path / "rep.csv"
    r = CliRunner().invoke(main, ["replay", str(sens), "--out", str(rep)])
    assert r.exit_code == 0, r.output
    assert "parameters from the log's metadata" in r.output
    again = read_table(rep).columns
    assert again["f_trctl_active"].any()
    for k in again:
        np.testing.assert_array_equal(again[k], run[k], err_msg=k)
