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


def test_replay_streams_blocks_and_records_that_add_up_to_its_columns():
    log = synthetic_sensor_log(CUR, n=700, seed=5)  # more rows than one block
    blocks, recs = [], []
    res = replay(log, CUR, sink=recs.append, block_sink=blocks.append)
    assert len(blocks) >= 3 and all(0 < len(b["time"]) <= 256 for b in blocks)
    assert sum(len(b["time"]) for b in blocks) == len(recs) == 700
    for k, col in res.columns.items():
        np.testing.assert_array_equal(np.concatenate([b[k] for b in blocks]), col, err_msg=k)
        np.testing.assert_array_equal(np.array([r[k] for r in recs]), col, err_msg=k)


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


# ---------------------------------------------------------------------------------------- hostile outputs
@pytest.mark.parametrize("how", ["same", "symlink", "hardlink", "dotted"])
def test_out_equal_to_the_input_is_refused_and_the_input_kept(tmp_path: Path, log, how):
    """Issue 9 #2: ``trctl replay same.parquet --out same.parquet`` replaced the sensor log."""
    import os

    src = write_table(tmp_path / "same.parquet", log, topic="sensors")
    before = src.read_bytes()
    out = {"same": src, "symlink": tmp_path / "link.parquet", "hardlink": tmp_path / "hard.parquet",
           "dotted": tmp_path / "." / "sub" / ".." / "same.parquet"}[how]  # fmt: skip
    (tmp_path / "sub").mkdir()
    if how == "symlink":
        os.symlink(src, out)
    elif how == "hardlink":
        os.link(src, out)
    r = CliRunner().invoke(main, ["replay", str(src), "--out", str(out)])
    assert r.exit_code == 1 and "same file as the input" in r.output
    assert len(r.output.strip().splitlines()) == 1 and r.output.startswith("Error:")
    assert src.read_bytes() == before and read_table(src).topic == "sensors"


def test_out_equal_to_the_params_or_geometry_file_or_in_a_missing_folder_is_refused(tmp_path: Path, log):
    src = write_table(tmp_path / "s.parquet", log)
    params = tmp_path / "p.mcap"
    params.write_text("[controller]\n")
    geo = tmp_path / "g.csv"
    CUR.save(geo)
    runner = CliRunner()
    for args in (["--params", str(params), "--out", str(params)], ["--geometry", str(geo), "--out", str(geo)],
                 ["--out", str(tmp_path / "absent" / "t.parquet")], ["--out", str(tmp_path / "t.txt")],
                 ["--out", str(tmp_path)]):  # fmt: skip
        r = runner.invoke(main, ["replay", str(src), *args])
        assert r.exit_code in (1, 2) and isinstance(r.exception, SystemExit), (args, r.output)
        errors = [ln for ln in r.output.splitlines() if ln.startswith("Error")]
        assert len(errors) == 1, (args, r.output)
    assert params.read_text() == "[controller]\n" and RoverGeometry.load(geo) == CUR
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.csv", "p.mcap", "s.parquet"]


def test_a_step_id_beyond_int64_rejects_only_its_rows(log):
    """Issue 9 #11: ``step_id = 1e300`` rejected the whole replay (``object`` dtype)."""
    cols = {k: v.copy() for k, v in log.items()}
    cols["step_id"] = cols["step_id"].astype(np.float64)
    bad = slice(100, 110)
    cols["step_id"][bad] = 1e300
    res = replay(cols, CUR)
    c = res.columns
    assert res.internal_errors == 0 and c["step_id"].dtype == np.int64
    assert c["f_input_fault"][bad].all() and (c["step_id"][bad] == -1).all()
    ok = np.ones(len(cols["time"]), bool)
    ok[bad] = False
    clean = replay(log, CUR).columns
    assert (c["step_id"][:100] == clean["step_id"][:100]).all()
    assert not c["f_input_fault"][:100].any() and np.isfinite(c["odometry"]).all()
    for k in ("f_theta_dot_cmd_lf", "f_theta_dot_cmd_rr"):
        assert (c[k][bad] == 0).all() and np.isfinite(c[k]).all()


def test_replay_streams_and_leaves_no_journal(tmp_path: Path, log):
    from trctl.io.logs import journal_path

    src = write_table(tmp_path / "s.csv", log)
    for ext in (".parquet", ".mcap", ".csv"):
        out = tmp_path / f"t{ext}"
        r = CliRunner().invoke(main, ["replay", str(src), "--out", str(out)])
        assert r.exit_code == 0, r.output
        assert out.exists() and not journal_path(out).exists()
        assert read_table(out).n_rows == len(log["time"])
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_replay_killed_at_random_moments_leaves_a_journal_trctl_info_reads(tmp_path: Path):
    """Deliver 2 through the CLI: SIGKILL ``trctl replay`` at random moments; afterwards either the
    output is complete (the kill came after the end) or its journal reads back with ``trctl info`` as
    an exact prefix of the uninterrupted run's telemetry, and the input is untouched."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from trctl.io.logs import journal_path

    big = synthetic_sensor_log(CUR, n=40_000, seed=1)
    src = write_table(tmp_path / "big.parquet", big)
    ref = replay({k: v[:2000] for k, v in big.items()}, CUR).columns
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).parents[1] / "src") + os.pathsep + env.get("PYTHONPATH", "")
    rng = np.random.default_rng(3)
    cmd = [sys.executable, "-c", "from trctl.cli import main; main()", "replay", str(src), "--out"]
    for trial in range(3):
        out = tmp_path / f"t{trial}.parquet"
        proc = subprocess.Popen([*cmd, str(out)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 60
        while not journal_path(out).exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)  # the journal appears once the input is read and the work begins
        time.sleep(rng.uniform(0.2, 2.5))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        assert read_table(src).n_rows == 40_000
        if out.exists():
            assert read_table(out).n_rows == 40_000 and not journal_path(out).exists()
            continue
        r = CliRunner().invoke(main, ["info", str(journal_path(out)), "--json"])
        assert r.exit_code == 0, r.output
        t = read_table(journal_path(out))
        n = min(t.n_rows, 2000)
        for k in ("time", "f_theta_dot_cmd_lf", "odometry", "f_trctl_algorithm"):
            np.testing.assert_array_equal(t.columns[k][:n], ref[k][:n], err_msg=k)
        assert json.loads(r.output)["samples"] == t.n_rows
