"""Torque-feedback TRCTL (Sec. 7.1) and contact angles from a measured velocity: the guarantees of
TRCTL kept (cap, finite output, fallbacks, flags), zero gain equal to TRCTL, truth in -> ideal angles."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trctl import DriveStep, RoverGeometry
from trctl.control.controller import Controller, ControllerSample
from trctl.control.params import ControllerParams, TorqueFeedbackParams, Variant, VelocitySource
from trctl.control.torque_feedback import measured_torque

CUR = RoverGeometry.preset("curiosity")
WHEELS = ("lf", "rf", "lm", "rm", "lr", "rr")


def _samples(n=120, seed=0, step=None):
    rng = np.random.default_rng(seed)
    step = step or DriveStep(3.0, 0.2)
    out = []
    for k in range(n):
        t = 0.125 * k
        out.append(
            ControllerSample(
                time=t, omega=tuple(rng.normal(0, 0.01, 3)), roll=0.05 * math.sin(0.1 * t),
                pitch=0.1 * math.sin(0.07 * t), beta=0.05 * math.sin(0.3 * t),
                rho=(0.08 * math.sin(0.4 * t), 0.06 * math.cos(0.35 * t)), steer=(0.0,) * 6,
                current=tuple(rng.uniform(-0.2, 1.5, 6)), step=step,
            )
        )  # fmt: skip
    return out


def _tf_params(**kw):
    return ControllerParams(variant=Variant.TORQUE_FEEDBACK, torque_feedback=TorqueFeedbackParams(**kw))


def _run(params, samples):
    c = Controller(CUR, params)
    return [c.step(s) for s in samples]


def test_zero_gain_equals_trctl_exactly():
    s = _samples()
    base = _run(ControllerParams(), s)
    tf = _run(_tf_params(gain=0.0), s)
    for a, b in zip(base, tf, strict=True):
        assert np.array_equal(a.theta_dot, b.theta_dot)
        assert a.algorithm == b.algorithm
    assert tf[-1].telemetry["f_trctl_variant"] == 1 and base[-1].telemetry["f_trctl_variant"] == 0


def test_feedback_moves_the_commands_within_the_cap_and_the_rolling_sense():
    s = _samples(seed=2)
    base = _run(ControllerParams(), s)
    tf = _run(_tf_params(gain=2.0, max_correction=0.3, filter_tau=0.0), s)
    moved = 0
    for a, b in zip(base, tf, strict=True):
        assert np.isfinite(b.theta_dot).all()
        assert np.abs(b.theta_dot).max() <= CUR.theta_dot_max * (1 + 1e-12)
        assert not ((np.sign(b.theta_dot) * np.sign(a.theta_dot)) < 0).any()
        moved += not np.array_equal(a.theta_dot, b.theta_dot)
    assert moved > len(s) // 2
    rec = tf[-1].telemetry
    desired = [rec[f"f_torque_desired_{w}"] for w in WHEELS]
    assert all(math.isfinite(x) for x in desired)


def test_a_failed_current_sensor_turns_the_feedback_off_and_is_flagged():
    s = [replace(x, current=(0.5, math.nan, 0.5, 0.5, 0.5, 0.5)) for x in _samples(40)]
    base = _run(ControllerParams(), s)
    tf = _run(_tf_params(gain=2.0, filter_tau=0.0), s)
    for a, b in zip(base, tf, strict=True):
        assert np.array_equal(a.theta_dot, b.theta_dot)
        if b.driving:
            assert b.telemetry["f_torque_feedback_fail"]
            assert b.input_fault


def test_planar_steps_are_not_corrected():
    step = DriveStep.turn_in_place(0.5)
    s = _samples(40, step=step)
    base = _run(ControllerParams(), s)
    tf = _run(_tf_params(gain=5.0, filter_tau=0.0), s)
    for a, b in zip(base, tf, strict=True):
        assert np.array_equal(a.theta_dot, b.theta_dot)


_num = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(
        st.tuples(_num, _num, _num, _num, st.lists(_num, min_size=6, max_size=6)), min_size=1, max_size=12
    ),
    st.floats(0.0, 20.0),
)
def test_never_non_finite_or_over_the_cap_on_any_input(rows, gain):
    c = Controller(CUR, _tf_params(gain=gain, filter_tau=0.0))
    step = DriveStep(2.0, 0.1)
    for k, (beta, r1, pitch, w, cur) in enumerate(rows):
        out = c.step(
            ControllerSample(time=0.125 * k, omega=(w, 0.0, 0.0), beta=beta, rho=(r1, 0.0), pitch=pitch,
                             current=tuple(cur), step=step)
        )  # fmt: skip
        assert np.isfinite(out.theta_dot).all()
        assert np.abs(out.theta_dot).max() <= CUR.theta_dot_max * (1 + 1e-12)


def test_measured_torque_inverts_the_testbeds_signed_current_model():
    pytest.importorskip("mujoco")
    from trctl.sim.mujoco import PlantConfig

    cfg = PlantConfig.preset("scarecrow")
    tau = np.array([-30.0, -1.0, 0.0, 2.0, 15.0, 60.0])
    cur = cfg.current(tau)
    k = cfg.motor_kt * cfg.gear_ratio * cfg.gear_efficiency
    assert np.allclose(measured_torque(cur.tolist(), k, cfg.no_load_current), tau, atol=1e-9)


def test_measured_velocity_equal_to_the_truth_gives_the_ideal_contact_angles():
    from trctl import DriveCommand
    from trctl import terrain as T
    from trctl.sim.kinematic import simulate

    run = simulate(CUR, T.make("dome", geom=CUR), DriveCommand(math.inf, 1), distance=1.6, spacing=2e-3)
    p = ControllerParams(velocity_source=VelocitySource.MEASURED, velocity_max_age=10.0)
    c = Controller(CUR, p)
    step = DriveStep(5.0, 0.0)
    st_ = run.state
    etas, used = [], []
    for k in range(run.n):
        t = float(run.t[k])
        out = c.step(
            ControllerSample(
                time=t, omega=tuple(st_.omega[k]), roll=float(run.roll[k]), pitch=float(run.pitch[k]),
                yaw=float(run.yaw[k]), beta=float(st_.beta[k]), rho=tuple(st_.rho[k]),
                beta_dot=float(st_.beta_dot[k]), rho_dot=tuple(st_.rho_dot[k]), steer=tuple(st_.psi[k]),
                step=step, velocity_fix=(t, *map(float, run.v_body[k])),
            )
        )  # fmt: skip
        etas.append([out.telemetry[f"f_contact_angle_{w}"] for w in WHEELS])
        used.append(out.telemetry["f_velocity_source"] == 1)
    eta = np.array(etas)
    # the paper's contact definition (b), away from the dome's edge (as the Sec. 2.8 check does)
    ok = run.smooth & (run.edge_distance > 0.03) & ~run.lifted.any(axis=1) & np.array(used)
    assert ok.sum() > 0.7 * run.n
    assert np.nanmax(np.abs(eta[ok] - run.eta_paper[ok])) <= 1e-6
    assert np.nanmax(np.abs(run.eta_paper[ok])) > 0.3  # the dome's signature is there


def test_a_stale_measured_velocity_falls_back_to_eq_10():
    p = ControllerParams(velocity_source=VelocitySource.MEASURED, velocity_max_age=0.5)
    c = Controller(CUR, p)
    step = DriveStep(2.0, 0.0)
    src = []
    for k in range(20):
        fix = (0.0, 0.04, 0.0, 0.0) if k == 0 else None
        out = c.step(ControllerSample(time=0.125 * k, step=step, velocity_fix=fix))
        src.append(out.telemetry["f_velocity_source"])
    assert src[1] == 1 and src[4] == 1 and src[5] == 0 and src[-1] == 0


def test_a_current_sensor_failing_mid_step_stops_the_correction_at_once():
    s = _samples(60, seed=4)
    bad = [replace(x, current=(0.5, math.nan, 0.5, 0.5, 0.5, 0.5)) if k >= 30 else x for k, x in enumerate(s)]
    base = _run(ControllerParams(), bad)
    tf = _run(_tf_params(gain=2.0, filter_tau=0.5), bad)
    assert any(not np.array_equal(a.theta_dot, b.theta_dot) for a, b in zip(base[:30], tf[:30], strict=True))
    for a, b in zip(base[30:], tf[30:], strict=True):
        assert np.array_equal(a.theta_dot, b.theta_dot)
