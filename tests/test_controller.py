"""trctl.Controller: commands equal to the public core on the sensed state, modes and fallbacks, rate
filter, timeout, telemetry, and the never-raises property over >= 100,000 corrupted samples (issue 4
part B)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trctl import DriveCommand, RoverGeometry, RoverState, contact_angles, planar_rates, wheel_rates
from trctl.control.controller import (
    TELEMETRY_FIELDS,
    Controller,
    ControllerSample,
    DriveStep,
    scalar_speed_ratio,
    step_timeout,
)
from trctl.control.params import (
    Algorithm,
    ControllerParams,
    ControlMode,
    TelemMode,
    TimeoutParams,
    TorqueFeedbackParams,
    WheelieParams,
)
from trctl.control.record import RECORD_FIELDS
from trctl.core.contact import input_valid
from trctl.io.telemetry import FIELDS, records_to_columns, speed_ratio, stack_wheels

CUR = RoverGeometry.preset("curiosity")
PRESETS = ["curiosity", "perseverance", "osr"]


def random_states(g: RoverGeometry, cmd: DriveCommand, n: int, seed: int, bad: float = 0.0) -> dict:
    rng = np.random.default_rng(seed)
    p = planar_rates(g, cmd)
    d = dict(
        omega=np.column_stack([rng.normal(0, 0.03, (n, 2)), p.omega_z + rng.normal(0, 0.005, n)]),
        beta=rng.uniform(-0.3, 0.3, n),
        beta_dot=rng.normal(0, 0.03, n),
        rho=rng.uniform(-0.4, 0.4, (n, 2)),
        rho_dot=rng.normal(0, 0.05, (n, 2)),
        psi=p.psi + rng.normal(0, 0.02, (n, 6)),
    )
    if bad:
        for a in d.values():
            m = rng.random(a.shape) < bad
            a[m] = rng.choice([np.nan, np.inf, -np.inf, 2.0, -3.0], m.sum())
    return d


def _held(eta: np.ndarray, failed: np.ndarray) -> np.ndarray:
    """Each wheel's last estimate that did not fail (0 before the first), sample by sample."""
    out = np.zeros_like(eta)
    last = np.zeros(6)
    for i in range(eta.shape[0]):
        last = np.where(failed[i], last, eta[i])
        out[i] = last
    return out


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("radius", [math.inf, 4.0, -2.5, 0.0])
@pytest.mark.parametrize("direction", [1, -1])
def test_controller_commands_are_the_public_core_on_the_sensed_state_with_held_angles(
    preset, radius, direction
):
    """A run of random states, 1 % of them corrupted (NaN/inf angles and attitude rates, measured rates
    beyond the plausibility limit), equals the vectorised public core on the same states: contact angles
    with each failed wheel holding its last good angle, the rates at those angles (planar for a turn in
    place), the flags, and the planar fallback of bad samples. Wheelie suppression is off (it changes
    the rates on purpose; tests/test_wheelie.py)."""
    g = RoverGeometry.preset(preset)
    cmd = DriveCommand(radius, direction)
    n = 400
    rng = np.random.default_rng(hash((preset, radius, direction)) % 2**32)
    d = random_states(g, cmd, n, seed=int(rng.integers(2**32)))
    for k in ("omega", "beta", "rho", "psi"):
        m = rng.random(d[k].shape) < 0.01
        d[k][m] = rng.choice([np.nan, np.inf, -np.inf, 2.0, -3.0], m.sum())
    for k in ("beta_dot", "rho_dot"):  # measured rates must stay finite: NaN means "not measured"
        m = rng.random(d[k].shape) < 0.01
        d[k][m] = rng.choice([2.5, -3.0, 1e300], m.sum())
    step = DriveStep.turn_in_place(direction * 100.0) if radius == 0.0 else DriveStep.with_radius(
        radius, direction * 1e4)  # fmt: skip
    P = ControllerParams(wheelie=WheelieParams(enabled=False))
    c = Controller(g, P)
    outs = [c.step(ControllerSample(time=i * 0.125, omega=d["omega"][i], beta=d["beta"][i],
                                    beta_dot=d["beta_dot"][i], rho=d["rho"][i], rho_dot=d["rho_dot"][i],
                                    steer=d["psi"][i], step=step)) for i in range(n)]  # fmt: skip
    assert c.internal_errors == 0 and all(o.driving for o in outs)
    cols = records_to_columns([o.telemetry for o in outs])
    core = g  # the rover's own rate_limit is the controller's only plausibility limit
    s = RoverState(**d)
    ca = contact_angles(core, s, cmd, fallback=np.nan)
    eta = _held(ca.eta, ca.failed)
    np.testing.assert_allclose(stack_wheels(cols, "f_contact_angle"), eta, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(stack_wheels(cols, "f_contact_fail"), ca.failed)
    bad = ~input_valid(core, s).all(axis=1)
    assert bad.any() and (cols["f_input_fault"][bad]).all()
    td = stack_wheels(cols, "f_theta_dot_cmd")
    p = planar_rates(g, cmd)
    if radius == 0.0:
        np.testing.assert_array_equal(td, np.broadcast_to(p.theta_dot, td.shape))
        assert (cols["f_trctl_algorithm"] == int(Algorithm.PLANAR)).all()
        return
    w = wheel_rates(core, s, eta, cmd)
    np.testing.assert_allclose(td, w.theta_dot, rtol=1e-12, atol=1e-15)
    for k, want in (("xdot_cmd", w.xdot), ("zdot_cmd", w.zdot), ("omega_z_cmd", w.omega_z)):
        np.testing.assert_allclose(cols[k], want, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(stack_wheels(cols, "f_rate_fail"), w.failed)
    np.testing.assert_array_equal(cols["limiting_wheel"], w.limiting_wheel)
    np.testing.assert_array_equal(cols["f_trctl_algorithm"] == int(Algorithm.PLANAR), w.fallback)
    assert w.fallback[bad].all() and (td[bad] == p.theta_dot).all()


@pytest.mark.parametrize("rate_limit, over", [(2.0, 1.5), (2.0, 2.5), (1.0, 1.5), (20.0, 3.0)])
def test_implausible_rate_is_rejected_and_flagged_by_the_rovers_rate_limit(rate_limit, over):
    """The geometry's ``rate_limit`` is the only rate check: a rate beyond it gives planar rates *and*
    the input-fault flag; below it (the OSR's 20 rad/s lets real fast suspension motion through), TRCTL
    runs."""
    g = CUR.with_(rate_limit=rate_limit)
    step = DriveStep.arc(1.0, 0.1)
    kw = climbing_kw(g, step)
    p = planar_rates(g, step.command())
    for field_, val in (
        ("omega", (0.0, over, kw["omega"][2])),
        ("beta_dot", over),
        ("rho_dot", (0.0, -over)),
    ):
        c = Controller(g)
        ok = drive(c, step, 2, **kw)[-1]
        assert ok.algorithm == Algorithm.ADAPTIVE and not ok.input_fault
        o = c.step(ControllerSample(time=0.25, step=step, **{**kw, field_: val}))
        if over > rate_limit:
            assert o.input_fault and "bad state input" in o.fault and o.algorithm == Algorithm.PLANAR
            np.testing.assert_array_equal(o.theta_dot, p.theta_dot)
        else:
            assert not o.input_fault and o.algorithm == Algorithm.ADAPTIVE


def drive(c: Controller, step: DriveStep | None, n: int, t0: float = 0.0, **kw) -> list:
    return [c.step(ControllerSample(time=t0 + k * 0.125, step=step, **kw)) for k in range(n)]


def climbing_kw(g: RoverGeometry, step: DriveStep) -> dict:
    """A state where TRCTL differs from planar (LF climbing): measured rates given."""
    p = planar_rates(g, step.command())
    return dict(omega=(0.0, -0.01, p.omega_z), beta=0.05, beta_dot=0.004, rho=(0.02, -0.01),
                rho_dot=(0.003, 0.0), steer=tuple(p.psi), current=(0.3,) * 6)  # fmt: skip


@pytest.mark.parametrize("side", [1, -1])
@pytest.mark.parametrize("inside", [False, True])
def test_icr_planar_fallback_at_049_not_051_m_from_a_middle_wheel(side, inside):
    y_m = CUR.Y_om
    for d, want in ((0.49, Algorithm.PLANAR), (0.51, Algorithm.ADAPTIVE)):
        r = side * (y_m - d if inside else y_m + d)
        step = DriveStep.with_radius(r, 1.0)
        c = Controller(CUR)
        o = drive(c, step, 3, **climbing_kw(CUR, step))[-1]
        assert o.algorithm == want and o.telemetry["f_trctl_algorithm"] == int(want)
        p = planar_rates(CUR, step.command())
        if want == Algorithm.PLANAR:
            np.testing.assert_array_equal(o.theta_dot, p.theta_dot)
        else:
            assert np.abs(o.theta_dot - p.theta_dot).max() > 1e-4  # TRCTL really ran
        assert o.telemetry["f_trctl_active"]


@pytest.mark.parametrize("direction", [1, -1])
def test_arc_of_99_mm_is_planar_and_101_mm_adaptive(direction):
    for L, want in ((0.099, Algorithm.PLANAR), (0.101, Algorithm.ADAPTIVE)):
        step = DriveStep.arc(direction * L, 0.01)
        c = Controller(CUR)
        o = drive(c, step, 2, **climbing_kw(CUR, step))[-1]
        assert o.algorithm == want and o.telemetry["f_trctl_algorithm"] == int(want)


def test_turn_in_place_is_planar_and_ends_at_its_heading():
    step = DriveStep.turn_in_place(math.radians(10))
    c = Controller(CUR)
    p = planar_rates(CUR, step.command())
    outs = drive(c, step, 400, **climbing_kw(CUR, step))
    assert all(o.algorithm == Algorithm.PLANAR for o in outs)
    np.testing.assert_array_equal(outs[0].theta_dot, p.theta_dot)
    n_drive = sum(o.driving for o in outs)
    assert outs[-1].step_done and not outs[-1].driving and not outs[-1].theta_dot.any()
    assert n_drive == math.ceil(math.radians(10) / abs(p.omega_z) / 0.125)


def test_trctl_disabled_and_forced_planar_are_flagged():
    step = DriveStep.arc(1.0, 0.1)
    kw = climbing_kw(CUR, step)
    p = planar_rates(CUR, step.command())
    off = drive(Controller(CUR, ControllerParams(trctl_enabled=False)), step, 2, **kw)[-1]
    assert not off.telemetry["f_trctl_active"] and off.algorithm == Algorithm.PLANAR
    np.testing.assert_array_equal(off.theta_dot, p.theta_dot)
    forced = drive(Controller(CUR, ControllerParams(algorithm="planar")), step, 2, **kw)[-1]
    assert forced.telemetry["f_trctl_active"] and forced.telemetry["f_trctl_algorithm"] == 1
    on = drive(Controller(CUR), step, 2, **kw)[-1]
    assert on.telemetry["f_trctl_algorithm"] == 0 and on.telemetry["f_trctl_speed_ratio"] < 1.0


def test_idle_cycles_are_inactive_at_zero_rates_and_record_the_algorithm_in_force():
    """No step: the configured algorithm (PLANAR when forced or TRCTL is off); a done step keeps its
    own (a turn in place is PLANAR) until the step is withdrawn; a rejected step drives nothing."""
    turn = DriveStep.turn_in_place(math.radians(2), 1)
    c = Controller(CUR)
    outs = drive(c, None, 3) + drive(c, turn, 40, t0=1.0) + drive(c, None, 3, t0=7.0)
    idle = [o for o in outs if not o.driving]
    assert len(idle) > 6 and all(not o.active and not o.theta_dot.any() for o in idle)
    assert all(not o.telemetry["f_trctl_active"] and o.telemetry["f_trctl_speed_ratio"] == 0 for o in idle)
    algs = [o.telemetry["f_trctl_algorithm"] for o in outs]
    assert algs[:3] == [int(Algorithm.ADAPTIVE)] * 3
    assert outs[42].step_done and set(algs[3:43]) == {int(Algorithm.PLANAR)}  # the turn, done or not
    assert algs[43:] == [int(Algorithm.ADAPTIVE)] * 3  # withdrawn: the configured algorithm again
    drive(c, turn, 2, t0=8.0)
    bad = drive(c, DriveStep.with_radius(CUR.Y_om, 1.0, 2), 2, t0=9.0)[-1]  # ICR on a middle wheel
    assert bad.input_fault and not bad.driving and bad.algorithm == Algorithm.ADAPTIVE
    for params in (ControllerParams(algorithm="planar"), ControllerParams(trctl_enabled=False)):
        o = drive(Controller(CUR, params), None, 1)[0]
        assert o.algorithm == Algorithm.PLANAR and not o.active


def test_failed_contact_angle_holds_last_good_value_and_sample_goes_planar():
    step = DriveStep.arc(1.0, 0.0)
    kw = climbing_kw(CUR, step)
    c = Controller(CUR)
    good = drive(c, step, 3, **kw)[-1]
    steer = list(kw["steer"])
    steer[0] = math.nan  # LF steering sensor dropout
    bad = c.step(ControllerSample(time=0.375, step=step, **{**kw, "steer": tuple(steer)}))
    t = bad.telemetry
    assert t["f_contact_fail_lf"] and not any(
        t[f"f_contact_fail_{s}"] for s in ("rf", "lm", "rm", "lr", "rr")
    )
    assert t["f_contact_angle_lf"] == good.telemetry["f_contact_angle_lf"]
    assert t["f_rate_fail_lf"] and t["f_input_fault"] and bad.algorithm == Algorithm.PLANAR
    np.testing.assert_array_equal(bad.theta_dot, planar_rates(CUR, step.command()).theta_dot)
    again = c.step(ControllerSample(time=0.5, step=step, **kw))
    assert again.algorithm == Algorithm.ADAPTIVE and not again.input_fault


def test_rates_from_angles_converge_to_the_true_rate_and_measured_rates_win():
    step = DriveStep.arc(5.0)
    c = Controller(CUR, ControllerParams(rate_filter_tau=0.25))
    rate = 0.02
    outs = [c.step(ControllerSample(time=k * 0.125, beta=rate * k * 0.125, rho=(-rate * k * 0.125, 0.0),
                                    step=step)) for k in range(40)]  # fmt: skip
    assert outs[-1].telemetry["f_differential_rate"] == pytest.approx(rate, rel=1e-6)
    assert outs[-1].telemetry["f_bogie_l_rate"] == pytest.approx(-rate, rel=1e-6)
    # after one sample, a first-order filter has covered a = dt / (tau + dt) of the step
    assert outs[1].telemetry["f_differential_rate"] == pytest.approx(rate * 0.125 / 0.375)
    m = c.step(ControllerSample(time=5.0, beta=0.1, beta_dot=-0.3, rho=(0.0, 0.0), step=step))
    assert m.telemetry["f_differential_rate"] == -0.3


def test_repeated_backward_and_gapped_times_are_flagged_and_never_divide_by_zero():
    step = DriveStep.arc(5.0)
    c = Controller(CUR)
    for k in range(8):
        c.step(ControllerSample(time=k * 0.125, beta=0.01 * k, step=step))
    r0 = c._rate_est[0]
    rep = c.step(ControllerSample(time=0.875, beta=0.5, step=step))
    back = c.step(ControllerSample(time=0.5, beta=-0.5, step=step))
    for o in (rep, back):
        assert o.input_fault and o.telemetry["f_differential_rate"] == r0
        assert np.isfinite(o.theta_dot).all()
    odo = c.odometry
    gap = c.step(ControllerSample(time=100.0, beta=0.2, step=step))
    assert gap.input_fault and gap.telemetry["f_differential_rate"] == 0.0
    # the previous command held over the gap, counted for at most max_dt
    assert c.odometry - odo == pytest.approx(abs(back.telemetry["xdot_cmd"]) * c.params.max_dt)
    ok = c.step(ControllerSample(time=100.125, beta=0.2, step=step))
    assert not ok.input_fault


def test_straight_step_ends_at_its_length_with_odometry_from_the_command():
    step = DriveStep.arc(0.5)
    c = Controller(CUR)
    outs = drive(c, step, 120)
    v = CUR.R_w * CUR.theta_dot_max
    n = sum(o.driving for o in outs)
    assert n == math.ceil(0.5 / v / 0.125)
    assert outs[-1].step_done and not outs[-1].theta_dot.any()
    assert outs[-1].telemetry["odometry"] == pytest.approx(n * 0.125 * v)
    assert not any(o.fault_timeout for o in outs)


def test_step_timeout_formula_and_sol_1786_like_fault_stops_the_step():
    step = DriveStep.arc(1.0)
    assert step_timeout(CUR, step, ControllerParams()) == pytest.approx(1.3 * 1.0 / 0.04 / 0.9 + 2.0)
    tight = ControllerParams(timeout=TimeoutParams(expected_speed_ratio=1.0, margin=1.0, pad=0.0))
    # flat ground: speed ratio 1, the step finishes inside even the tightest timeout
    assert not any(o.fault_timeout for o in drive(Controller(CUR, tight), step, 240))
    # climbing state throughout: TRCTL drives slower than planar, the step runs out of time
    c = Controller(CUR, tight)
    outs = drive(c, step, 240, **climbing_kw(CUR, step))
    k = next(i for i, o in enumerate(outs) if o.fault_timeout)
    assert k * 0.125 == pytest.approx(25.0, abs=0.2)
    assert all(o.fault_timeout and not o.theta_dot.any() for o in outs[k:])
    assert outs[k].telemetry["f_fault_timeout"] and not outs[k].telemetry["f_trctl_active"]
    assert outs[-1].telemetry["odometry"] < 1.0
    nxt = c.step(ControllerSample(time=40.0, step=DriveStep.arc(1.0, step_id=1), **climbing_kw(CUR, step)))
    assert not nxt.fault_timeout and nxt.theta_dot.any()


def test_undrivable_step_raises_at_acceptance_and_is_flagged_mid_drive():
    bad = DriveStep.with_radius(CUR.Y_of, 1.0)  # RF would steer 90 deg
    c = Controller(CUR)
    with pytest.raises(ValueError, match="steering"):
        c.start_step(bad)
    o = c.step(ControllerSample(time=0.0, step=bad))
    assert o.input_fault and "command rejected" in o.fault and not o.theta_dot.any()
    o2 = c.step(ControllerSample(time=0.125, step=bad))
    assert o2.input_fault and not o2.theta_dot.any()


def test_pos_mode_integrates_the_commanded_rates():
    step = DriveStep.arc(2.0, 0.3)
    c = Controller(CUR, ControllerParams(control_mode="pos"))
    outs = drive(c, step, 10, **climbing_kw(CUR, step))
    want = sum(o.theta_dot for o in outs[:-1]) * 0.125 + outs[-1].theta_dot * 0.125
    np.testing.assert_allclose(outs[-1].wheel_pos_cmd, want, rtol=1e-12)
    assert outs[-1].telemetry["f_trctl_control_mode"] == int(ControlMode.POS)
    rate = drive(Controller(CUR), step, 2)[-1]
    assert np.isnan(rate.wheel_pos_cmd).all()


def test_world_and_rover_telemetry_modes_fill_one_triple():
    step = DriveStep.arc(1.0)
    kw = dict(omega=(0.01, 0.02, 0.03), yaw=math.pi / 2)
    w = drive(Controller(CUR), step, 1, **kw)[0].telemetry
    # yaw 90 deg: body x is world y, body y is world -x (conventions §10)
    assert (w["f_world_x_rate"], w["f_world_y_rate"], w["f_world_z_rate"]) == pytest.approx(
        (-0.02, 0.01, 0.03)
    )
    assert math.isnan(w["f_rover_x_rate"])
    r = drive(Controller(CUR, ControllerParams(telem_mode="rover")), step, 1, **kw)[0].telemetry
    assert (r["f_rover_x_rate"], r["f_rover_z_rate"]) == (0.01, 0.03) and math.isnan(r["f_world_y_rate"])
    assert r["f_trctl_telem_mode"] == int(TelemMode.ROVER)


def test_record_has_every_schema_field_in_order_with_each_wheel_in_its_column():
    step = DriveStep.arc(1.0, 0.2)
    c = Controller(CUR)
    outs = drive(c, step, 5, **climbing_kw(CUR, step))
    names = [f.name for f in FIELDS]
    assert TELEMETRY_FIELDS == tuple(names) and all(list(o.telemetry) == names for o in outs)
    assert set(RECORD_FIELDS) == set(names)  # the controller fills every field: none is left at its default
    cols = records_to_columns([o.telemetry for o in outs])
    assert cols["f_trctl_active"].dtype == bool and cols["limiting_wheel"].dtype == np.int64
    td = stack_wheels(cols, "f_theta_dot_cmd")
    np.testing.assert_array_equal(td, [o.theta_dot for o in outs])
    np.testing.assert_array_equal(stack_wheels(cols, "steer_cmd"), [o.steer_cmd for o in outs])
    np.testing.assert_allclose(stack_wheels(cols, "f_wheel_rate_cmd"), td * CUR.R_w * 100)
    np.testing.assert_array_equal(stack_wheels(cols, "current"), np.full((5, 6), 0.3))
    # after an internal error the record is still complete and in schema order
    bad = c.step(object())  # type: ignore[arg-type]
    assert c.internal_errors == 1 and list(bad.telemetry) == names and bad.input_fault
    back = records_to_columns([bad.telemetry])
    assert (
        back["step_id"][0] == -1
        and not back["f_trctl_active"][0]
        and (stack_wheels(back, "f_theta_dot_cmd") == 0).all()
    )


def test_scalar_speed_ratio_equals_telemetry_speed_ratio():
    rng = np.random.default_rng(7)
    cmd = rng.uniform(-0.2, 0.2, (3000, 6))
    ref = rng.uniform(-0.2, 0.2, (3000, 6))
    cmd[rng.random(cmd.shape) < 0.1] = 0.0
    ref[rng.random(ref.shape) < 0.1] = 0.0
    cmd[:50] = np.round(cmd[:50], 1)  # ties
    want = speed_ratio(cmd, ref)
    got = np.array([scalar_speed_ratio(list(a), list(b)) for a, b in zip(cmd, ref, strict=True)])
    np.testing.assert_array_equal(got, want)


# ---------------------------------------------------------------------------------------------- property
N_PER_EXAMPLE = 1000


def _expected_faults(g, P, t, om, beta, rho, bdm, rdm, steer, cur, att) -> tuple[np.ndarray, np.ndarray]:
    """Independent, vectorised statement of what must be flagged: (input fault, bad state) per sample.
    A bad state (an input of the kinematics) must never reach TRCTL."""
    time_bad = np.zeros(t.size, dtype=bool)
    t_last = math.nan
    for i, ti in enumerate(t.tolist()):
        if not math.isfinite(ti):
            time_bad[i] = True
            continue
        if math.isfinite(t_last):
            time_bad[i] = ti <= t_last or ti - t_last > P.max_dt
            if ti <= t_last:
                continue
        t_last = ti
    with np.errstate(invalid="ignore"):
        state_ok = (
            np.isfinite(om).all(axis=1)
            & (np.abs(om) <= g.rate_limit).all(axis=1)
            & (np.abs(beta) <= g.beta_limit)
            & (np.abs(rho) <= g.rho_limit).all(axis=1)
            & (np.abs(steer) < math.pi / 2 - 1e-3).all(axis=1)
            & ~((np.abs(bdm) > g.rate_limit) & np.isfinite(bdm))
            & ~((np.abs(rdm) > g.rate_limit) & np.isfinite(rdm)).any(axis=1)
        )
    # NaN means "not measured" (the rate comes from the angles); an infinite measurement is a fault
    other_bad = np.isinf(bdm) | np.isinf(rdm).any(axis=1)
    other_bad |= ~(np.isfinite(cur).all(axis=1) & np.isfinite(att).all(axis=1))
    return time_bad | ~state_ok | other_bad, ~state_ok


@settings(max_examples=100, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**32 - 1),
    preset=st.sampled_from(PRESETS),
    bad=st.sampled_from([0.0, 0.002, 0.02, 0.2]),
    measured=st.booleans(),
    kind=st.sampled_from(["arc", "straight", "turn", "short", "icr"]),
    mode=st.sampled_from(["rate", "pos"]),
)
def test_controller_never_raises_commands_finite_within_cap_and_faults_flagged(
    seed, preset, bad, measured, kind, mode
):
    """100 examples x 1000 samples = 100,000 samples with NaN/inf, out-of-range angles, repeated,
    backward and dropped timestamps."""
    g = RoverGeometry.preset(preset)
    rng = np.random.default_rng(seed)
    P = ControllerParams(control_mode=mode)
    c = Controller(g, P)
    n = N_PER_EXAMPLE
    dt = np.full(n, 0.125)
    dt[rng.random(n) < 0.05] *= rng.integers(2, 4)  # dropped samples
    t = np.cumsum(dt)
    t[rng.random(n) < 0.02] -= rng.choice([0.0, 0.125, 0.5])  # repeated / backward (against the next)
    t[rng.random(n) < 0.005] += 50.0  # glitch forward (gap)
    steps = {
        "arc": DriveStep.arc(3.0, 0.4, 1),
        "straight": DriveStep.arc(-2.0, 0.0, 2),
        "turn": DriveStep.turn_in_place(-0.5, 3),
        "short": DriveStep.arc(0.05, 0.01, 4),
        "icr": DriveStep.with_radius(g.user_wheel_positions[2, 1] - 0.3 * math.copysign(1, g.Y_om), 2.0, 5),
    }
    step = steps[kind]
    c.start_step(step)
    p = planar_rates(g, step.command())
    om = rng.normal(0, 0.05, (n, 3)) + [0, 0, p.omega_z]
    beta = rng.normal(0, 0.1, n)
    rho = rng.normal(0, 0.15, (n, 2))
    bdm = rng.normal(0, 0.05, n) if measured else np.full(n, np.nan)
    rdm = rng.normal(0, 0.05, (n, 2)) if measured else np.full((n, 2), np.nan)
    steer = p.psi + rng.normal(0, 0.01, (n, 6))
    cur = rng.uniform(0, 1, (n, 6))
    att = rng.normal(0, 0.1, (n, 3))
    pool = np.array([np.nan, np.inf, -np.inf, 1e300, -4.0, 3.0])
    for a in (om, beta, rho, bdm, rdm, steer, cur, att, t):
        m = rng.random(a.shape) < bad
        a[m] = rng.choice(pool, m.sum())
    want_fault, state_bad = _expected_faults(g, P, t, om, beta, rho, bdm, rdm, steer, cur, att)
    idle = rng.random(n) < 0.01
    L = [a.tolist() for a in (t, om, beta, rho, bdm, rdm, steer, cur, att)]
    outs = []
    for i in range(n):
        outs.append(c.step(ControllerSample(
            time=L[0][i], omega=L[1][i], roll=L[8][i][0], pitch=L[8][i][1], yaw=L[8][i][2], beta=L[2][i],
            rho=L[3][i], beta_dot=L[4][i], rho_dot=L[5][i], steer=L[6][i], current=L[7][i],
            step=None if idle[i] else step)))  # fmt: skip
    assert c.internal_errors == 0
    td = np.array([o.theta_dot for o in outs])
    assert np.isfinite(td).all() and (np.abs(td) <= g.theta_dot_max).all()
    assert np.isfinite([o.steer_cmd for o in outs]).all()
    if mode == "pos":
        assert np.isfinite([o.wheel_pos_cmd for o in outs]).all()
    cols = records_to_columns([o.telemetry for o in outs])
    flagged = cols["f_input_fault"]
    assert (flagged == np.array([o.input_fault for o in outs])).all()
    assert flagged[want_fault].all()  # every fault flagged
    driving = np.array([o.driving for o in outs])
    assert (cols["f_trctl_algorithm"][state_bad & driving] == int(Algorithm.PLANAR)).all()
    sr = cols["f_trctl_speed_ratio"]
    assert ((sr >= 0) & (sr <= 1)).all()
    for pre in ("f_theta_dot_cmd", "f_contact_angle", "f_wheel_rate_cmd", "f_wheel_rate_ack"):
        assert np.isfinite([cols[f"{pre}_{s}"] for s in ("lf", "lm", "lr", "rf", "rm", "rr")]).all()
    if bad >= 0.02:
        assert flagged.any()


# ---------------------------------------------------------------------------------------------- params
def test_params_toml_round_trip_and_partial_files(tmp_path):
    p = ControllerParams(algorithm="planar", telem_mode="rover", icr_middle_threshold=0.7)
    f = tmp_path / "p.toml"
    p.save(f)
    assert ControllerParams.load(f) == p
    f.write_text("[wheelie]\ngain_rate = 1.5\n")
    q = ControllerParams.load(f)
    assert q.wheelie.gain_rate == 1.5 and q.wheelie.gain_angle == 2.0 and q.icr_middle_threshold == 0.5
    assert q.algorithm == Algorithm.ADAPTIVE and q.timeout == TimeoutParams()


@pytest.mark.parametrize(
    "text, match",
    [
        ("[controller]\nicr_middle_threshold = -0.1\n", "icr_middle_threshold"),
        ("[controller]\nalgorithm = 'fast'\n", "algorithm"),
        ("[controller]\ntrctl_enabled = 1\n", "trctl_enabled"),
        ("[controller]\nmin_arc_lenght = 0.1\n", "unknown key"),
        ("[wheelie]\nrelease_angle = 0.2\nangle_threshold = 0.1\n", "release_angle"),
        ("[timeout]\nexpected_speed_ratio = 0.0\n", "expected_speed_ratio"),
        ("[timeout]\nmargin = nan\n", "margin"),
        ("[drive]\nx = 1\n", "unknown table"),
        ("[controller\n", "not valid TOML"),
    ],
)
def test_bad_parameter_files_name_the_file_and_key(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ValueError, match=match) as e:
        ControllerParams.load(f)
    assert str(f) in str(e.value)


# ---------------------------------------------------------------------------------------------- step cap
def test_step_theta_dot_max_is_honoured_end_to_end():
    """``DriveStep.theta_dot_max`` -> ``DriveCommand`` -> core: the commands, the planar rates of a
    planar step, the timeout and the record all use the step's cap; a cap above the rover's is refused."""
    half = CUR.theta_dot_max / 2
    step = DriveStep.arc(1.0, 0.1, theta_dot_max=half)
    assert step.command().theta_dot_max == half
    kw = climbing_kw(CUR, step)
    outs = drive(Controller(CUR, ControllerParams(wheelie=WheelieParams(enabled=False))), step, 20, **kw)
    td = np.array([o.theta_dot for o in outs])
    assert np.abs(td).max() == pytest.approx(half, rel=1e-12)
    s = RoverState(omega=kw["omega"], beta=kw["beta"], beta_dot=kw["beta_dot"], rho=kw["rho"],
                   rho_dot=kw["rho_dot"], psi=kw["steer"])  # fmt: skip
    ca = contact_angles(CUR, s, step.command(), fallback=0.0)
    np.testing.assert_allclose(td[-1], wheel_rates(CUR, s, ca.eta, step.command()).theta_dot, rtol=1e-12)
    assert outs[-1].telemetry["theta_dot_cap"] == half
    turn = DriveStep.turn_in_place(0.3, theta_dot_max=half)
    o = drive(Controller(CUR), turn, 1)[0]
    np.testing.assert_array_equal(o.theta_dot, planar_rates(CUR, turn.command()).theta_dot)
    assert np.abs(o.theta_dot).max() == pytest.approx(half)
    full = step_timeout(CUR, DriveStep.arc(1.0), ControllerParams())
    slow = step_timeout(CUR, DriveStep.arc(1.0, theta_dot_max=half), ControllerParams())
    assert slow - 2.0 == pytest.approx(2 * (full - 2.0))
    too_fast = DriveStep.arc(1.0, theta_dot_max=2 * CUR.theta_dot_max)
    with pytest.raises(ValueError, match="exceeds the rover's cap"):
        Controller(CUR).start_step(too_fast)
    o = drive(Controller(CUR), too_fast, 1)[0]
    assert o.input_fault and "command rejected" in o.fault and not o.theta_dot.any()
    with pytest.raises(ValueError, match="theta_dot_max"):
        DriveStep.arc(1.0, theta_dot_max=-1.0)


# ---------------------------------------------------------------------------------------------- step clock
def test_stalled_clock_neither_holds_a_step_forever_nor_defeats_the_timeout():
    """Reproducer: time stuck at 5.0 on a 1 m step. The step clock counts cycles x 1/8 s, so on flat
    ground the step ends at its length (odometry from the command held each cycle) and in a climbing
    state, where TRCTL drives slower, the timeout fires at its time in cycles."""
    step = DriveStep.arc(1.0)
    c = Controller(CUR)
    outs = [c.step(ControllerSample(time=5.0, step=step)) for _ in range(1000)]
    n = sum(o.driving for o in outs)
    assert n == math.ceil(1.0 / (CUR.R_w * CUR.theta_dot_max) / 0.125)
    assert outs[-1].step_done and not outs[-1].theta_dot.any()
    assert all(o.input_fault for o in outs[1:])  # the stall is flagged on every repeated sample
    tight = ControllerParams(timeout=TimeoutParams(expected_speed_ratio=1.0, margin=1.0, pad=0.0))
    c = Controller(CUR, tight)
    kw = climbing_kw(CUR, step)
    outs = [c.step(ControllerSample(time=5.0, step=step, **kw)) for _ in range(1000)]
    k = next(i for i, o in enumerate(outs) if o.fault_timeout)
    assert k * 0.125 == pytest.approx(25.0, abs=0.2)
    assert outs[k].telemetry["step_elapsed"] > c.timeout
    assert all(o.fault_timeout and not o.theta_dot.any() for o in outs[k:])


def test_sample_gaps_and_jumps_count_in_full_toward_the_timeout():
    """Reproducer: a 30 s gap between samples added 1 s to the step's elapsed time. Now the step clock
    is max(sample time since the start, cycles x 1/8 s): the gap counts 30 s (and fires a timeout it
    exceeds) while odometry takes at most max_dt of it."""
    step = DriveStep.arc(1.0)  # timeout 38.1 s
    c = Controller(CUR)
    drive(c, step, 8)  # 0 .. 0.875 s
    odo = c.odometry
    o = c.step(ControllerSample(time=30.875, step=step))
    assert o.input_fault and "time gap" in o.fault
    assert o.telemetry["step_elapsed"] == pytest.approx(30.875) and not o.fault_timeout
    assert c.odometry - odo == pytest.approx(CUR.R_w * CUR.theta_dot_max * c.params.max_dt)
    o = c.step(ControllerSample(time=40.0, step=step))
    assert o.fault_timeout and not o.theta_dot.any() and o.telemetry["step_elapsed"] == pytest.approx(40.0)
    # a clock that jumps back keeps counting cycles: the step still ends at its length
    c = Controller(CUR)
    times = [k * 0.125 for k in range(20)] + [k * 0.125 - 100.0 for k in range(20, 400)]
    outs = [c.step(ControllerSample(time=t, step=step)) for t in times]
    assert sum(o.driving for o in outs) == math.ceil(1.0 / (CUR.R_w * CUR.theta_dot_max) / 0.125)


# ---------------------------------------------------------------------------------------------- rate filter
def test_one_absurd_measured_rate_does_not_latch_the_rate_filter():
    """Reproducer: a single beta_dot = 1e308 then clean input gave 1,748 faulty planar samples. Now an
    input beyond the rate limit faults its own sample and never enters the filter state: the next
    clean sample drives TRCTL (bound: 0 samples after a measured spike, 1 after an angle spike, the
    jump back)."""
    step = DriveStep.arc(5.0)
    for spike in ({"beta_dot": 1e308}, {"beta_dot": -3.0}, {"rho_dot": (1e300, math.nan)}):
        c = Controller(CUR)
        kw = dict(step=step, current=(0.3,) * 6)
        outs = [
            c.step(ControllerSample(time=k * 0.125, beta=0.01 * math.sin(k / 5), **kw)) for k in range(20)
        ]
        bad = c.step(ControllerSample(time=20 * 0.125, beta=0.01 * math.sin(4.0), **spike, **kw))
        assert bad.input_fault and bad.algorithm == Algorithm.PLANAR
        after = [c.step(ControllerSample(time=k * 0.125, beta=0.01 * math.sin(k / 5), **kw))
                 for k in range(21, 60)]  # fmt: skip
        assert not any(o.input_fault for o in outs + after)
        assert all(o.algorithm == Algorithm.ADAPTIVE for o in after)
        assert max(abs(v) for v in c._rate_est) <= CUR.rate_limit
    # an angle spike (a jump implying a rate beyond the limit): its sample and the jump back only
    c = Controller(CUR)
    betas = [0.0] * 10 + [0.4] + [0.0] * 20
    outs = [c.step(ControllerSample(time=k * 0.125, beta=b, step=step)) for k, b in enumerate(betas)]
    assert [k for k, o in enumerate(outs) if o.input_fault] == [10, 11]
    assert max(abs(v) for v in c._rate_est) <= CUR.rate_limit


# ---------------------------------------------------------------------------------------------- wheelie
def _lm_wheelie_kw(g: RoverGeometry, step: DriveStep) -> dict:
    """LM lifted and rising (a wheelie by the paper's rule): bogie 8 deg rising at 4 deg/s, LM at 0.03 A."""
    p = planar_rates(g, step.command())
    cur = [0.3] * 6
    cur[2] = 0.03
    return dict(rho=(math.radians(8), 0.0), rho_dot=(math.radians(4), 0.0), current=tuple(cur),
                steer=tuple(p.psi))  # fmt: skip


@pytest.mark.parametrize("step", [DriveStep.turn_in_place(0.5), DriveStep.arc(0.08, 0.05)])
def test_no_wheelie_correction_on_steps_trctl_does_not_drive_and_telemetry_says_so(step):
    """Reproducer: a turn in place and an 8 cm arc (planar by the paper's rules) had LR slowed by a
    wheelie correction while telemetry said PLANAR. Wheelie suppression is part of TRCTL: a PLANAR
    sample commands exactly the planar rates, f_wheelie_* stay false, and the lifted wheel is
    reported (wheel_lifted_lm)."""
    c = Controller(CUR)
    outs = drive(c, step, 4, **_lm_wheelie_kw(CUR, step))
    p = planar_rates(CUR, step.command())
    for o in outs:
        assert o.algorithm == Algorithm.PLANAR
        np.testing.assert_array_equal(o.theta_dot, p.theta_dot)
        assert not any(o.telemetry[f"f_wheelie_{w}"] for w in ("lm", "lr", "rm", "rr"))
        assert o.telemetry["wheel_lifted_lm"] and not o.telemetry["wheel_lifted_lr"]
    # the same state on an adaptive step is corrected and flagged
    arc = DriveStep.arc(2.0, 0.05)
    o = drive(Controller(CUR), arc, 4, **_lm_wheelie_kw(CUR, arc))[-1]
    assert (
        o.algorithm == Algorithm.ADAPTIVE and o.telemetry["f_wheelie_lm"] and o.telemetry["wheel_lifted_lm"]
    )


@pytest.mark.parametrize("preset", ["curiosity", "osr"])
def test_rear_wheel_lifted_on_a_steady_bogie_is_reported_though_not_corrected(preset):
    """Reproducer: LR at 0.05 A with the bogie at -18 deg for the whole drive was never flagged (the
    bogie rate stays under the 1 deg/s onset). It is reported as suspected lifted on every driven
    sample; the wheelie rule (rightly) does not correct it, and trctl info counts it."""
    from trctl.analysis.summary import format_summary, summarize

    g = RoverGeometry.preset(preset)
    step = DriveStep.arc(2.0)
    cur = [0.3] * 6
    rho = (math.radians(-18), 0.0)
    lr = 4
    if g.reversed:  # the bogie leads, rho of opposite sign: the left bogie's outer wheel is LF (§9)
        rho, lr = (math.radians(18), 0.0), 0
    cur[lr] = 0.05
    ref = drive(Controller(g, ControllerParams(wheelie=WheelieParams(enabled=False))), step, 40,
                rho=rho, current=tuple(cur))  # fmt: skip
    outs = drive(Controller(g), step, 40, rho=rho, current=tuple(cur))
    assert all(o.telemetry["wheel_lifted_lr"] for o in outs) and all(
        o.telemetry["wheel_lifted_lr"] for o in ref
    )
    others = ("wheel_lifted_lm", "wheel_lifted_rm", "wheel_lifted_rr", "f_wheelie_lr")
    assert not any(o.telemetry[k] for o in outs for k in others)
    np.testing.assert_array_equal([o.theta_dot for o in outs], [o.theta_dot for o in ref])
    idle = drive(Controller(g), None, 3, rho=rho, current=tuple(cur))
    assert not any(o.telemetry["wheel_lifted_lr"] for o in idle)  # not driving: current is no evidence
    s = summarize(records_to_columns([o.telemetry for o in outs + idle]))
    assert s["lifted_wheels"]["LR"] == {"samples": 40, "seconds": 5.0}
    assert "lifted (suspected)" in format_summary(s)


# ---------------------------------------------------------------------------------------------- speed ratio
def test_speed_ratio_never_counts_a_wheel_commanded_backwards_as_progress():
    """Reproducer: ratios on magnitudes counted RF -0.038 against planar +0.16 as +0.24."""
    planar = [0.16] * 6
    cmd = [-0.04, -0.038, -0.05, -0.06, 0.16, 0.16]  # RF slowest, dropped; three of five backwards
    assert scalar_speed_ratio(cmd, planar) == pytest.approx(-0.25)
    assert speed_ratio(np.array([cmd]), np.array([planar]))[0] == pytest.approx(-0.25)
    assert scalar_speed_ratio([abs(v) for v in cmd], planar) == pytest.approx(0.375)  # the old answer
    one = [0.15, -0.038, 0.16, 0.16, 0.16, 0.16]
    assert scalar_speed_ratio(one, planar) == pytest.approx(1.0)  # RF dropped as slowest
    # in reverse, a wheel commanded forward is the one going backwards
    assert scalar_speed_ratio([-v for v in cmd], [-v for v in planar]) == pytest.approx(-0.25)


# ---------------------------------------------------------------------------------------------- rate change
def test_optional_rate_change_bound_smooths_adaptive_planar_switches_but_never_a_stop():
    """Reproducer: an ADAPTIVE -> PLANAR -> ADAPTIVE switch (one bad sample) moved a wheel by ~70 % of
    the cap in consecutive cycles. Off by default (the commands equal the core's); with
    ``max_wheel_accel`` every driven change is at most max_wheel_accel x control_period, the six wheels
    and the body motion blended by one factor, flagged; a stop is never slowed."""
    step = DriveStep.arc(1.0, 0.3)
    kw = dict(climbing_kw(CUR, step), rho=(0.3, -0.3), beta=0.2)
    bad = dict(kw, beta=math.nan)
    seq = [kw] * 6 + [bad] + [kw] * 6

    def run(params):
        c = Controller(CUR, params)
        return [c.step(ControllerSample(time=k * 0.125, step=step, **s)) for k, s in enumerate(seq)]

    free = run(ControllerParams())
    jump = np.abs(np.diff([o.theta_dot for o in free], axis=0)).max()
    assert free[6].algorithm == Algorithm.PLANAR and jump > 0.02
    assert not any(o.telemetry["rate_change_limited"] for o in free)
    acc = 0.08  # rad/s^2: 0.01 rad/s a cycle
    lim = run(ControllerParams(max_wheel_accel=acc))
    td = np.array([np.zeros(6)] + [o.theta_dot for o in lim])
    assert np.abs(np.diff(td, axis=0)).max() <= acc * 0.125 * (1 + 1e-12)
    assert any(o.telemetry["rate_change_limited"] for o in lim)
    assert np.abs(td).max() <= CUR.theta_dot_max
    # blended by one factor: each change is proportional to the unbounded one from the same start
    k = next(i for i, o in enumerate(lim) if o.telemetry["rate_change_limited"] and i > 0)
    c = Controller(CUR, ControllerParams(max_wheel_accel=acc))
    for i, s in enumerate(seq[:k]):
        c.step(ControllerSample(time=i * 0.125, step=step, **s))
    prev = c._td_prev
    free_k = Controller(CUR, ControllerParams())
    target = [
        free_k.step(ControllerSample(time=i * 0.125, step=step, **s)) for i, s in enumerate(seq[: k + 1])
    ]
    d, d_free = lim[k].theta_dot - prev, target[-1].theta_dot - prev
    np.testing.assert_allclose(np.cross(d[:3], d_free[:3]), 0.0, atol=1e-12)
    # a withdrawn step stops at once
    c = Controller(CUR, ControllerParams(max_wheel_accel=acc))
    outs = [c.step(ControllerSample(time=i * 0.125, step=step, **kw)) for i in range(40)]
    assert np.abs(outs[-1].theta_dot).max() > 0.05
    stop = c.step(ControllerSample(time=5.0, step=None, **kw))
    assert not stop.theta_dot.any()


# ---------------------------------------------------------------------------------------------- telemetry
def test_record_carries_the_step_length_heading_elapsed_time_and_cap():
    step = DriveStep.arc(-1.5, 0.2, step_id=7)
    c = Controller(CUR)
    outs = drive(c, None, 2) + drive(c, step, 5, t0=0.25)
    for o in outs[:2]:
        t = o.telemetry
        assert math.isnan(t["step_length"]) and math.isnan(t["step_delta_heading"]) and t["step_id"] == -1
    for i, o in enumerate(outs[2:]):
        t = o.telemetry
        assert (t["step_length"], t["step_delta_heading"], t["step_id"]) == (-1.5, 0.2, 7)
        assert t["step_elapsed"] == pytest.approx(i * 0.125) and t["theta_dot_cap"] == CUR.theta_dot_max


# ---------------------------------------------------------------------------------------------- bounds
def _num_specs():
    for table, cls in (
        ("controller", ControllerParams),
        ("wheelie", WheelieParams),
        ("timeout", TimeoutParams),
        ("torque_feedback", TorqueFeedbackParams),
    ):
        for key, (kind, lo, lo_open, hi) in cls._SPEC.items():
            if kind == "num":
                yield table, key, lo, lo_open, hi


@pytest.mark.parametrize("table, key, lo, lo_open, hi", list(_num_specs()))
def test_every_parameter_has_finite_plausibility_bounds_named_in_the_error(
    tmp_path, table, key, lo, lo_open, hi
):
    """Reproducer (#7): theta_dot-like values of 1e300 were accepted. Every numeric parameter has a
    finite range; beyond it, and for a 400-digit integer, the error names the file and key."""
    assert math.isfinite(hi) and hi < 1e6
    f = tmp_path / "p.toml"
    for bad in ("1e300", "-1e300", "1" + "0" * 400, str(hi * 1.01 + 1e-9), str(lo - 1e-3 * (1 + abs(lo)))):
        f.write_text(f"[{table}]\n{key} = {bad}\n")
        with pytest.raises(ValueError, match=key) as e:
            ControllerParams.load(f)
        assert str(f) in str(e.value)
    if lo_open:
        f.write_text(f"[{table}]\n{key} = {lo}\n")
        with pytest.raises(ValueError, match=key):
            ControllerParams.load(f)


def test_max_dt_shorter_than_the_control_period_is_refused():
    with pytest.raises(ValueError, match="max_dt"):
        ControllerParams(max_dt=0.05)
    assert ControllerParams(max_dt=0.05, control_period=0.02).max_dt == 0.05


def test_an_arc_too_tight_for_o_to_move_is_rejected_not_timed_out_at_infinity():
    """A length of 5e-324 m over 1 rad is a radius at which O does not move: the step is refused at
    acceptance (its timeout would be length / 0), flagged through ``sample.step``."""
    c = Controller(CUR)
    with pytest.raises(ValueError, match="too small to drive"):
        c.start_step(DriveStep(5e-324, 1.0))
    out = c.step(ControllerSample(time=0.0, step=DriveStep(5e-324, 1.0)))
    assert out.input_fault and not out.driving and np.all(out.theta_dot == 0.0)
