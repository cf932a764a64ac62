"""Quasi-static contact forces (trctl.core.traction): equilibrium, weight, symmetry, reversed rovers."""

import math

import numpy as np
import pytest

from trctl import RoverGeometry, RoverState
from trctl.core.traction import quasi_static_forces

PRESETS = ["curiosity", "perseverance", "osr"]


def _resultant_equilibrium(g, st, eta, roll, pitch, f, mass, grav, com):
    """Sum of contact forces and their moments about O, recomputed from the chain (independent path)."""
    from trctl.core import frames
    from trctl.core.kinematics import chain, contact_axes

    s = frames.state_in(g, st)
    e = frames.wheels_in(g, np.broadcast_to(eta, (s.n, 6)), odd=True)
    ch = chain(g, s.beta, s.rho)
    ax = contact_axes(ch, s.psi, e)
    T = frames.wheels_in(g, f.tractive, odd=True)
    N = frames.wheels_in(g, f.normal, odd=False)
    S = frames.wheels_in(g, f.side, odd=True)
    F = np.stack([T * ax.ex[k] - N * ax.ez[k] + S * ax.ey[k] for k in range(3)], axis=-1)  # (n, 6, 3)
    C = np.stack([(ch.Ax, ch.Ay, ch.Az)[k] + g.R_w * ax.ez[k] for k in range(3)], axis=-1)
    r, p = (-roll, -pitch) if g.reversed else (roll, pitch)
    w = mass * grav * np.array([-math.sin(p), math.cos(p) * math.sin(r), math.cos(p) * math.cos(r)])
    cm = frames.vector_in(g, np.asarray(com, dtype=float))
    force = F.sum(axis=1) + w
    moment = np.cross(C, F).sum(axis=1) + np.cross(cm, w)
    return force, moment


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.parametrize("pitch_deg,roll_deg", [(0, 0), (10, 0), (-15, 5), (5, -12)])
def test_forces_balance_the_weight_and_its_moment(name, pitch_deg, roll_deg):
    g = RoverGeometry.preset(name)
    rng = np.random.default_rng(1)
    st = RoverState(beta=0.05, rho=[0.1, -0.08], psi=np.zeros(6))
    eta = rng.uniform(-0.4, 0.4, 6)
    roll, pitch = math.radians(roll_deg), math.radians(pitch_deg)
    com = (0.1, 0.02, -0.3)
    f = quasi_static_forces(g, st, eta, roll, pitch, mass=500.0, gravity=9.81, com=com)
    force, moment = _resultant_equilibrium(g, st, eta, roll, pitch, f, 500.0, 9.81, com)
    assert np.abs(force).max() < 1e-8
    assert np.abs(moment).max() < 1e-8
    assert np.allclose(f.torque, g.R_w * f.tractive)


@pytest.mark.parametrize("name", PRESETS)
def test_level_flat_ground_carries_the_weight_mirror_symmetric(name):
    g = RoverGeometry.preset(name)
    f = quasi_static_forces(g, RoverState(), np.zeros(6), 0.0, 0.0, mass=300.0, gravity=9.81)
    assert f.normal.sum() == pytest.approx(300.0 * 9.81, rel=1e-12)
    assert np.allclose(f.normal[0, 0::2], f.normal[0, 1::2])  # left = right
    assert abs(f.tractive.sum()) < 1e-9  # nothing to climb: traction only redistributes
    assert not f.lifting.any()


def test_least_traction_weights_ask_no_traction_on_level_ground_and_the_slope_component_on_a_slope():
    g = RoverGeometry.preset("curiosity")
    w = (1.0, 1e-6, 1e-6)
    flat = quasi_static_forces(g, RoverState(), np.zeros(6), 0.0, 0.0, mass=900.0, gravity=3.71, weights=w)
    assert np.abs(flat.tractive).max() < 1e-6 * 900 * 3.71
    up = quasi_static_forces(
        g, RoverState(), np.zeros(6), 0.0, math.radians(10), mass=900.0, gravity=3.71, weights=w
    )
    assert up.tractive.sum() == pytest.approx(900 * 3.71 * math.sin(math.radians(10)), rel=1e-9)
    assert (up.tractive > 0).all()  # every wheel pushes uphill


def test_reversed_rover_pushes_uphill_in_its_own_frame():
    """The OSR's internal frame is its user frame turned about z (conventions §9): nose up in the
    user's frame, the summed traction still equals the weight's component along the slope."""
    g = RoverGeometry.preset("osr")
    f = quasi_static_forces(g, RoverState(), np.zeros(6), 0.0, math.radians(8), mass=20.0, gravity=9.81)
    assert f.tractive.sum() == pytest.approx(20 * 9.81 * math.sin(math.radians(8)), rel=1e-9)
