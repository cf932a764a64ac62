"""Trending (``trctl.analysis.trend``, ``trctl trend``): logs with known statistics built here, the
answers recomputed a second way (plain Python over grouped rows, Welch's formula by hand)."""

from __future__ import annotations

import itertools
import json
import math
import statistics
from pathlib import Path

import numpy as np
import pytest
from _drive_logs import WHEELS, make_drive
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from trctl.analysis.trend import (
    RESERVED_KEYS,
    TABLE3_WHEELS,
    expand_inputs,
    load_drive,
    step_values,
    trend,
)
from trctl.cli import main
from trctl.io.logs import write_table


def ref_steps(drives: list[dict]) -> list[dict]:
    """Per step (contiguous equal step_id >= 0) the rows of each current column, by plain Python."""
    out = []
    for c in drives:
        sid = [int(x) for x in c["step_id"]]
        i = 0
        for key, grp in itertools.groupby(range(len(sid)), key=lambda r: sid[r]):
            rows = list(grp)
            i += len(rows)
            if key < 0:
                continue
            # Table 3 is over current magnitudes (a signed current counts by its size)
            out.append({w: [abs(float(c[f"current_{w}"][r])) for r in rows
                            if math.isfinite(c[f"current_{w}"][r])]
                        for w in WHEELS} | {"rows": rows, "drive": c})  # fmt: skip
    return out


def welch_by_hand(a: list[float], b: list[float]) -> float:
    from scipy.special import stdtr

    ma, mb = statistics.fmean(a), statistics.fmean(b)
    va, vb = statistics.variance(a) / len(a), statistics.variance(b) / len(b)
    t = (ma - mb) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    return float(2.0 * stdtr(df, -abs(t)))


@pytest.fixture
def two_periods(tmp_path: Path):
    rng = np.random.default_rng(7)
    before = [
        make_drive(rng, [(int(rng.integers(8, 30)), "fwd", False) for _ in range(4)], 0.40) for _ in range(5)
    ]
    after = [
        make_drive(rng, [(int(rng.integers(8, 30)), "fwd", True) for _ in range(5)], 0.33) for _ in range(4)
    ]
    fmts = [".parquet", ".csv", ".mcap"]
    for k, (name, ds) in enumerate((("before", before), ("after", after))):
        d = tmp_path / name
        d.mkdir()
        for i, c in enumerate(ds):
            write_table(d / f"drive{i}{fmts[(i + k) % 3]}", c)
    return tmp_path, before, after


def test_table3_matches_plain_python_and_welch_by_hand(two_periods) -> None:
    tmp, before, after = two_periods
    res = trend([str(tmp / "before")], [str(tmp / "after")]).json
    rb, ra = ref_steps(before), ref_steps(after)
    assert res["periods"]["before"]["drive_steps"] == len(rb) == 20
    assert res["periods"]["after"]["drive_steps"] == len(ra) == 20
    for w in WHEELS:
        for key, f in (
            ("mean_of_mean_current_A", statistics.fmean),
            ("mean_of_sd_current_A", statistics.stdev),
        ):
            vb = [f(s[w]) for s in rb]
            va = [f(s[w]) for s in ra]
            e = res["table3"][w.upper()][key]
            mb, ma = statistics.fmean(vb), statistics.fmean(va)
            assert e["before"] == pytest.approx(mb, abs=1e-9)
            assert e["after"] == pytest.approx(ma, abs=1e-9)
            assert e["reduction_pct"] == pytest.approx((mb - ma) / mb * 100.0, abs=1e-9)
            p = welch_by_hand(vb, va)
            assert e["p_value"] == pytest.approx(p, abs=1e-9)
            assert e["significant"] is (p < 0.05)
            assert e["n"] == {"before": 20, "after": 20}
    for key, f in (("mean_of_mean_current_A", statistics.fmean), ("mean_of_max_current_A", max)):
        vb = [f([statistics.fmean(s[w]) for w in WHEELS]) for s in rb]
        va = [f([statistics.fmean(s[w]) for w in WHEELS]) for s in ra]
        e = res["table3"]["all"][key]
        assert e["before"] == pytest.approx(statistics.fmean(vb), abs=1e-9)
        assert e["after"] == pytest.approx(statistics.fmean(va), abs=1e-9)
        assert e["p_value"] == pytest.approx(welch_by_hand(vb, va), abs=1e-9)
    # a 0.40 -> 0.33 A drop over 20 steps of N(., 0.1) samples is clearly significant
    assert res["table3"]["all"]["mean_of_mean_current_A"]["significant"] is True
    assert "does not name its test" in res["table3_test"]
    json.dumps(res, allow_nan=False)


