"""Hypothesis properties of the core: symmetry, reversal, the cap, consistency of the chosen motion."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from trctl import (
    DriveCommand,
    RoverGeometry,
    RoverState,
    contact_angles,
    contact_angles_for_velocity,
    planar_rates,
    wheel_rates,
    wheel_rates_for_velocity,
)

MIRROR = np.array([1, 0, 3, 2, 5, 4])
PRESETS = ["curiosity", "perseverance", "osr"]


def random_state(rng: np.random.Generator, g: RoverGeometry, n: int, psi: np.ndarray) -> RoverState:
    """Plausible driving states: attitude and suspension rates comparable to the wheel speed."""
    v = g.R_w * g.theta_dot_max
    k = v / 0.04  # rates scale with the rover's speed (Curiosity: ~4 cm/s)
    return RoverState(
        omega=rng.normal(0, 0.01 * k, (n, 3)),
        beta=rng.uniform(-0.3, 0.3, n),
        beta_dot=rng.normal(0, 0.01 * k, n),
        rho=rng.uniform(-0.3, 0.3, (n, 2)),
        rho_dot=rng.normal(0, 0.01 * k, (n, 2)),
        psi=psi + rng.normal(0, 0.01, (n, 6)) * g.steerable_mask,
    )


commands = st.one_of(
    st.builds(lambda d: DriveCommand(math.inf, d), st.sampled_from([1, -1])),
    st.builds(
        lambda r, s, d: DriveCommand(s * r, d),
        st.floats(2.0, 50.0),
        st.sampled_from([1, -1]),
        st.sampled_from([1, -1]),
    ),
)


def mirror_state(s: RoverState) -> RoverState:
    return RoverState(
        omega=s.omega * [-1, 1, -1],
        beta=-s.beta,
        beta_dot=-s.beta_dot,
        rho=s.rho[:, ::-1],
        rho_dot=s.rho_dot[:, ::-1],
        psi=-s.psi[:, MIRROR],
    )


def mirror_cmd(c: DriveCommand) -> DriveCommand:
    return DriveCommand(c.radius if c.is_straight else -c.radius, c.direction)


def reverse_state(s: RoverState) -> RoverState:
    return RoverState(
        omega=-s.omega, beta=s.beta, beta_dot=-s.beta_dot, rho=s.rho, rho_dot=-s.rho_dot, psi=s.psi
    )


def full(g, s, c):
    ca = contact_angles(g, s, c)
    return ca, wheel_rates(g, s, ca.eta, c)


@given(st.sampled_from(PRESETS), commands, st.integers(0, 2**32 - 1))
def test_left_right_mirror_symmetry(preset, cmd, seed):
    g = RoverGeometry.preset(preset)
    s = random_state(np.random.default_rng(seed), g, 64, planar_rates(g, cmd).psi)
    ca, w = full(g, s, cmd)
    ca_m, w_m = full(g, mirror_state(s), mirror_cmd(cmd))
    np.testing.assert_allclose(ca_m.eta, ca.eta[:, MIRROR], atol=1e-12)
    np.testing.assert_allclose(w_m.theta_dot, w.theta_dot[:, MIRROR], atol=1e-12)
    np.testing.assert_allclose(w_m.xdot, w.xdot, atol=1e-12)
    np.testing.assert_allclose(w_m.zdot, w.zdot, atol=1e-12)
    np.testing.assert_allclose(w_m.omega_z, -w.omega_z, atol=1e-12)


@given(st.sampled_from(PRESETS), commands, st.integers(0, 2**32 - 1))
def test_forward_backward_reversal_negates_rates(preset, cmd, seed):
    g = RoverGeometry.preset(preset)
    s = random_state(np.random.default_rng(seed), g, 64, planar_rates(g, cmd).psi)
    ca, w = full(g, s, cmd)
    back = DriveCommand(cmd.radius, -cmd.direction)
    ca_b, w_b = full(g, reverse_state(s), back)
    np.testing.assert_allclose(ca_b.eta, ca.eta, atol=1e-12)
    np.testing.assert_allclose(w_b.theta_dot, -w.theta_dot, atol=1e-12)
    np.testing.assert_allclose(w_b.xdot, -w.xdot, atol=1e-12)
    np.testing.assert_allclose(w_b.zdot, -w.zdot, atol=1e-12)
    np.testing.assert_array_equal(w_b.limiting_wheel, w.limiting_wheel)


@given(st.sampled_from(PRESETS), commands, st.integers(0, 2**32 - 1))
def test_limiting_wheel_exactly_at_cap_and_none_above(preset, cmd, seed):
    g = RoverGeometry.preset(preset)
    s = random_state(np.random.default_rng(seed), g, 256, planar_rates(g, cmd).psi)
    _, w = full(g, s, cmd)
    cap = g.theta_dot_max
    assert np.isfinite(w.theta_dot).all()
    assert (np.abs(w.theta_dot) <= cap).all()
    at_limit = np.abs(w.theta_dot[np.arange(s.n), w.limiting_wheel])
    np.testing.assert_allclose(at_limit, cap, rtol=1e-12)
    # a candidate that would reverse its own wheel is never chosen (rule 1); after uniform scaling
    # (rule 3) the fastest wheel is whichever it is
    sign = np.sign(planar_rates(g, cmd).theta_dot)[w.limiting_wheel]
    chosen = ~w.scaled
    assert (np.sign(w.theta_dot[np.arange(s.n), w.limiting_wheel]) == sign)[chosen].all()


@given(st.sampled_from(PRESETS), commands, st.integers(0, 2**32 - 1))
def test_chosen_motion_reproduces_rates_and_limiting_contact_angle(preset, cmd, seed):
    """The rates are those of a real body motion: fed back through the verification path they match,
    and at that motion the limiting wheel's velocity lies along its contact frame (eq 78)."""
    g = RoverGeometry.preset(preset)
    s = random_state(np.random.default_rng(seed), g, 128, planar_rates(g, cmd).psi)
    ca, w = full(g, s, cmd)
    ok = ~w.fallback & ~w.scaled
    s2 = RoverState(
        omega=np.column_stack([s.omega[:, :2], w.omega_z]),
        beta=s.beta, beta_dot=s.beta_dot, rho=s.rho, rho_dot=s.rho_dot, psi=s.psi,
    )  # fmt: skip
    v = np.column_stack([w.xdot, np.zeros(s.n), w.zdot])
    w2 = wheel_rates_for_velocity(g, s2, ca.eta, v)
    np.testing.assert_allclose(w2.theta_dot[ok], w.theta_dot[ok], atol=1e-12)
    eta2 = contact_angles_for_velocity(g, s2, v).eta
    rows = np.arange(s.n)[ok]
    k = w.limiting_wheel[ok]
    np.testing.assert_allclose(eta2[rows, k], ca.eta[rows, k], atol=1e-9)


