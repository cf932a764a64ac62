"""The compiled kernels and the numpy reference are the same algorithm: they agree to 1e-12, flags
exactly; the kernels' polynomial sin, cos and atan keep their stated error bound."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numba import njit

from trctl import DriveCommand, RoverGeometry, RoverState, contact_angles, planar_rates, wheel_rates
from trctl.core import _kernel
from trctl.core.contact import ContactAngles, _contact_internal, _contact_numpy
from trctl.core.rates import WheelRates, _rates_block, _rates_kernel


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


@njit
def _poly(x):
    s = np.empty_like(x)
    c = np.empty_like(x)
    a = np.empty_like(x)
    for i in range(x.size):
        s[i], c[i] = _kernel.sincos(x[i])
        a[i] = _kernel.atan(x[i])
    return s, c, a


def test_polynomial_sin_cos_atan_within_their_stated_bound():
    """The kernels' branch-free sin/cos stay within 2.3e-16 of numpy's for |x| <= 1e5 (the kernels see
    |x| < 2) and within 2 ulp for |x| <= 4; atan within 2 ulp for any x, infinities and NaN included."""
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.uniform(-4, 4, 200_000), rng.uniform(-1e5, 1e5, 20_000),
                        np.arange(-8, 9) * math.pi / 4, [0.0, -0.0, 1e-300, 5e-324]])  # fmt: skip
    s, c, _ = _poly(x)
    for got, want in ((s, np.sin(x)), (c, np.cos(x))):
        err = np.abs(got - want)
        assert err.max() <= 2.3e-16
        near = slice(0, 200_000)  # |x| <= 4, as the kernels use them: also within 2 ulp
        assert (err[near] <= 2 * np.spacing(np.abs(want[near]))).all()
    wide = rng.choice([-1, 1], 20_000) * 10 ** rng.uniform(-300, 300, 20_000)
    t = np.concatenate(
        [rng.uniform(-10, 10, 200_000), wide, [0.4375, 0.6875, 1.1875, 2.4375, -0.0, np.inf, -np.inf]]
    )
    _, _, a = _poly(t)
    want = np.arctan(t)
    assert (np.abs(a - want) <= 2 * np.spacing(np.abs(want))).all()
    assert np.isnan(_poly(np.array([np.nan]))[2][0])


@pytest.mark.parametrize("preset", ["curiosity", "osr"])
def test_out_arrays_receive_the_same_results(preset):
    """``out=`` writes exactly what the allocating call returns, reversed rovers included; a wrong
    shape or dtype is refused with a one-line error."""
    g = RoverGeometry.preset(preset)
    cmd = DriveCommand(4.0, -1)
    rng = np.random.default_rng(5)
    s = wild_state(rng, 97, planar_rates(g, cmd).psi, g.R_w * g.theta_dot_max / 0.04)
    ca = contact_angles(g, s, cmd, fallback=0.05)
    w = wheel_rates(g, s, ca.eta, cmd)
    co = ContactAngles(np.full((97, 6), np.nan), np.zeros((97, 6), dtype=bool))
    assert contact_angles(g, s, cmd, fallback=0.05, out=co) is co
    wo = WheelRates(np.full((97, 6), np.nan), *(np.full(97, np.nan) for _ in range(3)),
                    np.full(97, -9, dtype=np.int64), np.zeros((97, 6), dtype=bool), np.zeros(97, dtype=bool),
                    np.ones(97, dtype=bool))  # fmt: skip
    assert wheel_rates(g, s, co.eta, cmd, out=wo) is wo
    for f in ("eta", "failed"):
        np.testing.assert_array_equal(getattr(co, f), getattr(ca, f))
    for f in WheelRates.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(wo, f), getattr(w, f), err_msg=f)
    with pytest.raises(ValueError, match="out.eta"):
        contact_angles(g, s, cmd, out=ContactAngles(np.zeros((96, 6)), np.zeros((97, 6), dtype=bool)))
    with pytest.raises(ValueError, match="out.limiting_wheel"):
        wheel_rates(g, s, ca.eta, cmd, out=replace(wo, limiting_wheel=np.zeros(97)))