def test_json_contract_keys(two_periods) -> None:
    tmp, _, _ = two_periods
    res = trend([str(tmp / "before")], [str(tmp / "after")], labels=("off", "on")).json
    assert set(res["periods"]) == {"off", "on"}
    assert set(res["table3"]) == {*TABLE3_WHEELS, "all"}
    for w in TABLE3_WHEELS:
        assert set(res["table3"][w]) == {"mean_of_mean_current_A", "mean_of_sd_current_A"}
        assert {"off", "on", "reduction_pct", "p_value", "significant"} <= set(
            res["table3"][w]["mean_of_mean_current_A"]
        )
    assert set(res["table3"]["all"]) == {"mean_of_mean_current_A", "mean_of_max_current_A"}
    assert set(res["speed_ratio"]) == {"off", "on"} and {"mean", "n"} <= set(res["speed_ratio"]["on"])
    for row in res["table2"].values():
        assert set(row) == {"off", "on"}
    with pytest.raises(ValueError, match="labels"):
        trend([str(tmp / "before")], [str(tmp / "after")], labels=("a", RESERVED_KEYS[0]))


def test_forward_backward_tip_split_by_time() -> None:
    rng = np.random.default_rng(3)
    c = make_drive(rng, [(40, "fwd", True), (10, "bwd", True), (30, "tip", False), (20, "arc", True)], 0.3)
    d = step_values(c)
    res = trend(_period([d]), _period([d])).json
    t2 = res["table2"]
    assert t2["pct_forward"]["before"] == pytest.approx(100 * 60 / 100)  # fwd + forward arc
    assert t2["pct_backward"]["before"] == pytest.approx(100 * 10 / 100)
    assert t2["pct_turn_in_place"]["before"] == pytest.approx(100 * 30 / 100)
    assert t2["drive_steps"]["before"] == 4 and t2["drive_steps_excluding_tip"]["before"] == 3
    assert t2["straight_arcs_n"]["before"] == 2  # the arc and the TIP are not straight
    pitch = np.degrees(c["pitch"])
    sid = c["step_id"]
    kinds = {0: "fwd", 1: "bwd", 2: "tip", 3: "fwd"}
    for k, key in (("fwd", "forward"), ("bwd", "backward"), ("tip", "turn_in_place")):
        rows = [i for i in range(sid.size) if sid[i] >= 0 and kinds[int(sid[i])] == k]
        assert t2[f"average_pitch_{key}_deg"]["before"] == pytest.approx(
            statistics.fmean(pitch[rows]), abs=1e-9
        )
    rows = [i for i in range(sid.size) if sid[i] >= 0]
    assert t2["average_roll_deg"]["before"] == pytest.approx(
        statistics.fmean(abs(x) for x in np.degrees(c["roll"][rows])), abs=1e-9
    )
    # odometry by TRCTL activity: 0.01 m per non-TIP row; the TIP step is the only non-TRCTL one
    assert t2["odometry_m"]["before"] == pytest.approx(0.70, abs=1e-9)
    assert t2["odometry_non_trctl_m"]["before"] == pytest.approx(0.0)


def _period(drives):
    from trctl.analysis.trend import Period

    return Period(label="x", drives=list(drives), masks=[np.ones(d.steps, bool) for d in drives],
                  files=len(drives))  # fmt: skip


def test_split_by_trctl_puts_each_step_on_its_side() -> None:
    rng = np.random.default_rng(5)
    c = make_drive(rng, [(20, "fwd", True), (15, "tip", False), (25, "fwd", True), (12, "fwd", False)], 0.3)
    res = trend(_period([step_values(c)]), split_by="trctl", labels=("non", "on")).json
    assert res["periods"]["non"]["drive_steps"] == 2
    assert res["periods"]["on"]["drive_steps"] == 2
    ref = ref_steps([c])
    on = [s for s, k in zip(ref, (1, 0, 1, 0), strict=True) if k]
    e = res["table3"]["LF"]["mean_of_mean_current_A"]
    assert e["on"] == pytest.approx(statistics.fmean(statistics.fmean(s["lf"]) for s in on), abs=1e-9)
    assert res["table2"]["odometry_trctl_m"]["on"] == pytest.approx(0.20 + 0.25, abs=1e-9)