def test_overshoot_is_resolved_by_another_candidate_or_scaling():
    """A steep LF climb makes the paper's choice overshoot on another wheel (errata: ~1.18x on LR);
    the command that leaves wheel_rates still respects the cap."""
    g = RoverGeometry.preset("curiosity")
    rng = np.random.default_rng(7)
    cmd = DriveCommand(math.inf, 1)
    s = random_state(rng, g, 20000, np.zeros(6))
    ca = contact_angles(g, s, cmd)
    w = wheel_rates(g, s, ca.eta, cmd)
    assert (np.abs(w.theta_dot) <= g.theta_dot_max).all()
    over = np.abs(
        wheel_rates_for_velocity(
            g, RoverState(omega=np.column_stack([s.omega[:, :2], w.omega_z]), beta=s.beta,
                          beta_dot=s.beta_dot, rho=s.rho, rho_dot=s.rho_dot, psi=s.psi),
            ca.eta, np.column_stack([w.xdot, np.zeros(s.n), w.zdot]),
        ).theta_dot
    ).max(axis=1)  # fmt: skip
    # scaled samples are the only ones whose motion is not a consistent at-cap motion
    assert (over[~w.scaled & ~w.fallback] <= g.theta_dot_max * (1 + 1e-12)).all()
    assert not w.fallback.any()


def test_turn_radius_dependence_of_limiting_wheel_is_outer_wheel_on_flat_ground():
    g = RoverGeometry.preset("curiosity")
    for r, outer in ((4.0, {0, 4}), (-4.0, {1, 5})):
        cmd = DriveCommand(r, 1)
        p = planar_rates(g, cmd)
        w = wheel_rates(g, RoverState(psi=p.psi), np.zeros(6), cmd)
        assert int(w.limiting_wheel) in outer
