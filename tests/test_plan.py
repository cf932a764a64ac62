"""Drive sequences and ``trctl plan``: the file format, RP-check warnings at the controller's own
thresholds, the timeout the controller computes, the VO duty cycle of Sec. 4.2, log measurements."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import example, given
from hypothesis import strategies as st

from trctl import terrain as T
from trctl.analysis.plan import PlanInputs, measure_logs, plan_sequence, vo_slowdown
from trctl.cli import main
from trctl.control import ControllerParams, planar_reason
from trctl.control.sequence import (
    Arc,
    DriveSequence,
    Pose,
    SequenceError,
    SetTrctl,
    SetVO,
    SetWheelie,
    TurnInPlace,
    Waypoint,
    drive_step,
    end_pose,
    expand,
    packaged,
    packaged_names,
    waypoint_leg,
)
from trctl.core.ackermann import planar_rates
from trctl.core.geometry import RoverGeometry

G = RoverGeometry.preset("curiosity")
P = ControllerParams()


def seq_of(*steps, **kw) -> DriveSequence:
    return DriveSequence(tuple(steps), name="t", **kw)


def warnings_of(seq: DriveSequence, **kw) -> list[str]:
    return [w.line() for w in plan_sequence(seq, PlanInputs(**kw)).warnings]


# ---------------------------------------------------------------------------------------------- format
FULL = """
[sequence]
name = "full"
description = "every kind"
rover = "curiosity"
trctl = true
wheelie = false

[[step]]
kind = "vo"
step_length = 1.0
stop_time = 50.0

[[step]]
kind = "arc"
length = 2.5
delta_heading_deg = 10.0

[[step]]
kind = "arc"
length = 1.0
delta_heading = -0.1
direction = "backward"

[[step]]
kind = "turn"
delta_heading_deg = -90.0

[[step]]
kind = "waypoint"
x = 3.0
y = -1.0
max_turn_deg = 15.0

[[step]]
kind = "trctl"
enabled = false

[[step]]
kind = "wheelie"
enabled = true