def test_missing_columns_and_broken_file_are_reported_rest_analysed(tmp_path: Path) -> None:
    rng = np.random.default_rng(11)
    good = make_drive(rng, [(20, "fwd", False)] * 3, 0.4)
    (tmp_path / "a").mkdir()
    write_table(tmp_path / "a" / "good.parquet", good)
    lean = {k: v for k, v in good.items() if k not in ("current_rm", "pitch", "yaw")}
    write_table(tmp_path / "a" / "lean.csv", lean)
    (tmp_path / "a" / "broken.parquet").write_bytes(b"PAR1 this is not parquet")
    nostep = {k: v for k, v in good.items() if k != "step_id"}
    write_table(tmp_path / "a" / "nostep.parquet", nostep)
    empty_current = dict(good)
    empty_current["current_lf"] = np.full(good["time"].size, np.nan)
    write_table(tmp_path / "a" / "nocurrent.parquet", empty_current)
    (tmp_path / "a" / "notes.txt").write_text("ignored")
    (tmp_path / "b").mkdir()
    write_table(tmp_path / "b" / "x.parquet", make_drive(rng, [(20, "fwd", True)] * 3, 0.3))
    res = trend(
        [str(tmp_path / "a"), str(tmp_path / "nothing-here")], [str(tmp_path / "b" / "*.parquet")]
    ).json
    p = res["periods"]["before"]
    assert p["files"] == 5 and p["ignored_files"] == 1
    assert p["drives"] == 3 and p["unreadable_files"] == 3  # broken, nostep, and the missing argument
    errs = " | ".join(f"{e['file']}: {e['error']}" for e in res["errors"])
    assert "broken.parquet" in errs and "step_id" in errs and "nothing-here" in errs
    assert p["missing_columns"]["current RM"] == {"drives": 1, "columns": ["current_rm"]}
    assert p["missing_columns"]["pitch"]["drives"] == 1
    assert any("lack current_rm" in s["reason"] for s in res["skipped"])
    # RM: only the good and no-current drives have it; LF: the no-current drive's 3 steps lack it
    assert res["table3"]["RM"]["mean_of_mean_current_A"]["n"]["before"] == 6
    assert res["table3"]["LF"]["mean_of_mean_current_A"]["n"]["before"] == 6
    assert p["steps_without_current_per_wheel"]["LF"] == 3
    assert res["table3"]["all"]["mean_of_mean_current_A"]["n"]["before"] == 3
    assert res["periods"]["after"]["drives"] == 1
    json.dumps(res, allow_nan=False)


