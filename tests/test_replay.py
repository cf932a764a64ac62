"""trctl replay: round trip through CSV, Parquet and MCAP sensor logs, --json, and clean failures on
truncated or malformed input (one error line, non-zero exit, no output file)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from trctl import RoverGeometry
from trctl.analysis.replay import SENSOR_COLUMNS, replay, synthetic_sensor_log
from trctl.cli import main
from trctl.control.controller import Controller, ControllerSample, DriveStep
from trctl.io.logs import read_table, write_table

CUR = RoverGeometry.preset("curiosity")
FORMATS = [".csv", ".parquet", ".mcap"]


@pytest.fixture(scope="module")
def log() -> dict:
    return synthetic_sensor_log(CUR, n=240, seed=4)


def assert_tables_equal(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for k in a:
        assert a[k].dtype == b[k].dtype, k
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)  # NaN == NaN here


def test_replay_equals_a_direct_controller_loop(log):
    res = replay(log, CUR)
    c = Controller(CUR)
    n = len(log["time"])
    sfx = ("lf", "rf", "lm", "rm", "lr", "rr")
    recs = []
    for i in range(n):
        step = DriveStep(log["step_length"][i], log["step_delta_heading"][i], int(log["step_id"][i]))
        o = c.step(ControllerSample(
            time=log["time"][i], omega=[log[f"omega_{a}"][i] for a in "xyz"], roll=log["roll"][i],
            pitch=log["pitch"][i], yaw=log["yaw"][i], beta=log["differential"][i],
            rho=(log["bogie_l"][i], log["bogie_r"][i]), steer=[log[f"steer_{s}"][i] for s in sfx],
            current=[log[f"current_{s}"][i] for s in sfx], step=step))  # fmt: skip
        recs.append(o.telemetry)
    for k in res.columns:
        np.testing.assert_array_equal(res.columns[k], np.array([r[k] for r in recs]), err_msg=k)
    assert res.internal_errors == 0 and res.columns["f_trctl_algorithm"].min() == 0


@pytest.mark.parametrize("ext_in", FORMATS)
@pytest.mark.parametrize("ext_out", [".parquet", ".mcap"])
def test_cli_round_trip_through_every_format(tmp_path: Path, log, ext_in, ext_out):
    src = write_table(tmp_path / f"sensors{ext_in}", log, topic="sensors")
    out = tmp_path / f"telemetry{ext_out}"
    r = CliRunner().invoke(main, ["replay", str(src), "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.output)
    assert s["samples"] == len(log["time"]) and s["output"] == str(out)
    back = read_table(out)
    assert back.topic == "telemetry" and back.metadata["rover"] == "curiosity"
    assert_tables_equal(back.columns, replay(log, CUR).columns)
    assert s["mean_speed_ratio"] == pytest.approx(float(np.mean(back.columns["f_trctl_speed_ratio"][
        back.columns["f_trctl_active"]])), abs=0.05)  # fmt: skip


@pytest.mark.parametrize("ext", FORMATS)
def test_truncated_input_gives_one_error_line_nonzero_exit_and_no_output(tmp_path: Path, log, ext):
    src = write_table(tmp_path / f"sensors{ext}", log, topic="sensors")
    data = src.read_bytes()
    src.write_bytes(data[: len(data) // 2])
    out = tmp_path / "t.parquet"
    r = CliRunner().invoke(main, ["replay", str(src), "--out", str(out)])
    assert r.exit_code != 0 and not out.exists()
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error:") and str(src) in lines[0]


def test_malformed_input_missing_column_bad_params_and_garbage(tmp_path: Path, log):
    out = tmp_path / "t.parquet"
    runner = CliRunner()
    cols = {k: v for k, v in log.items() if k != "bogie_r"}
    src = write_table(tmp_path / "s.parquet", cols)
    r = runner.invoke(main, ["replay", str(src), "--out", str(out)])
    assert r.exit_code != 0 and "bogie_r" in r.output and not out.exists()
    assert len(r.output.strip().splitlines()) == 1
    garbage = tmp_path / "g.csv"
    garbage.write_text("this is not,a sensor log\n1,2\n")
    r = runner.invoke(main, ["replay", str(garbage), "--out", str(out)])
    assert r.exit_code != 0 and not out.exists() and len(r.output.strip().splitlines()) == 1
    empty = write_table(tmp_path / "e.parquet", {k: v[:0] for k, v in log.items()})
    r = runner.invoke(main, ["replay", str(empty), "--out", str(out)])
    assert r.exit_code != 0 and "no rows" in r.output and not out.exists()
    good = write_table(tmp_path / "ok.parquet", log)
    bad_params = tmp_path / "p.toml"
    bad_params.write_text("[controller]\nicr_middle_threshold = -1.0\n")
    r = runner.invoke(main, ["replay", str(good), "--out", str(out), "--params", str(bad_params)])
    assert r.exit_code != 0 and "icr_middle_threshold" in r.output and not out.exists()
    assert len(r.output.strip().splitlines()) == 1


def test_bad_rows_and_undrivable_primitives_are_flagged_not_fatal(tmp_path: Path, log):
    cols = {k: v.copy() for k, v in log.items()}
    cols["bogie_l"][10:20] = np.nan
    cols["time"][30] = cols["time"][29]
    cols["step_length"][200:] = 0.0
    cols["step_delta_heading"][200:] = 0.0  # nothing to drive: rejected, flagged
    cols["step_id"][200:] = 7
    res = replay(cols, CUR)
    c = res.columns
    assert res.internal_errors == 0
    assert c["f_input_fault"][10:20].all() and c["f_input_fault"][30] and c["f_input_fault"][200:].all()
    assert (c["f_trctl_algorithm"][10:20] == 1).all()
    assert not np.any([c[f"f_theta_dot_cmd_{s}"][200:] for s in ("lf", "rf", "lm", "rm", "lr", "rr")])
    assert math.isfinite(c["odometry"][-1])


def test_sensor_columns_are_documented_in_the_user_guide():
    guide = (Path(__file__).parents[1] / "docs" / "user-guide.md").read_text()
    for name in ("step_id", "step_length", "step_delta_heading", "differential_rate", "current_*"):
        assert name in guide
    assert set(SENSOR_COLUMNS) >= {"time", "omega_x", "bogie_l", "steer_lf", "current_rr"}