[[step]]
kind = "vo"
enabled = false
"""


def test_file_parses_every_kind_and_round_trips(tmp_path):
    s = DriveSequence.loads(FULL)
    assert s.steps == (
        SetVO(True, 1.0, 50.0),
        Arc(2.5, math.radians(10.0)),
        Arc(-1.0, -0.1),
        TurnInPlace(math.radians(-90.0)),
        Waypoint(3.0, -1.0, max_turn=math.radians(15.0)),
        SetTrctl(False),
        SetWheelie(True),
        SetVO(False),
    )
    assert (s.name, s.rover, s.trctl, s.wheelie) == ("full", "curiosity", True, False)
    f = tmp_path / "s.toml"
    s.save(f)
    assert DriveSequence.load(f) == s
    assert DriveSequence.loads(s.dumps()) == s


@pytest.mark.parametrize("name", packaged_names())
def test_packaged_sequences_round_trip(name):
    s = packaged(name)
    assert DriveSequence.loads(s.dumps()) == s


_finite = st.floats(-10.0, 10.0, allow_nan=False).filter(lambda v: v != 0.0)
_cmd = st.one_of(
    st.builds(Arc, _finite, st.floats(-1.0, 1.0)),
    st.builds(TurnInPlace, st.floats(-6.0, 6.0).filter(lambda v: v != 0.0)),
    st.builds(
        Waypoint,
        _finite,
        _finite,
        st.floats(0.1, 2.0),
        st.floats(0.01, 3.0),
        st.floats(0.01, 1.0),
        st.integers(1, 100),
    ),  # fmt: skip
    st.builds(SetTrctl, st.booleans()),
    st.builds(SetWheelie, st.booleans()),
    st.builds(SetVO, st.just(True), st.floats(0.1, 5.0), st.floats(0.0, 500.0)),
    st.just(SetVO(False)),
)


@given(st.lists(_cmd, min_size=1, max_size=12), st.booleans(), st.booleans(), st.text(max_size=20))
@example([Arc(5e-324, 1.0)], True, True, "")  # a radius at which O cannot move: rejected, not infinite
def test_any_sequence_round_trips_and_plans_to_strict_json(steps, trctl, wheelie, name):
    from trctl.io.strict_json import dumps

    s = DriveSequence(tuple(steps), name=name, trctl=trctl, wheelie=wheelie)
    assert DriveSequence.loads(s.dumps()) == s
    p = plan_sequence(s)
    json.loads(dumps(p.to_dict()))
    for sp in p.steps:  # every figure finite where defined, never a silent NaN
        assert math.isfinite(sp.planar_duration) or sp.rejected
        assert sp.timeout is None or (math.isfinite(sp.timeout) and sp.timeout > sp.planar_duration)


def test_scenarios_drive_their_sequence_files():
    from trctl.sim.drive import Modes
    from trctl.sim.scenarios import SCENARIOS

    prims = SCENARIOS["complex-terrain"].plan(G)
    assert prims == [Modes(True, True), Arc(10.0, math.radians(5.0))]
    assert SCENARIOS["waypoint"].plan(G)[1] == Waypoint(4.0, 1.5)
    assert SCENARIOS["ramp-9-backward"].plan(G)[1] == Arc(-6.5)


# ---------------------------------------------------------------------------------------------- malformed
BAD = [
    ("[sequence\nname = 1", "not valid TOML"),
    ('[sequence]\nrover = "curiosity"\n', "no [[step]]"),
    ('[[step]]\nkind = "hop"\n', "step 1: kind"),
    ('[[step]]\nkind = "arc"\n', "step 1 (arc): length: missing"),
    ('[[step]]\nkind = "arc"\nlength = -1.0\n', "step 1 (arc): length: must lie in"),
    ('[[step]]\nkind = "arc"\nlength = 1.0\n[[step]]\nkind = "arc"\nlength = "2"\n', "step 2 (arc): length"),
    ('[[step]]\nkind = "arc"\nlength = 1.0\ndirection = "up"\n', "step 1 (arc): direction"),
    ('[[step]]\nkind = "arc"\nlength = 1.0\nspeed = 2\n', "step 1 (arc): unknown field(s) ['speed']"),
    ('[[step]]\nkind = "turn"\ndelta_heading = 0.1\ndelta_heading_deg = 5\n', "step 1 (turn): delta_heading"),
    ('[[step]]\nkind = "turn"\n', "step 1 (turn): delta_heading: missing"),
    ('[[step]]\nkind = "turn"\ndelta_heading = 0\n', "step 1 (turn): delta_heading: must be non-zero"),
    ('[[step]]\nkind = "trctl"\n', "step 1 (trctl): enabled: missing"),
    ('[[step]]\nkind = "vo"\nstep_length = 1.0\n', "step 1 (vo): stop_time: missing"),
    ('[[step]]\nkind = "waypoint"\nx = 1.0\n', "step 1 (waypoint): y: missing"),
    ('[[step]]\nkind = "waypoint"\nx = 1.0\ny = 1.0\nmax_steps = 0\n', "step 1 (waypoint): max_steps"),
    ('[sequence]\nrover = "mars2020"\n[[step]]\nkind = "turn"\ndelta_heading = 1.0\n', "unknown preset"),
    ('[sequence]\nname = "x"\nspeed = 1\n[[step]]\nkind = "turn"\ndelta_heading = 1.0\n', "unknown field"),
    ("step = 3\n", "array of tables"),
    ('[[step]]\nkind = "arc"\nlength = nan\n', "finite number"),
    ('[[step]]\nkind = "arc"\nlength = 1e6\n', "step 1 (arc): length: must lie in"),
    ('[[step]]\nkind = "turn"\ndelta_heading_deg = 1000\n', "step 1 (turn): delta_heading_deg"),
    ('[[step]]\nkind = "waypoint"\nx = 1.0\ny = 1.0\nmax_steps = 1000000000\n', "max_steps"),
    ('[[step]]\nkind = "waypoint"\nx = 1.0\ny = 1.0\nmax_turn_deg = 0\n', "max_turn_deg"),
    ('[[step]]\nkind = "vo"\nstep_length = 1.0\nstop_time = -1\n', "step 1 (vo): stop_time"),
]


@pytest.mark.parametrize(("text", "expect"), BAD)
def test_malformed_files_give_one_line_and_exit_1(tmp_path, text, expect):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(SequenceError, match="bad.toml"):
        DriveSequence.load(f)
    r = CliRunner().invoke(main, ["plan", str(f)])
    assert r.exit_code == 1, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: ") and expect in lines[0], lines
    assert "Traceback" not in r.output


def test_missing_file_and_bad_options(tmp_path):
    r = CliRunner().invoke(main, ["plan", str(tmp_path / "none.toml")])
    assert r.exit_code == 1 and "no such sequence file" in r.stderr
    f = tmp_path / "s.toml"
    seq_of(Arc(1.0)).save(f)
    r = CliRunner().invoke(main, ["plan", str(f), "--speed-ratio", "0.9", "--from", str(f)])
    assert r.exit_code == 2
    for bad in ("0", "1.5", "nan"):
        r = CliRunner().invoke(main, ["plan", str(f), "--speed-ratio", bad])
        assert r.exit_code == 1 and "speed ratio" in r.stderr, (bad, r.output)
    r = CliRunner().invoke(main, ["plan", str(f), "--from", str(f)])  # a sequence is not a log
    assert r.exit_code == 1 and len(r.stderr.strip().splitlines()) == 1


# ---------------------------------------------------------------------------------------------- geometry
def test_end_pose_follows_the_arc_and_a_circle_closes():
    p = end_pose(Pose(), Arc(1.0, math.pi / 2))  # quarter circle of radius 2/pi, turning right (+y)
    r = 2 / math.pi
    assert (p.x, p.y, p.yaw) == pytest.approx((r, r, math.pi / 2))
    q = Pose(1.0, 2.0, 0.3)
    for _ in range(4):
        q = end_pose(q, Arc(-1.0, math.pi / 2))  # backward: four quarters close the circle
    assert (q.x, q.y) == pytest.approx((1.0, 2.0)) and q.yaw == pytest.approx(0.3 + 2 * math.pi)


def test_waypoint_expansion_reaches_the_goal_with_the_simulators_rule():
    from trctl.sim.drive import _plan_waypoint

    wp = Waypoint(4.0, 1.5)
    legs = list(expand(seq_of(wp)))
    assert legs[-1].reached is True
    assert math.hypot(legs[-1].end.x - 4.0, legs[-1].end.y - 1.5) <= wp.tolerance
    for leg in legs:
        s = leg.start
        assert leg.primitive == waypoint_leg(s.x, s.y, s.yaw, wp)
        assert leg.primitive == _plan_waypoint(np.array([s.x, s.y, 0.0]), s.yaw, wp)  # one rule
    behind = list(expand(seq_of(Waypoint(-3.0, 0.0))))
    assert isinstance(behind[0].primitive, TurnInPlace)


def test_vo_splits_arcs_into_equal_steps():
    legs = list(expand(seq_of(SetVO(True, 1.0, 30.0), Arc(2.5, 0.3), SetVO(False), Arc(2.5))))
    assert [leg.number for leg in legs] == ["2.1", "2.2", "2.3", "4"]
    assert all(leg.primitive == Arc(2.5 / 3, 0.3 / 3) for leg in legs[:3])
    assert [leg.vo is not None for leg in legs] == [True, True, True, False]
    p = plan_sequence(seq_of(SetVO(True, 1.0, 30.0), Arc(2.5, 0.3)))
    assert [s.vo_stop for s in p.steps] == [30.0] * 3


# ---------------------------------------------------------------------------------------------- warnings
def has(lines: list[str], text: str) -> bool:
    return any(text in w for w in lines)


def test_short_arc_warning_at_the_controllers_threshold():
    thr = P.min_arc_length
    assert not has(warnings_of(seq_of(Arc(thr))), "TRCTL will not run")
    assert not has(warnings_of(seq_of(Arc(-thr))), "TRCTL will not run")
    w = warnings_of(seq_of(Arc(math.nextafter(thr, 0.0))))
    assert has(w, "step 1: TRCTL will not run (arc shorter than") and len(w) == 1
    assert planar_reason(G, drive_step(Arc(math.nextafter(thr, 0.0))), P)  # the controller agrees


def test_icr_near_middle_wheel_warning_at_the_controllers_threshold():
    thr = P.icr_middle_threshold
    y_rm = float(G.user_wheel_positions[3, 1])  # right middle wheel: the nearest to a right-turn ICR
    r0 = y_rm + thr
    for r, fires in ((r0 * (1 + 1e-9), False), (r0 * (1 - 1e-9), True)):
        w = warnings_of(seq_of(Arc(1.0, 1.0 / r)))
        assert has(w, "step 1: TRCTL will not run (ICR") is fires, (r, w)
        assert bool(planar_reason(G, drive_step(Arc(1.0, 1.0 / r)), P)) is fires


def test_turn_in_place_and_trctl_disabled_warn():
    w = warnings_of(seq_of(Arc(1.0), TurnInPlace(0.5)))
    assert w == ["rp-check: step 2: TRCTL will not run (turn in place): planar rates"]
    w = warnings_of(seq_of(Arc(1.0), SetTrctl(False), Arc(1.0), SetTrctl(True), Arc(1.0)))
    assert w == ["rp-check: step 3: driven without TRCTL enabled"]
    w = warnings_of(seq_of(Arc(1.0), trctl=False))
    assert w[0].startswith("rp-check: drive: the drive starts with TRCTL disabled")
    assert "step 1: driven without TRCTL enabled" in w[1]
    assert warnings_of(seq_of(Arc(1.0), Arc(2.0, 0.2), Arc(-1.5))) == []


def test_steering_limit_warning_at_the_rovers_limit():
    x, y = (float(v) for v in G.user_wheel_positions[1, :2])  # RF steers most on a right turn
    r_lim = y + x / math.tan(G.steer_limit)
    for r, fires in ((r_lim * (1 + 1e-9), False), (r_lim * (1 - 1e-9), True)):
        p = plan_sequence(seq_of(Arc(0.5, 0.5 / r)))
        w = [x.line() for x in p.warnings]
        assert has(w, "step 1: the controller rejects this step") is fires, (r, w)
        assert (p.steps[0].timeout is None) is fires


def test_timeout_margin_warning_at_its_threshold():
    s = seq_of(Arc(1.0))
    p = plan_sequence(s, PlanInputs(speed_ratio=0.8))
    q = p.steps[0].timeout / p.steps[0].duration - 1.0  # the margin the timeout leaves
    assert not has(warnings_of(s, speed_ratio=0.8, timeout_margin=q * (1 - 1e-9)), "timeout")
    assert has(warnings_of(s, speed_ratio=0.8, timeout_margin=q * (1 + 1e-9)), "step 1: timeout")
    # the paper's worst case (25% slower) against Curiosity's timeout (1.3 margin over 0.9) warns
    assert has(warnings_of(s, speed_ratio=0.75), "less than 20% above the predicted")
    assert not has(warnings_of(s, speed_ratio=0.85), "timeout")


def test_strict_exit_status(tmp_path):
    f = tmp_path / "s.toml"
    seq_of(Arc(1.0)).save(f)
    assert CliRunner().invoke(main, ["plan", str(f), "--strict"]).exit_code == 0
    seq_of(Arc(1.0), TurnInPlace(1.0)).save(f)
    r = CliRunner().invoke(main, ["plan", str(f), "--strict"])
    assert r.exit_code == 3 and "step 2: TRCTL will not run (turn in place)" in r.stderr
    assert CliRunner().invoke(main, ["plan", str(f)]).exit_code == 0


# ---------------------------------------------------------------------------------------------- predictions
def test_durations_and_timeout_are_the_controllers():
    from trctl.control import Controller, step_timeout

    p = plan_sequence(seq_of(Arc(1.0), Arc(2.0, 0.3), TurnInPlace(0.7)), PlanInputs(speed_ratio=0.9))
    a, b, c = p.steps
    assert a.planar_duration == pytest.approx(25.0)  # 1 m at Curiosity's 4 cm/s cap
    assert a.duration == pytest.approx(25.0 / 0.9) and c.duration == c.planar_duration
    assert a.timeout == pytest.approx(1.3 * 25.0 / 0.9 + 2.0)  # the controller's docstring: 38.1 s
    for sp, prim in zip(p.steps, (Arc(1.0), Arc(2.0, 0.3), TurnInPlace(0.7)), strict=True):
        assert sp.timeout == step_timeout(G, drive_step(prim), P)
        ctl = Controller(G, P)
        ctl.start_step(drive_step(prim))
        assert sp.timeout == ctl.timeout
    pr = planar_rates(G, drive_step(TurnInPlace(0.7)).command())
    assert c.planar_duration == pytest.approx(0.7 / abs(pr.omega_z))
    off = plan_sequence(seq_of(SetTrctl(False), Arc(1.0)))
    assert off.steps[0].timeout is None  # the controller has no timeout with TRCTL disabled
    assert off.steps[0].mode == "planar" and off.steps[0].mbit == pytest.approx(0.7)


def test_vo_duty_cycle_reproduces_the_papers_under_4_percent():
    # Sec. 4.2: 1 m steps, the stop about twice the driving time, TRCTL 10% slower
    stop = 2 * 25.0
    s = seq_of(SetVO(True, 1.0, stop), Arc(10.0))
    for ratio in (0.9, 1 / 1.1):  # 10% slower speed, or 10% longer driving
        t = plan_sequence(s, PlanInputs(speed_ratio=ratio)).totals
        assert t["driving_fraction"] < 0.40  # "the time spent physically moving is less than 40%"
        assert t["net_slowdown"] == pytest.approx(vo_slowdown(ratio, 2.0))
        assert t["net_slowdown"] < 0.04 and t["drive_slowdown"] == pytest.approx(1 / ratio - 1)
    assert vo_slowdown(0.9, 2.0) == pytest.approx(0.0370, abs=1e-4)


def test_json_is_strict_and_complete(tmp_path):
    f = tmp_path / "s.toml"
    seq_of(Arc(1.0), SetTrctl(False), TurnInPlace(0.2)).save(f)
    r = CliRunner().invoke(main, ["plan", str(f), "--json", "-"])
    assert r.exit_code == 0

    def no_const(c):
        raise AssertionError(f"non-strict JSON constant {c}")

    d = json.loads(r.stdout, parse_constant=no_const)
    assert [s["step"] for s in d["steps"]] == ["1", "3"]
    assert d["steps"][1]["timeout_s"] is None and d["steps"][0]["timeout_s"] > 0
    assert d["warnings"][0] == {"step": "3", "message": "driven without TRCTL enabled"}
    assert d["totals"]["length_m"] == 1.0


def test_plan_of_50_steps_runs(tmp_path):
    s = seq_of(*[Arc(1.0, 0.01 * k) for k in range(50)])
    assert len(plan_sequence(s).steps) == 50


# ---------------------------------------------------------------------------------------------- testbeds
def _kin(seq, terrain="flat", **kw):
    from trctl.sim.kinematic_drive import drive_sequence

    return drive_sequence(seq, T.make(terrain, geom=G), spacing=5e-3, **kw)


def test_kinematic_testbed_timeouts_and_durations_match_the_plan():
    s = seq_of(Arc(0.5), Arc(0.4, 0.2), TurnInPlace(0.3), SetTrctl(False), Arc(0.3))
    r = _kin(s)
    p = plan_sequence(s, PlanInputs(speed_ratio=1.0))  # flat ground: TRCTL drives at planar speed
    for st_, sp in zip(r.steps, p.steps, strict=True):
        assert st_["controller_timeout_s"] == (math.inf if sp.timeout is None else sp.timeout)
        assert 0.0 <= st_["duration"] - sp.duration <= 0.25 + 1e-9  # ends on the first cycle past L
    assert not any(st_["timeout"] for st_ in r.steps)


def test_from_logs_measures_the_kinematic_run(tmp_path):
    from trctl.io.telemetry import mean_speed_ratio

    s = packaged("straight-3m")
    r = _kin(s, "dome")
    f = r.save(tmp_path / "k.parquet")
    from trctl.io.logs import write_table

    write_table(tmp_path / "k.sensors.parquet", {"time": np.arange(3.0)}, topic="sensors")
    m = measure_logs([tmp_path])  # the folder's other table is passed over, a named one is an error
    assert m.files == 1 and m.logs == {"trctl": 1, "planar": 0}
    with pytest.raises(ValueError, match="not a trctl drive log"):
        measure_logs([f, tmp_path / "k.sensors.parquet"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no log files"):
        measure_logs([tmp_path / "empty"])
    assert m.speed_ratio == pytest.approx(mean_speed_ratio(r.telemetry)) and m.speed_ratio < 1.0
    dur = sum(x["duration"] for x in r.steps)
    assert m.traverse_rate == pytest.approx(3.0 / dur, rel=0.01)
    p = plan_sequence(s, PlanInputs.from_logs(m))
    # Sec. 4.3's ratio (median wheel) is a proxy of the body's speed ratio: a few % off on the dome
    assert p.totals["duration_s"] == pytest.approx(dur, rel=0.03)
    assert p.totals["duration_at_measured_rate_s"] == pytest.approx(dur, rel=0.01)
    rr = CliRunner().invoke(main, ["plan", str(f.with_suffix(".parquet")), "--from", str(f)])
    assert rr.exit_code == 1  # a log is not a sequence file
    seqf = tmp_path / "s.toml"
    s.save(seqf)
    rr = CliRunner().invoke(main, ["plan", str(seqf), "--from", str(f), "--json", str(tmp_path / "p.json")])
    assert rr.exit_code == 0, rr.output
    d = json.loads((tmp_path / "p.json").read_text())
    assert d["inputs"]["measured"]["speed_ratio"] == pytest.approx(m.speed_ratio)


def test_physics_controller_timeout_equals_the_planned_one(tmp_path):
    pytest.importorskip("mujoco")
    f = tmp_path / "s.toml"
    seq_of(Arc(0.3), Arc(0.25, 0.1), TurnInPlace(-0.15), SetTrctl(False), Arc(0.15)).save(f)
    r = CliRunner().invoke(main, ["plan", str(f), "--json", str(tmp_path / "p.json")])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(main, ["simulate", "--plan", str(f), "--out", str(tmp_path / "run.parquet")])
    assert r.exit_code == 0, r.output
    planned = json.loads((tmp_path / "p.json").read_text())["steps"]
    ran = json.loads((tmp_path / "run.json").read_text())["steps"]
    assert [s["controller_timeout_s"] for s in ran] == [s["timeout_s"] for s in planned]
    assert ran[3]["controller_timeout_s"] is None and not ran[3]["trctl"]
    assert not any(s["timeout"] for s in ran)


def test_mode_commands_reach_the_physics_controller():
    pytest.importorskip("mujoco")
    from trctl.sim.drive import DriveOptions, Modes, run_drive
    from trctl.sim.mujoco.plant import Plant

    p = Plant(G)
    p.place()
    p.settle(1.0)
    res = run_drive(p, [Arc(0.15), Modes(trctl=False), Arc(0.15), Modes(trctl=True)], DriveOptions())
    assert [s["trctl"] for s in res.steps] == [True, False]
    act = res.telemetry["f_trctl_active"]
    ids = res.telemetry["step_id"]
    assert act[ids == 0].any() and not act[ids == 1].any()
    od = res.telemetry["odometry"]
    assert np.all(np.diff(od) >= 0) and od[-1] == pytest.approx(0.3, abs=0.02)  # odometry carried on
    base = run_drive(p, [Modes(trctl=True), Arc(0.15)], replace(DriveOptions(), trctl=False))
    assert base.steps[0]["trctl"] is False  # --no-trctl keeps it off whatever the sequence says


def test_verbs_take_a_packaged_sequence_by_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(main, ["plan", "waypoint-4-1.5", "--json", "-"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["sequence"] == "waypoint-4-1.5"
    (tmp_path / "waypoint-4-1.5").write_text("[[step]]\nkind = 'turn'\ndelta_heading = 0.5\n")
    r = CliRunner().invoke(main, ["plan", "waypoint-4-1.5", "--json", "-"])  # a file of that name wins
    assert [s["kind"] for s in json.loads(r.stdout)["steps"]] == ["turn"]
    r = CliRunner().invoke(main, ["plan", "nosuch"])
    assert r.exit_code == 1 and "nor a packaged sequence" in r.stderr
    rows = json.loads(CliRunner().invoke(main, ["scenarios", "--json"]).stdout)
    assert {row["sequence"] for row in rows} <= set(packaged_names())


def test_simulate_plan_bad_inputs_are_one_line(tmp_path):
    pytest.importorskip("mujoco")
    f = tmp_path / "bad.toml"
    f.write_text('[sequence]\nrover = "curiosity"\n\n[[step]]\nkind = "arc"\nlength = -1.0\n')
    for args in (["--plan", str(f)], ["--plan", str(tmp_path / "none.toml")], ["--terrain", "flat"]):
        r = CliRunner().invoke(main, ["simulate", *args, "--out", str(tmp_path / "x.parquet")])
        assert r.exit_code in (1, 2) and "Traceback" not in r.output, (args, r.output)
        assert len([ln for ln in r.stderr.splitlines() if ln.startswith("Error")]) == 1, r.stderr
    assert not (tmp_path / "x.parquet").exists()


def test_a_params_file_moves_the_thresholds_and_timeouts(tmp_path):
    d = tmp_path / "sub"
    d.mkdir()
    ControllerParams.from_dict({"controller": {"min_arc_length": 0.5}, "timeout": {"margin": 2.0}}).save(
        d / "p.toml"
    )
    f = d / "s.toml"
    seq_of(Arc(0.3), Arc(1.0), params="p.toml").save(f)
    s = DriveSequence.load(f)
    p = plan_sequence(s)
    assert [w.line() for w in p.warnings] == [
        "rp-check: step 1: TRCTL will not run (arc shorter than 0.5 m): planar rates"
    ]
    assert p.steps[1].timeout == pytest.approx(2.0 * 25.0 / 0.9 + 2.0)
    g = seq_of(Arc(1.0), params="p.toml")  # relative to the file's folder, not the working directory
    with pytest.raises(ValueError, match="no such parameter file"):
        plan_sequence(g)
    forced = ControllerParams.from_dict({"controller": {"algorithm": "planar"}})
    w = [x.line() for x in plan_sequence(seq_of(Arc(1.0)), params=forced).warnings]
    assert w == ["rp-check: step 1: TRCTL will not run (algorithm planar): planar rates"]


def test_kinematic_verb_drives_a_plan_and_outputs_are_safe(tmp_path):
    from trctl.io.logs import read_table

    f = tmp_path / "s.toml"
    seq_of(Arc(0.3), TurnInPlace(0.2)).save(f)
    out = tmp_path / "k.parquet"
    r = CliRunner().invoke(main, ["kinematic", "--plan", str(f), "--terrain", "flat", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "step     1 arc" in r.stdout and "step     2 turn_in_place" in r.stdout
    cols = read_table(out).columns
    assert cols["f_trctl_active"].any() and set(np.unique(cols["step_id"])) >= {0, 1}
    for verb in (["kinematic", "--plan", str(f), "--out", str(tmp_path / "no" / "k.parquet")],
                 ["plan", str(f), "--json", str(tmp_path / "no" / "p.json")]):  # fmt: skip
        r = CliRunner().invoke(main, verb)
        errors = [ln for ln in r.stderr.splitlines() if ln.startswith("Error: ")]
        assert r.exit_code == 1 and len(errors) == 1 and "cannot write" in errors[0], r.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.parquet", "s.toml"]  # no temporary left