def test_empty_periods_give_nulls_not_nan(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    c = make_drive(rng, [(2, "fwd", False)], 0.3)  # one step: no SD test possible
    write_table(tmp_path / "one.parquet", c)
    res = trend([str(tmp_path / "one.parquet")], [str(tmp_path / "one.parquet")]).json
    e = res["table3"]["LF"]["mean_of_mean_current_A"]
    assert e["p_value"] is None and e["significant"] is False
    json.dumps(res, allow_nan=False)


def test_expand_inputs_files_folders_globs(tmp_path: Path) -> None:
    (tmp_path / "d" / "e").mkdir(parents=True)
    for p in ("d/a.parquet", "d/e/b.csv", "d/e/c.mcap", "d/e/side.json"):
        (tmp_path / p).write_bytes(b"")
    files, errors, ignored = expand_inputs([str(tmp_path / "d"), str(tmp_path / "d" / "a.parquet")])
    assert [f.name for f in files] == ["a.parquet", "b.csv", "c.mcap"] and ignored == 1 and not errors
    files, errors, _ = expand_inputs([str(tmp_path / "**" / "*.csv"), str(tmp_path / "zz*.csv")])
    assert [f.name for f in files] == ["b.csv"] and errors[0]["error"] == "matches no file"


def test_cli_trend_writes_strict_json(two_periods, tmp_path: Path) -> None:
    tmp, _, _ = two_periods
    out = tmp_path / "t.json"
    args = ["trend", str(tmp / "before"), "--vs", str(tmp / "after"), "--json", str(out), "--labels", "A,B"]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    assert "Table 3" in r.output and "does not name its test" in r.output
    j = json.loads(out.read_text(), parse_constant=lambda s: pytest.fail(f"non-strict JSON constant {s}"))
    assert j["labels"] == ["A", "B"] and "A" in j["table3"]["LF"]["mean_of_mean_current_A"]
    r = CliRunner().invoke(main, ["trend", str(tmp / "before")])
    assert r.exit_code != 0 and "--vs" in r.output
    r = CliRunner().invoke(main, ["trend", str(tmp / "before"), "--split-by", "trctl", "--vs", str(tmp)])
    assert r.exit_code != 0 and "Traceback" not in r.output
    r = CliRunner().invoke(main, ["trend", str(tmp / "nope"), "--vs", str(tmp / "nope2")])
    assert r.exit_code != 0 and "no readable drive" in r.output


def test_load_drive_reads_plain_csv(tmp_path: Path) -> None:
    p = tmp_path / "plain.csv"
    p.write_text("time,step_id,cmd_radius,cmd_direction,current_lf\n0,0,inf,1,0.5\n0.125,0,inf,1,0.7\n"
                 "0.25,-1,nan,0,0.1\n0.375,1,0,1,0.2\n0.5,1,0,1,0.4\n")  # fmt: skip
    d = load_drive(p)
    assert d.steps == 2 and list(d.kind) == [0, 2]
    assert d.cur_mean[:, 0] == pytest.approx([0.6, 0.3])
    assert d.cur_sd[:, 0] == pytest.approx([statistics.stdev([0.5, 0.7]), statistics.stdev([0.2, 0.4])])


def test_info_agrees_with_trend_for_one_file(tmp_path: Path) -> None:
    rng = np.random.default_rng(21)
    c = make_drive(rng, [(25, "fwd", True), (12, "tip", False), (30, "bwd", True)], 0.35)
    # speed-ratio columns: commanded = 0.8 x Ackermann on every wheel (ratio 0.8 where TRCTL is active)
    for w in WHEELS:
        c[f"f_wheel_rate_ack_{w}"] = np.full(c["time"].size, 5.0)
        c[f"f_wheel_rate_cmd_{w}"] = np.full(c["time"].size, 4.0) * np.linspace(0.5, 1.0, c["time"].size)
    f = tmp_path / "one.parquet"
    write_table(f, c)
    r = CliRunner().invoke(main, ["info", str(f), "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.output)["step_stats"]
    tr = trend([str(f)], [str(f)]).json
    for w in TABLE3_WHEELS:
        assert (
            info["step_currents"]["wheels"][w]["mean_of_mean_A"]
            == tr["table3"][w]["mean_of_mean_current_A"]["before"]
        )
        assert (
            info["step_currents"]["wheels"][w]["mean_of_sd_A"]
            == tr["table3"][w]["mean_of_sd_current_A"]["before"]
        )
    assert (
        info["step_currents"]["all"]["mean_of_max_A"]
        == tr["table3"]["all"]["mean_of_max_current_A"]["before"]
    )
    assert info["speed_ratio"] == tr["speed_ratio"]["before"]
    # the ratio samples: TRCTL-active rows of steps, each commanded / Ackermann
    act = c["f_trctl_active"] & (c["step_id"] >= 0)
    ref = c["f_wheel_rate_cmd_lf"][act] / 5.0
    assert info["speed_ratio"]["n"] == int(act.sum())
    assert info["speed_ratio"]["mean"] == pytest.approx(statistics.fmean(ref), abs=1e-12)
    assert info["speed_ratio"]["deciles"][5] == pytest.approx(statistics.median(ref), abs=1e-12)
    r = CliRunner().invoke(main, ["info", str(f)])
    assert "deciles" in r.output and "step currents" in r.output


def test_sensor_logs_are_not_drives_but_lend_their_step_geometry(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    c = make_drive(rng, [(20, "arc", True), (20, "arc", True), (20, "fwd", True)], 0.3)
    # the rover turns by yaw = 3.5 deg over the first arc and 5 deg over the second, commanded 3.5 and 3.9
    sid = c["step_id"]
    for k, turn in ((0, 3.5), (1, 5.0)):
        rows = np.flatnonzero(sid == k)
        c["yaw"][rows] = np.radians(np.linspace(0.0, turn, rows.size))
    write_table(tmp_path / "d.parquet", c)
    sens = {"time": c["time"], "step_id": sid, "step_length": np.where(sid >= 0, 0.2, 0.0),
            "step_delta_heading": np.radians(np.select([sid == 0, sid == 1], [3.5, 3.9], 0.0))}  # fmt: skip
    write_table(tmp_path / "d.sensors.parquet", sens, topic="sensors")
    write_table(tmp_path / "other.parquet", sens, topic="sensors")
    res = trend([str(tmp_path)], [str(tmp_path)]).json
    p = res["periods"]["before"]
    assert p["drives"] == 1 and p["sensor_logs_ignored"] == 2 and p["step_geometry_from_sensor_logs"] == 1
    t2 = res["table2"]
    assert t2["arcs_399_n"]["before"] == 2
    # |yaw change - delta heading|: 0 and 1.1 deg
    assert t2["heading_error_399_arcs_deg"]["before"] == pytest.approx(0.55, abs=1e-9)


@pytest.mark.parametrize("ext", [".parquet", ".csv", ".mcap"])
def test_read_table_columns_subset(tmp_path: Path, ext: str) -> None:
    from trctl.io.logs import read_table

    c = make_drive(np.random.default_rng(0), [(5, "fwd", True)], 0.3)
    write_table(tmp_path / f"a{ext}", c)
    t = read_table(tmp_path / f"a{ext}", columns=("current_lf", "time", "not_there"))
    assert list(t.columns) == ["time", "current_lf"]
    np.testing.assert_array_equal(t.columns["current_lf"], c["current_lf"])


@settings(max_examples=60, deadline=None)
@given(
    ids=st.lists(st.integers(-1, 4), min_size=1, max_size=60),
    vals=st.lists(st.floats(-5, 5) | st.just(math.nan), min_size=60, max_size=60),
)
def test_step_reductions_match_groupby(ids: list[int], vals: list[float]) -> None:
    """Per-step mean, SD (ddof 1), max and count against itertools.groupby over the rows."""
    n = len(ids)
    c = {"step_id": np.asarray(ids, dtype=np.int64), "current_lf": np.asarray(vals[:n])}
    d = step_values(c)
    groups = [(k, [vals[i] for i in rows]) for k, rows in itertools.groupby(range(n), key=lambda i: ids[i])]
    groups = [(k, [abs(x) for x in v if math.isfinite(x)]) for k, v in groups if k >= 0]  # magnitudes
    assert d.steps == len(groups) and list(d.step_id) == [k for k, _ in groups]
    for j, (_, v) in enumerate(groups):
        assert d.cur_n[j, 0] == len(v)
        if v:
            assert d.cur_mean[j, 0] == pytest.approx(statistics.fmean(v), abs=1e-9)
            assert d.cur_max[j, 0] == max(v)
        else:
            assert math.isnan(d.cur_mean[j, 0]) and math.isnan(d.cur_max[j, 0])
        if len(v) > 1:
            assert d.cur_sd[j, 0] == pytest.approx(statistics.stdev(v), abs=1e-9)
        else:
            assert math.isnan(d.cur_sd[j, 0])


def test_cli_split_by_trctl_and_an_empty_period(tmp_path: Path) -> None:
    rng = np.random.default_rng(8)
    d = tmp_path / "drives"
    d.mkdir()
    for i in range(2):
        write_table(d / f"d{i}.parquet", make_drive(rng, [(20, "fwd", True), (8, "tip", False)], 0.3))
    out = tmp_path / "s.json"
    args = ["trend", str(d), "--split-by", "trctl", "--json", str(out), "--report", str(tmp_path / "r.html")]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    j = json.loads(out.read_text())
    assert j["split_by"] == "trctl"
    assert j["periods"]["before"]["drive_steps"] == 2 and j["periods"]["after"]["drive_steps"] == 2
    assert j["table2"]["pct_turn_in_place"] == {"before": 100.0, "after": 0.0}
    empty = tmp_path / "empty"
    empty.mkdir()
    r = CliRunner().invoke(main, ["trend", str(empty), "--vs", str(d), "--report", str(tmp_path / "e.html")])
    assert r.exit_code == 0, r.output
    assert "folder holds no" in r.output and (tmp_path / "e.html").stat().st_size > 0


def test_step_kind_from_wheel_rates_when_commands_are_not_logged() -> None:
    """The paper's rule: left and right wheel rates both > 0 forward, both < 0 backward, else TIP."""
    rng = np.random.default_rng(9)
    c = make_drive(rng, [(10, "fwd", True), (10, "bwd", True), (10, "tip", False)], 0.3)
    sid = c["step_id"]
    left = np.select([sid == 0, sid == 1, sid == 2], [0.1, -0.1, -0.1], 0.0)
    right = np.select([sid == 0, sid == 1, sid == 2], [0.1, -0.1, 0.1], 0.0)
    base = {k: v for k, v in c.items() if k not in ("cmd_radius", "cmd_direction")}
    d = step_values(base | {"f_theta_dot_cmd_lf": left, "f_theta_dot_cmd_rf": right})
    assert list(d.kind) == [0, 1, 2] and "step kind" not in d.missing
    rates = {"f_theta_dot_cmd_lf": left, "f_theta_dot_cmd_rf": right}
    d = step_values({k: v for k, v in c.items() if k != "cmd_direction"} | rates)
    assert list(d.kind) == [0, 1, 2]
    d = step_values(base)
    assert list(d.kind) == [-1, -1, -1] and d.missing["step kind"] == ["cmd_radius", "cmd_direction"]
