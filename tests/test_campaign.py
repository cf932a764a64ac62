"""Campaigns (trctl.analysis.campaign, ``trctl campaign``): specs, runs as data, resume, backends, stats."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

import trctl
from trctl.analysis.campaign import (
    SpecError,
    expand,
    load_spec,
    read_index,
    run_campaign,
    summarize_campaign,
)
from trctl.analysis.campaign.stats import mean_ci, paired
from trctl.cli import main
from trctl.terrain import make

SHORT = """
[campaign]
name = "short"
[base]
scenario = "flat-straight"
length_scale = 0.1
[grid]
trctl = [false, true]
run = [0, 1]
"""

FAILING = (
    SHORT
    + """
[[variants]]
label = "ok"
[[variants]]
label = "unstable-servo"
plant.wheel_armature = 0.0   # passes PlantConfig.validate, refused when the model is built
"""
)


def _spec(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def _metrics(d: Path) -> dict[str, dict]:
    return {r["run_id"]: r["metrics"] for r in read_index(d) if r["status"] == "ok"}


# ------------------------------------------------------------------------------------------ specs
def test_expand_grid_variants_repetitions_and_ids():
    data = {
        "campaign": {"repetitions": 3},
        "base": {"scenario": "flat-straight", "terrain": {"name": "complex-course"}},
        "grid": {"trctl": [False, True], "terrain": {"seed": {"start": 0, "stop": 4}}},
        "variants": [{}, {"plant": {"friction": 0.6}}, {"controller": {"wheelie": {"gain_rate": 2}}}],
    }
    _, runs = expand(data)
    assert len(runs) == 3 * 2 * 4 * 3
    assert len({r.run_id for r in runs}) == len(runs)
    r = runs[0].params
    assert r["terrain.seed"] == 0 and r["run"] == 0 and r["trctl"] is False and r["length_scale"] == 1.0
    assert any(x.params.get("plant.friction") == 0.6 for x in runs)
    # the id depends on the normalised parameters only: 1 and 1.0 hash alike, key order is irrelevant
    _, a = expand({"base": {"length_scale": 1, "scenario": "flat-straight"}})
    _, b = expand({"base": {"scenario": "flat-straight", "length_scale": 1.0}})
    _, c = expand({"base": {"scenario": "flat-straight", "length_scale": 0.5}})
    assert a[0].run_id == b[0].run_id != c[0].run_id


def test_zip_axes_vary_together():
    data = {"base": {"terrain": {"name": "complex-course"}, "plan": {"source": "mixed"}},
            "grid": {"trctl": [False, True]},
            "zip": {"terrain": {"seed": {"stop": 3}}, "plan": {"seed": [10, 11, 12]}}}  # fmt: skip
    _, runs = expand(data)
    assert len(runs) == 6
    assert {(r.params["terrain.seed"], r.params["plan.seed"]) for r in runs} == {(0, 10), (1, 11), (2, 12)}
    with pytest.raises(SpecError, match="equal lengths"):
        expand({"zip": {"run": [0, 1], "plan": {"seed": [1]}}})


def test_run_id_includes_the_version(monkeypatch):
    _, a = expand({"base": {"scenario": "flat-straight"}})
    monkeypatch.setattr(trctl, "__version__", "999.0")
    _, b = expand({"base": {"scenario": "flat-straight"}})
    assert a[0].run_id != b[0].run_id


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"base": {"scenaro": "x"}}, "base.scenaro"),
        ({"base": {"scenario": "nope"}}, "scenario"),
        ({"base": {"trctl": "yes"}}, "trctl"),
        ({"base": {"length_scale": 0}}, "length_scale"),
        ({"base": {"plant": {"frict": 1.0}}}, "plant.frict"),
        ({"base": {"plant": {"friction": -1.0}}}, "PlantConfig.friction"),
        ({"base": {"plant": {"solref": [0.01]}}}, "plant.solref"),
        ({"base": {"controller": {"min_arc_length": -1}}}, "min_arc_length"),
        ({"base": {"controller": {"wheelie": {"bogus": 1}}}}, "wheelie"),
        ({"base": {"terrain": {"seed": 1}}}, "terrain.name"),
        ({"base": {"terrain": {"name": "complex-course", "sed": 1}}}, "sed"),
        ({"base": {"rover": "no-such-rover"}}, "rover"),
        ({"base": {"plan": {"source": "mixed", "steps": 0}}}, "plan.steps"),
        ({"base": {"plan": {"source": "file", "file": "x.toml"}}}, "plan.file"),
        ({"base": {"plan": {"source": "file", "file": "x.toml", "seed": 1}}}, "plan.seed"),
        ({"grid": {"trctl": True}}, "grid.trctl"),
        ({"grid": {"run": {"stop": 2.5}}}, "grid.run"),
        ({"campaign": {"repetitions": 0}}, "campaign.repetitions"),
        ({"campaign": {"reps": 2}}, "campaign"),
        ({"extra": {}}, "extra"),
        ({"variants": [{}, {}]}, "repeats run"),
    ],
)
def test_bad_specs_one_line_naming_the_field(data, field):
    with pytest.raises(SpecError) as e:
        expand(data)
    msg = str(e.value)
    assert field in msg and "\n" not in msg


def test_bad_spec_file_names_the_file(tmp_path):
    p = _spec(tmp_path, "[base]\nscenario = 3\n")
    with pytest.raises(SpecError, match=r"spec\.toml: scenario"):
        load_spec(p)
    with pytest.raises(SpecError, match="not valid TOML"):
        load_spec(_spec(tmp_path, "[base\n", "bad.toml"))


def test_cli_bad_spec_is_one_line(tmp_path):
    p = _spec(tmp_path, "[base]\nplant.frictoin = 1.0\n")
    r = CliRunner().invoke(main, ["campaign", str(p), "--out", str(tmp_path / "o")])
    assert r.exit_code == 1 and "plant.frictoin" in r.output and "Traceback" not in r.output
    assert len(r.output.strip().splitlines()) == 1


def test_rover_geometry_file_is_hashed_by_content(tmp_path):
    from trctl import RoverGeometry

    g = tmp_path / "rover.toml"
    RoverGeometry.preset("curiosity").save(g)
    _, a = expand({"base": {"rover": "rover.toml"}}, base_dir=tmp_path)
    assert a[0].rover_geometry is not None
    RoverGeometry.preset("osr").save(g)
    _, b = expand({"base": {"rover": "rover.toml"}}, base_dir=tmp_path)
    assert a[0].run_id != b[0].run_id


def test_mixed_plan_is_seeded_and_mixes_primitives():
    from trctl.analysis.campaign.spec import mixed_plan
    from trctl.sim.drive import Arc, TurnInPlace

    p = {"plan.source": "mixed", "plan.steps": 40, "plan.seed": 3}
    a, b = mixed_plan(p), mixed_plan(p)
    assert a == b and len(a) == 40
    assert any(isinstance(x, TurnInPlace) for x in a)
    assert any(isinstance(x, Arc) and x.length < 0 for x in a)
    assert any(isinstance(x, Arc) and x.delta_heading == 0 for x in a)
    assert mixed_plan({**p, "plan.seed": 4}) != a


def test_drive_sequence_files_as_plans(tmp_path):
    from trctl.analysis.campaign.spec import plan_of
    from trctl.sim.drive import Arc, TurnInPlace

    seq = tmp_path / "seq.toml"
    seq.write_text(
        '[sequence]\nname = "s"\n[[step]]\nkind = "arc"\nlength = 0.4\n'
        '[[step]]\nkind = "turn"\ndelta_heading_deg = 20.0\n'
    )
    data = {"base": {"scenario": "flat-straight", "plan": {"source": "file"}},
            "grid": {"plan": {"file": ["seq.toml", "straight-2m"]}}}  # fmt: skip
    _, runs = expand(data, base_dir=tmp_path)
    assert runs[0].plan_data is not None and runs[1].plan_data is not None
    prims = [x for x in plan_of(runs[0].params, None, runs[0].plan_data) if isinstance(x, (Arc, TurnInPlace))]
    assert [type(x) for x in prims] == [Arc, TurnInPlace] and prims[0].length == 0.4
    # the id follows the file's contents, not its name
    seq.write_text(seq.read_text().replace("0.4", "0.5"))
    _, again = expand(data, base_dir=tmp_path)
    assert again[0].run_id != runs[0].run_id and again[1].run_id == runs[1].run_id
    res = run_campaign(again[:1], tmp_path / "out", workers=1, progress=False)
    assert res.ok == 1
    (rec,) = read_index(tmp_path / "out")
    assert rec["metrics"]["steps"] == 2 and 0.4 < rec["metrics"]["distance_m"] < 0.6


# --------------------------------------------------------------------------------- the course
def test_complex_course_today_is_one_draw():
    today = make("complex")
    draw = make("complex-course", seed=9, spacing_jitter=0.0, rock_jitter=0.0, height_jitter=0.0)
    assert draw.items == today.items


def test_complex_course_draws_differ_and_repeat():
    a, b = make("complex-course", seed=1), make("complex-course", seed=2)
    assert a.items != b.items and make("complex-course", seed=1).items == a.items
    tiles = [f for f in a.items if f.kind == "tile"]
    assert len(tiles) == 18
    # tiles left and right at the same x (Fig. 9), the layout jittered away from the 1 m grid
    xs = sorted({round(f.center[0], 9) for f in tiles})
    assert len(xs) == 9 and np.ptp(np.diff(xs)) > 0.01
    rocks = [f for f in a.items if f.kind == "cap"]
    assert all(0.04 * 0.85 - 1e-12 <= f.height <= 0.16 * 1.15 + 1e-12 for f in rocks)
    lo = make("complex-course", seed=1, height_distribution="loguniform", rocks_per_tile=[2, 2])
    assert sum(f.kind == "cap" for f in lo.items) == 2 * 2 * 9
    with pytest.raises(ValueError, match="rocks_per_tile"):
        make("complex-course", rocks_per_tile=[3, 1])
    with pytest.raises(ValueError, match="height_distribution"):
        make("complex-course", height_distribution="normal")


# ------------------------------------------------------------------------------------ running
def test_two_worker_campaign_records_a_failure_and_finishes_the_rest(tmp_path):
    _, runs = load_spec(_spec(tmp_path, FAILING))
    out = tmp_path / "out"
    res = run_campaign(runs, out, workers=2, progress=False)
    assert (res.total, res.ok, res.failed, res.skipped) == (8, 4, 4, 0)
    recs = {r["run_id"]: r for r in read_index(out)}
    assert len(recs) == 8
    for r in recs.values():
        if r["params"].get("label") == "unstable-servo":
            assert r["status"] == "failed" and r["file"] is None
            assert r["error"].startswith("ValueError: PlantConfig: drive servo") and "\n" not in r["error"]
            assert not (out / "runs" / f"{r['run_id']}.parquet").exists()
        else:
            assert r["status"] == "ok" and r["sim_time_s"] > 2.0 and r["wall_s"] > 0
            t = pq.read_table(out / r["file"])
            assert t.num_rows > 0 and "load_lf" in t.column_names and "f_trctl_active" in t.column_names
            from trctl.io.logs import read_table

            assert json.loads(read_table(out / r["file"]).metadata["params"]) == r["params"]
            m = r["metrics"]
            assert m["load_all"] > 0 and m["duration_s"] > 0 and m["distance_m"] > 0.2
    idx = pq.read_table(out / "runs.parquet").to_pylist()
    assert sorted(r["run_id"] for r in idx) == sorted(recs)
    row = next(r for r in idx if r["status"] == "ok")
    cols = ["trctl", "run", "label", "scenario", "plant.preset", "plant.wheel_armature", "load_middle",
            "torque_rear", "current_all", "slip_mean", "heading_error_deg", "duration_s", "speed_ratio",
            "wheelies", "wall_s", "sim_time_s", "error"]  # fmt: skip
    assert set(cols) <= set(row)
    assert isinstance(row["trctl"], bool) and isinstance(row["run"], int)

    # again: nothing reruns; --retry-failed reruns only the failures; --force everything
    seen: list[str] = []
    res2 = run_campaign(runs, out, workers=2, progress=False, on_result=lambda r: seen.append(r["run_id"]))
    assert (res2.skipped, seen) == (8, [])
    res3 = run_campaign(
        runs, out, workers=2, progress=False, retry_failed=True, on_result=lambda r: seen.append(r["run_id"])
    )
    assert res3.skipped == 4 and sorted(seen) == sorted(k for k, r in recs.items() if r["status"] == "failed")
    assert _metrics(out) == {k: r["metrics"] for k, r in recs.items() if r["status"] == "ok"}
    res4 = run_campaign(runs, out, workers=2, progress=False, force=True)
    assert (res4.skipped, res4.ok, res4.failed) == (0, 4, 4)
    assert _metrics(out) == {k: r["metrics"] for k, r in recs.items() if r["status"] == "ok"}


def test_resume_after_kill_loses_and_duplicates_nothing(tmp_path):
    spec = _spec(tmp_path, SHORT.replace("length_scale = 0.1", "length_scale = 0.6").replace(
        "run = [0, 1]", "run = {start = 0, stop = 6}"))  # fmt: skip
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(Path(trctl.__file__).parents[1])}
    cmd = [sys.executable, "-c", "from trctl.cli import main; main()", "campaign", str(spec), "--out",
           str(out), "--workers", "2", "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    t0 = time.monotonic()
    try:
        while len(list((out / "runs").glob("*.json"))) < 2:
            assert proc.poll() is None, "the campaign ended before it could be killed"
            assert time.monotonic() - t0 < 120
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}
    assert 2 <= len(before) < 12
    for r in read_index(out):  # every run listed as done has its whole telemetry file
        assert r["status"] == "ok" and pq.read_table(out / r["file"]).num_rows > 0
    _, runs = load_spec(spec)
    res = run_campaign(runs, out, workers=2, progress=False)
    assert res.skipped == len(before) and res.ok == 12 - len(before) and res.failed == 0
    after = {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}
    assert all(after[k] == v for k, v in before.items())  # finished runs were not redone
    assert not list((out / "runs").glob(".*.tmp"))
    idx = pq.read_table(out / "runs.parquet").column("run_id").to_pylist()
    assert sorted(idx) == sorted(r.run_id for r in runs)  # each run once
    for r in read_index(out):
        assert pq.read_table(out / r["file"]).num_rows > 0


def test_ctrl_c_keeps_finished_runs_and_says_how_to_resume(tmp_path):
    spec = _spec(tmp_path, SHORT.replace("length_scale = 0.1", "length_scale = 0.6").replace(
        "run = [0, 1]", "run = {start = 0, stop = 6}"))  # fmt: skip
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(Path(trctl.__file__).parents[1])}
    cmd = [sys.executable, "-c", "from trctl.cli import main; main()", "campaign", str(spec), "--out",
           str(out), "--workers", "2", "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)  # fmt: skip
    t0 = time.monotonic()
    while not list((out / "runs").glob("*.json")) and proc.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)
    text, _ = proc.communicate(timeout=120)
    done = len(list((out / "runs").glob("*.json")))
    assert proc.returncode == 130 and "run the same command again to resume" in text
    assert "Traceback" not in text and 1 <= done < 12
    _, runs = load_spec(spec)
    res = run_campaign(runs, out, workers=2, progress=False)
    assert (res.skipped, res.ok, res.failed) == (done, 12 - done, 0)


def test_same_ids_same_metrics_with_1_and_2_workers_and_ray(tmp_path):
    _, runs = load_spec(_spec(tmp_path, SHORT))
    run_campaign(runs, tmp_path / "w1", workers=1, progress=False)
    run_campaign(runs, tmp_path / "w2", workers=2, progress=False)
    m1, m2 = _metrics(tmp_path / "w1"), _metrics(tmp_path / "w2")
    assert len(m1) == 4 and m1 == m2
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        run_campaign(runs[:2], tmp_path / "ray", backend="ray", progress=False)
    finally:
        ray.shutdown()
    mr = _metrics(tmp_path / "ray")
    assert len(mr) == 2 and all(mr[k] == m1[k] for k in mr)


def test_cli_run_and_summarize(tmp_path):
    spec = _spec(tmp_path, SHORT)
    out = tmp_path / "out"
    r = CliRunner().invoke(
        main, ["campaign", str(spec), "--out", str(out), "--workers", "2", "--no-progress"]
    )
    assert r.exit_code == 0, r.output
    assert "4 runs, 0 already done, 4 ok, 0 failed" in r.output
    r = CliRunner().invoke(main, ["campaign", "run", str(spec), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0 and "4 already done" in r.output
    js = tmp_path / "s.json"
    r = CliRunner().invoke(main, ["campaign", "summarize", str(out), "--json", str(js)])
    assert r.exit_code == 0, r.output
    assert "front" in r.output and "rear" in r.output
    s = json.loads(js.read_text(), parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    assert s["ok"] == 4 and s["groups"][0]["pairs"] == 2
    r = CliRunner().invoke(main, ["campaign", "summarize", str(out), "--by", "nope"])
    assert r.exit_code == 1 and "--by" in r.output


# -------------------------------------------------------------------------------------- stats
def _rec(seed: int, trctl_on: bool, load: float, **extra) -> dict:
    m = {f"{q}_{g}": load for q in ("load", "torque") for g in ("all", "front", "middle", "rear")}
    return {"run_id": f"{seed}{trctl_on}{extra}", "status": "ok",
            "params": {"trctl": trctl_on, "terrain.seed": seed, **extra}, "metrics": m}  # fmt: skip


def test_summary_paired_reductions_and_cis():
    off = [100.0, 110.0, 90.0, 105.0, 95.0]
    red = [0.10, 0.12, 0.08, 0.11, 0.09]
    recs = [_rec(i, False, o) for i, o in enumerate(off)]
    recs += [_rec(i, True, o * (1 - r)) for i, (o, r) in enumerate(zip(off, red, strict=True))]
    recs.append(
        {"run_id": "x", "status": "failed", "params": {"trctl": True, "terrain.seed": 9}, "metrics": None}
    )
    s = summarize_campaign(recs)
    assert (s["ok"], s["failed"], s["by"]) == (10, 1, [])
    g = s["groups"][0]
    assert g["pairs"] == 5
    c = g["paired"]["middle"]["load"]
    assert math.isclose(c["reduction"]["mean"], 0.10, rel_tol=1e-12)
    from scipy import stats

    h = stats.t.ppf(0.975, 4) * np.std(red, ddof=1) / math.sqrt(5)
    assert math.isclose(c["reduction"]["ci_high"] - 0.10, h, rel_tol=1e-9)
    on = [o * (1 - r) for o, r in zip(off, red, strict=True)]
    assert math.isclose(c["p_ttest"], stats.ttest_rel(off, on).pvalue)
    assert math.isclose(c["pooled_reduction"], 1 - np.mean(on) / np.mean(off))
    f = g["fig12"]["all"]["load"]["off"]
    assert f["n"] == 5 and math.isclose(f["mean"], 100.0)
    json.dumps(s, allow_nan=False)


def test_summary_groups_by_varying_parameters_and_pairs_within():
    recs = []
    for fr, k in ((0.6, 0.2), (1.0, 0.0)):
        for i in range(3):
            recs += [_rec(i, False, 100.0 + i, **{"plant.friction": fr}),
                     _rec(i, True, (100.0 + i) * (1 - k), **{"plant.friction": fr})]  # fmt: skip
    s = summarize_campaign(recs)
    assert s["by"] == ["plant.friction"] and len(s["groups"]) == 2
    by = {g["label"]["plant.friction"]: g for g in s["groups"]}
    assert math.isclose(by[0.6]["paired"]["all"]["torque"]["reduction"]["mean"], 0.2)
    assert by[1.0]["paired"]["all"]["torque"]["p_ttest"] is None  # no difference: no test
    assert len(summarize_campaign(recs, by=[])["groups"]) == 1


def test_mean_ci_edge_cases():
    assert mean_ci([])["mean"] is None
    one = mean_ci([3.0])
    assert one["mean"] == 3.0 and one["ci_low"] is None
    assert mean_ci([1.0, float("nan"), 3.0])["n"] == 2
    assert paired(np.array([1.0]), np.array([0.5]))["p_ttest"] is None
