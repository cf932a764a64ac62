"""The measured-velocity estimator (trctl.control.velocity): gyro hold, latency, staleness, bad fixes."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from trctl.control.velocity import VelocityEstimator, rotate_back
from trctl.core.rotations import rotation_zyx


def test_held_world_velocity_turns_backwards_in_a_yawing_body():
    e = VelocityEstimator(max_age=5.0)
    wz = 0.2
    e.gyro(0.0, (0, 0, wz))
    assert e.fix(0.0, (0.05, 0.0, 0.0))
    for k in range(1, 17):
        e.gyro(0.125 * k, (0, 0, wz))
    v = e.estimate(2.0)
    a = wz * 2.0  # the body yawed right by a; a world-fixed vector turns left in body axes
    assert np.allclose(v, (0.05 * math.cos(a), -0.05 * math.sin(a), 0.0), atol=1e-15)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.floats(0.01, 2.0),
)
def test_rotate_back_is_the_transpose_of_the_body_rotation(w, v, dt):
    """For a constant rate the body turns by exp(omega dt); a world-fixed vector is R^T v."""
    wv = np.array(w) * dt
    th = np.linalg.norm(wv)
    K = np.array([[0, -wv[2], wv[1]], [wv[2], 0, -wv[0]], [-wv[1], wv[0], 0]])
    R = np.eye(3) if th == 0 else np.eye(3) + math.sin(th) / th * K + (1 - math.cos(th)) / th**2 * K @ K
    assert np.allclose(rotate_back(v, w, dt), R.T @ np.array(v), atol=1e-12)


def test_a_late_fix_equals_the_same_fix_on_time_carried_forward():
    rates = [(0.01 * k, -0.02, 0.1) for k in range(20)]
    on_time, late = VelocityEstimator(3.0), VelocityEstimator(3.0)
    on_time.gyro(0.0, rates[0])
    late.gyro(0.0, rates[0])
    on_time.fix(0.0, (0.04, 0.001, -0.002))
    for k in range(1, 20):
        on_time.gyro(0.125 * k, rates[k])
        late.gyro(0.125 * k, rates[k])
    late.fix(0.0, (0.04, 0.001, -0.002))  # arrives 2.375 s after capture
    assert np.allclose(on_time.estimate(2.375), late.estimate(2.375), atol=1e-15)


def test_stale_bad_and_out_of_order_fixes():
    e = VelocityEstimator(max_age=1.0)
    assert e.estimate(0.0) is None
    e.gyro(0.0, (0, 0, 0))
    e.gyro(1.0, (0, 0, 0))
    assert e.fix(0.5, (0.04, 0, 0))
    assert e.estimate(1.5) is not None and e.estimate(1.51) is None
    assert not e.fix(0.4, (0.04, 0, 0))  # older than the last fix
    assert not e.fix(0.7, (math.nan, 0, 0))
    assert not e.fix(5.0, (0.04, 0, 0))  # captured after the last gyro sample
    assert e.rejected == 3


def test_attitude_change_over_a_climb_matches_the_rotation_matrices():
    """Pitching up by 0.3 rad about body y under a world-horizontal velocity: the body sees the
    velocity pointing down-forward, as R_bd^T of conventions §10 says."""
    e = VelocityEstimator(10.0)
    e.gyro(0.0, (0, 0.3, 0))
    e.fix(0.0, (0.05, 0, 0))
    e.gyro(1.0, (0, 0.3, 0))
    R = rotation_zyx(np.zeros(1), np.array([0.3]), np.zeros(1))[0]
    assert np.allclose(e.estimate(1.0), R.T @ np.array([0.05, 0, 0]), atol=1e-15)
