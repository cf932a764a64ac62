"""SampleSolver (the one-sample path of the 8 Hz loop) gives exactly what the batch functions give."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from trctl import DriveCommand, RoverGeometry, RoverState, contact_angles, planar_rates, wheel_rates
from trctl.core import frames as _frame
from trctl.core.contact import input_valid
from trctl.core.sample import SampleSolver


def corrupt(rng, a):
    a = np.array(a, dtype=float)
    if rng.random() < 0.3:
        flat = a.reshape(-1)
        flat[rng.integers(flat.size)] = rng.choice([np.nan, np.inf, -np.inf, 5.0, 1e308])
    return a


@given(
    st.sampled_from(["curiosity", "perseverance", "osr"]),
    st.sampled_from([math.inf, 4.0, -2.5, 12.0, 0.0]),
    st.sampled_from([1, -1]),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_sample_solver_equals_batch_functions(preset, radius, direction, rates, seed):
    g = RoverGeometry.preset(preset)
    cmd = DriveCommand(radius, direction)
    rng = np.random.default_rng(seed)
    k = g.R_w * g.theta_dot_max / 0.04
    solver, twin = SampleSolver(g), SampleSolver(g)  # twin: the list form, on its own buffers
    p = planar_rates(g, cmd)
    for _ in range(20):
        f = dict(
            omega=corrupt(rng, rng.normal(0, 0.01 * k, 3)),
            beta=corrupt(rng, rng.uniform(-0.3, 0.3)),
            beta_dot=corrupt(rng, rng.normal(0, 0.01 * k)),
            rho=corrupt(rng, rng.uniform(-0.3, 0.3, 2)),
            rho_dot=corrupt(rng, rng.normal(0, 0.01 * k, 2)),
            psi=corrupt(rng, p.psi + rng.normal(0, 0.01, 6)),
        )
        fb = corrupt(rng, rng.normal(0, 0.1, 6))
        res = solver.solve(cmd, f["omega"], float(f["beta"]), float(f["beta_dot"]), f["rho"], f["rho_dot"],
                           f["psi"], fb, rates=rates)  # fmt: skip
        lf, lb = twin.solve_lists(cmd, f["omega"], float(f["beta"]), float(f["beta_dot"]), f["rho"],
                                  f["rho_dot"], f["psi"], fb, rates)  # fmt: skip
        np.testing.assert_array_equal(lf, [*res.eta.tolist(), *res.theta_dot.tolist(), res.xdot, res.zdot,
                                           res.omega_z, float(res.limiting_wheel)])  # fmt: skip
        assert type(lf) is list and type(lb) is list
        assert lb == [*res.contact_failed.tolist(), *res.inputs_valid.tolist(), *res.rate_failed.tolist(),
                      res.fallback, res.scaled]  # fmt: skip
        s = RoverState(**f)
        ca = contact_angles(g, s, cmd, fallback=fb)
        np.testing.assert_array_equal(res.eta, ca.eta)  # one sample in: no sample axis out
        np.testing.assert_array_equal(res.contact_failed, ca.failed)
        valid = _frame.wheels_out(g, input_valid(g, _frame.state_in(g, s))[0], odd=False)
        np.testing.assert_array_equal(res.inputs_valid, valid)
        if rates:
            w = wheel_rates(g, s, ca.eta, cmd)
            np.testing.assert_array_equal(res.theta_dot, w.theta_dot)
            assert (res.xdot, res.zdot, res.omega_z) == (w.xdot, w.zdot, w.omega_z)
            assert res.limiting_wheel == w.limiting_wheel
            np.testing.assert_array_equal(res.rate_failed, w.failed)
            assert (res.fallback, res.scaled) == (w.fallback, w.scaled)
        else:
            np.testing.assert_array_equal(res.theta_dot, p.theta_dot)
            assert res.fallback and not res.rate_failed.any()


def test_idle_sample_estimates_nothing_but_reports_validity():
    g = RoverGeometry.preset("curiosity")
    res = SampleSolver(g).solve(None, [0, 0, 0], 0.0, 0.0, [0.0, np.nan], [0, 0], np.zeros(6),
                                [0.1, np.nan, 0, 0, 0, 0])  # fmt: skip
    np.testing.assert_array_equal(res.eta, [0.1, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(res.inputs_valid, [True, True, True, False, True, False])
    assert not res.contact_failed.any() and not res.theta_dot.any() and res.limiting_wheel == -1


@pytest.mark.parametrize("preset", ["curiosity", "osr"])
def test_solver_reuses_no_state_between_samples(preset):
    """A bad sample must not leave anything behind for the next one (the arrays are reused)."""
    g = RoverGeometry.preset(preset)
    cmd = DriveCommand(math.inf, 1)
    solver = SampleSolver(g)
    good = ([0.0, 0.01, 0.0], 0.02, 0.001, [0.01, -0.01], [0.0, 0.0], np.zeros(6), np.zeros(6))
    a = solver.solve(cmd, *good)
    solver.solve(cmd, [np.nan] * 3, np.inf, np.nan, [9.0, 9.0], [np.nan] * 2, [2.0] * 6, [np.nan] * 6)
    b = solver.solve(cmd, *good)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
