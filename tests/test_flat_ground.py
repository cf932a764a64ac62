"""Flat ground, zero rates: TRCTL must reduce exactly to the planar baseline (issue 2)."""

import math

import numpy as np
import pytest

from trctl import (
    DriveCommand,
    RoverGeometry,
    RoverState,
    contact_angles,
    planar_rates,
    wheel_rates,
)

PRESETS = ["curiosity", "perseverance", "osr"]
RADII = [math.inf, 1.0, -1.0, 3.0, -3.0, 10.0, -10.0]


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("radius", RADII)
@pytest.mark.parametrize("direction", [1, -1])
def test_flat_ground_trctl_equals_planar(preset, radius, direction):
    g = RoverGeometry.preset(preset)
    cmd = DriveCommand(radius, direction)
    p = planar_rates(g, cmd)
    st = RoverState(psi=np.tile(p.psi, (4, 1)))
    ca = contact_angles(g, st, cmd)
    assert not ca.failed.any()
    np.testing.assert_allclose(ca.eta, 0.0, atol=1e-12)
    w = wheel_rates(g, st, ca.eta, cmd)
    assert not w.fallback.any() and not w.failed.any() and not w.scaled.any()
    np.testing.assert_allclose(w.theta_dot, np.tile(p.theta_dot, (4, 1)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(w.xdot, p.xdot, atol=1e-12)
    np.testing.assert_allclose(w.zdot, 0.0, atol=1e-12)
    np.testing.assert_allclose(w.omega_z, p.omega_z, atol=1e-12)


@pytest.mark.parametrize("preset", PRESETS)
def test_planar_straight_all_wheels_at_cap(preset):
    g = RoverGeometry.preset(preset)
    for d in (1, -1):
        p = planar_rates(g, DriveCommand(math.inf, d))
        np.testing.assert_array_equal(p.theta_dot, d * g.theta_dot_max)
        np.testing.assert_array_equal(p.psi, 0.0)
        assert p.xdot == pytest.approx(d * g.R_w * g.theta_dot_max)


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("radius", [1.0, -2.5, 7.0, 0.0])
def test_planar_arc_speeds_proportional_to_icr_distance(preset, radius):
    g = RoverGeometry.preset(preset)
    p = planar_rates(g, DriveCommand(radius, 1))
    pos = g.user_wheel_positions
    dist = np.hypot(pos[:, 0], radius - pos[:, 1])
    np.testing.assert_allclose(np.abs(p.theta_dot) * g.R_w, np.abs(p.omega_z) * dist, rtol=1e-12)
    assert np.abs(p.theta_dot).max() == pytest.approx(g.theta_dot_max, rel=1e-12)
    # each wheel rolls perpendicular to its line to the ICR, middle wheels unsteered
    heading = np.stack([np.cos(p.psi), np.sin(p.psi)], axis=1)
    to_icr = np.stack([-pos[:, 0], radius - pos[:, 1]], axis=1)
    np.testing.assert_allclose(np.sum(heading * to_icr, axis=1), 0.0, atol=1e-12)
    np.testing.assert_array_equal(p.psi[2:4], 0.0)
    if radius != 0.0:
        assert p.xdot == pytest.approx(radius * p.omega_z)
        assert np.sign(p.xdot) == 1


def test_planar_eq12_matches_paper_for_symmetric_rover():
    """Eq 12-15 with x_fm, x_mr, y_of, y_om, y_or give the same xdot as the per-wheel version."""
    g = RoverGeometry.preset("curiosity")
    for r in (2.0, -4.0, 15.0):
        rf = math.hypot(g.x_fm, g.Y_of + abs(r))
        rm = g.Y_om + abs(r)
        rr = math.hypot(g.x_mr, g.Y_or + abs(r))
        xdot0 = g.R_w * g.theta_dot_max * abs(r) / max(rf, rm, rr)
        assert planar_rates(g, DriveCommand(r, 1)).xdot == pytest.approx(xdot0, rel=1e-12)


def test_turn_in_place_turns_right_for_positive_direction():
    g = RoverGeometry.preset("curiosity")
    p = planar_rates(g, DriveCommand(0.0, 1))
    assert p.omega_z > 0 and p.xdot == 0.0
    # left wheels forward, right wheels backward
    assert (p.theta_dot[[0, 2, 4]] > 0).all() and (p.theta_dot[[1, 3, 5]] < 0).all()
    w = wheel_rates(g, RoverState(psi=p.psi), np.zeros(6), DriveCommand(0.0, 1))
    assert w.fallback.all()
    np.testing.assert_array_equal(w.theta_dot, p.theta_dot)
