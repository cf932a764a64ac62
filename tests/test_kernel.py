"""The compiled kernel and the numpy reference are the same algorithm: they agree to 1e-12."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from trctl import DriveCommand, RoverGeometry, RoverState, planar_rates
from trctl.core.contact import _contact_internal, _contact_numpy
from trctl.core.rates import _rates_block, _rates_kernel


def wild_state(rng: np.random.Generator, n: int, psi: np.ndarray, k: float) -> RoverState:
    """Random states with some NaN/inf and out-of-range entries sprinkled in."""
    d = dict(
        omega=rng.normal(0, 0.01 * k, (n, 3)),
        beta=rng.uniform(-0.9, 0.9, n),
        beta_dot=rng.normal(0, 0.01 * k, n),
        rho=rng.uniform(-0.9, 0.9, (n, 2)),
        rho_dot=rng.normal(0, 0.01 * k, (n, 2)),
        psi=psi + rng.normal(0, 0.05, (n, 6)),
    )
    for a in d.values():
        flat = a.reshape(-1)
        idx = rng.choice(flat.size, size=max(1, flat.size // 200), replace=False)
        flat[idx] = rng.choice([np.nan, np.inf, -np.inf, 3.0], size=idx.size)
    return RoverState(**d)


@given(
    st.sampled_from(["curiosity", "perseverance", "osr"]),
    st.sampled_from([math.inf, 3.0, -1.5, 8.0, -30.0]),
    st.sampled_from([1, -1]),
    st.integers(0, 2**32 - 1),
)
def test_kernel_matches_numpy_reference(preset, radius, direction, seed):
    g = RoverGeometry.preset(preset)
    cmd = DriveCommand(radius, direction)
    rng = np.random.default_rng(seed)
    p = planar_rates(g, cmd)
    s = wild_state(rng, 300, p.psi, g.R_w * g.theta_dot_max / 0.04)
    v = np.zeros((s.n, 3))
    v[:, 0] = p.xdot
    v[::17] = np.nan
    fb = rng.normal(0, 0.1, (s.n, 6))
    a = _contact_internal(g, s, v, fb, 1e-4)
    b = _contact_numpy(g, s, v, fb, 1e-4)
    np.testing.assert_array_equal(a.failed, b.failed)
    np.testing.assert_allclose(a.eta, b.eta, rtol=0, atol=1e-12)
    eta = a.eta.copy()
    eta[::23, 1] = np.nan
    x = _rates_kernel(g, s, eta, cmd)
    y = _rates_block(g, s, eta, cmd)
    for f in ("failed", "fallback", "scaled", "limiting_wheel"):
        np.testing.assert_array_equal(getattr(x, f), getattr(y, f), err_msg=f)
    for f in ("theta_dot", "xdot", "zdot", "omega_z"):
        np.testing.assert_allclose(getattr(x, f), getattr(y, f), rtol=0, atol=1e-12, err_msg=f)
