"""The kinematic simulators and the Sec. 2.8 proof: the core fed the true body velocity reproduces the
ideal no-slip rates of a rover settled on the terrain (issue 3)."""

import math

import numpy as np
import pytest

from trctl import (
    DriveCommand,
    RoverGeometry,
    contact_angles_for_velocity,
    planar_rates,
    wheel_rates_for_velocity,
)
from trctl import terrain as T
from trctl.sim.kinematic import simulate
from trctl.sim.planar2d import simulate_2d

FWD, BACK = 1, -1
#: straight, arcs either way, and backward driving (conventions §6)
COMMANDS = {
    "straight": DriveCommand(math.inf, FWD),
    "arc-right": DriveCommand(6.0, FWD),
    "arc-left-back": DriveCommand(-6.0, BACK),
    "straight-back": DriveCommand(math.inf, BACK),
}


def _terrain(name, g, cmd):
    """Smooth terrains placed so the path crosses them (behind the rover when driving backward)."""
    back = cmd.direction == BACK
    span = float(np.ptp(g.user_wheel_positions[:, 0]))
    ahead = -(span + 0.9) if back else 0.3
    return {
        "flat": lambda: T.make("flat", geom=g),
        "bump": lambda: T.make("bump", geom=g, ahead=ahead, height=0.12 * g.R_w / 0.25, length=8 * g.R_w),
        "bump-RF": lambda: T.make("bump", geom=g, wheel="RF", ahead=ahead, width=4 * g.R_w, edge=g.R_w,
                                  height=0.1 * g.R_w / 0.25, length=8 * g.R_w),
        "step": lambda: T.make("step", geom=g, ahead=ahead, height=0.1 * g.R_w / 0.25, length=2 * g.R_w),
        "ramp": lambda: T.make("ramp", geom=g, ahead=ahead, height=0.25 * g.R_w / 0.25, blend=g.R_w),
        "slope-up": lambda: T.make("slope", geom=g, angle_deg=20, direction="up"),
        "slope-down": lambda: T.make("slope", geom=g, angle_deg=20, direction="down"),
        "slope-across": lambda: T.make("slope", geom=g, angle_deg=20, direction="across"),
        "dome": lambda: T.make("dome", geom=g, wheel="LF" if back else "RF",
                               ahead=-(span + 0.4) if back else 0.5),
    }[name]()  # fmt: skip


def _relerr(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


# ------------------------------------------------------------------------------------ flat ground
@pytest.mark.parametrize("preset", ["curiosity", "perseverance", "osr"])
@pytest.mark.parametrize("cmd", [*COMMANDS.values(), DriveCommand(2.0, FWD), DriveCommand(0.0, FWD)])
def test_flat_ground_ideal_rates_are_planar_and_contact_angles_zero(preset, cmd):
    g = RoverGeometry.preset(preset)
    run = simulate(g, T.make("flat", geom=g), cmd, distance=0.1, angle=0.05, spacing=5e-3)
    p = planar_rates(g, cmd)
    assert run.converged.all() and run.smooth.all() and not run.lifted.any()
    for td in (run.theta_dot_paper, run.theta_dot_geometric):
        np.testing.assert_allclose(
            td, np.broadcast_to(p.theta_dot, td.shape), rtol=0, atol=1e-7 * g.theta_dot_max
        )
    np.testing.assert_allclose(run.eta_paper, 0.0, atol=1e-9)
    np.testing.assert_allclose(run.eta_geometric, 0.0, atol=1e-12)
    if not cmd.is_turn_in_place:  # Ackermann: each wheel's speed proportional to its ICR distance
        np.testing.assert_allclose(run.v_body[:, 0], p.xdot, rtol=1e-9)
    np.testing.assert_allclose(run.state.omega[:, 2], p.omega_z, atol=1e-12 + 1e-9 * abs(p.omega_z))
    np.testing.assert_allclose(run.wheel_velocity[..., 1], 0.0, atol=1e-12)  # no skid


# ------------------------------------------------------------------------------------ Sec. 2.8 proof
PROOF = [
    (preset, terr, cname)
    for preset in ("curiosity", "osr")
    for terr in ("flat", "bump", "bump-RF", "step", "ramp", "slope-up", "slope-down", "slope-across", "dome")
    for cname in (["straight", "arc-left-back"] if terr in ("bump", "step", "ramp", "dome") else [])
    + (["arc-right", "straight-back"] if terr in ("bump-RF", "flat", "slope-across") else [])
    + (["straight", "straight-back"] if terr in ("slope-up", "slope-down") else [])
]


@pytest.mark.parametrize("preset,terr,cname", PROOF)
def test_sec28_core_fed_true_velocity_reproduces_ideal_rates(preset, terr, cname):
    g = RoverGeometry.preset(preset)
    cmd = COMMANDS[cname]
    t = _terrain(terr, g, cmd)
    dist = float(np.ptp(g.user_wheel_positions[:, 0])) + 9 * g.R_w
    # 2 mm for Curiosity's 25 cm wheels, scaled with the wheel for smaller rovers (same resolution)
    run = simulate(g, t, cmd, distance=dist, spacing=2e-3 * g.R_w / 0.25)
    assert run.converged.all() and not run.lifted.any()
    # the dome's edge is a kink: just after a wheel meets it the pose changes very fast (see KinematicRun)
    ok = run.smooth & (run.edge_distance > (0.03 if terr == "dome" else 0.0))
    assert ok.mean() > 0.6
    if terr not in ("flat",) and not terr.startswith("slope"):
        assert np.degrees(np.nanmax(np.abs(run.eta_paper[ok]))) > 5.0  # the path really crosses it
    ca, w = run.core_for_velocity()
    assert not ca.failed[ok].any() and not w.failed[ok].any()
    assert np.abs(ca.eta[ok] - run.eta_paper[ok]).max() < 1e-6
    assert _relerr(w.theta_dot[ok], run.theta_dot_paper[ok]) <= 1e-6


@pytest.mark.parametrize("terr", ["bump-RF", "dome"])
def test_halving_the_spacing_changes_ideal_rates_below_1e5(terr):
    g = RoverGeometry.preset("curiosity")
    cmd = COMMANDS["straight"]
    t = _terrain(terr, g, cmd)
    a = simulate(g, t, cmd, distance=1.6, spacing=1e-3)
    b = simulate(g, t, cmd, distance=1.6, spacing=5e-4)
    ok = a.smooth & b.smooth[::2] & (a.edge_distance > (0.03 if terr == "dome" else 0.0))
    assert np.degrees(np.nanmax(np.abs(a.eta_paper[ok]))) > 10.0
    np.testing.assert_allclose(a.s, b.s[::2], atol=1e-12)
    assert _relerr(b.theta_dot_paper[::2][ok], a.theta_dot_paper[ok]) < 1e-5
    assert _relerr(b.theta_dot_geometric[::2][ok], a.theta_dot_geometric[ok]) < 1e-5


def test_dome_signature_only_on_wheel_over_it():
    g = RoverGeometry.preset("curiosity")
    run = simulate(g, T.make("dome", geom=g, wheel="RF"), COMMANDS["straight"], distance=1.3, spacing=2e-3)
    peak = np.degrees(np.nanmax(np.abs(run.eta_paper), axis=0))
    assert peak[1] > 40.0  # RF climbs the 15 cm dome
    assert np.delete(peak, 1).max() < 0.5  # the others stay on flat ground (their links tilt a little)
    # the real algorithm (flat-ground approximation) still singles out RF, with a smaller peak elsewhere
    ca, _ = run.algorithm()
    alg = np.degrees(np.abs(ca.eta[run.smooth]).max(axis=0))
    assert alg[1] > 2.0 * np.delete(alg, 1).max()


def test_two_contact_definitions_differ_only_where_a_wheel_skids_across_a_tilt():
    g = RoverGeometry.preset("curiosity")
    # eta_geometric is exact, eta_paper carries the finite differences' truncation (~3e-6 rad at 1 mm)
    flat_across = simulate(g, T.make("bump", geom=g), COMMANDS["straight"], distance=2.0, spacing=1e-3)
    assert np.abs(flat_across.skid).max() < 1e-9  # level across: nothing skids
    np.testing.assert_allclose(flat_across.eta_geometric, flat_across.eta_paper, atol=1e-5)
    arc = simulate(g, T.make("bump", geom=g, wheel="RF"), DriveCommand(-3.0, FWD), distance=2.0, spacing=1e-3)
    diff = np.abs(arc.eta_geometric - arc.eta_paper)
    both = np.abs(arc.skid * arc.cross_tilt)
    assert math.degrees(diff.max()) > 1.0 and both.max() > 1e-5  # RF skids over the strip's tilted edge
    assert diff[both < 1e-12].max() < 1e-5
    # the rates differ likewise: the geometric one is the true no-slip rate of the touching point
    assert np.abs(arc.theta_dot_geometric - arc.theta_dot_paper)[both < 1e-12].max() < 1e-5 * g.theta_dot_max


def test_joint_limit_lifts_a_wheel_and_never_forces_it_down():
    g = RoverGeometry.preset("curiosity").with_(rho_limit=math.radians(3.0))
    t = T.make("bump", geom=g)
    run = simulate(g, t, COMMANDS["straight"], distance=2.0, spacing=4e-3)
    assert run.converged.all() and run.lifted.any()
    assert np.abs(run.state.rho).max() <= g.rho_limit * (1 + 1e-9)
    lifted = run.lifted
    assert set(np.flatnonzero(lifted.any(axis=0))) <= {2, 3, 4, 5}  # only bogie wheels lift
    assert np.isnan(run.theta_dot_paper[lifted]).all() and np.isfinite(run.theta_dot_paper[~lifted]).all()
    # every wheel rim clears or touches the surface; lifted wheels really are off the ground
    c = run.contact_points
    gap = -t.height(c[..., 0], c[..., 1]) - c[..., 2]
    assert np.abs(gap[~lifted]).max() < 1e-9
    assert (gap[lifted] > 0).all()
    z_centre = run.wheel_centers[..., 2]
    assert (-t.height(run.wheel_centers[..., 0], run.wheel_centers[..., 1]) - z_centre >= g.R_w - 1e-9).all()


# ------------------------------------------------------------------------------------ 2D simulator
@pytest.mark.parametrize("preset", ["curiosity", "osr"])
@pytest.mark.parametrize("terr", ["bump", "ramp", "profile"])
@pytest.mark.parametrize("direction", [FWD, BACK])
def test_2d_simulator_matches_3d_and_the_core_on_y_invariant_terrain(preset, terr, direction):
    g = RoverGeometry.preset(preset)
    cmd = DriveCommand(math.inf, direction)
    span = float(np.ptp(g.user_wheel_positions[:, 0]))
    if terr == "profile":
        x0 = -span - 1.0 if direction == BACK else 1.0
        pts = [
            (x0 + 0.1 * k * g.R_w / 0.25, 0.1 * g.R_w / 0.25 * math.sin(math.pi * k / 10) ** 2)
            for k in range(11)
        ]
        t = T.make("profile", geom=g, points=pts)
    else:
        t = _terrain(terr, g, cmd)
    dist = span + 9 * g.R_w
    a = simulate_2d(g, t, cmd, distance=dist, spacing=2e-3 * g.R_w / 0.25)
    b = simulate(g, t, cmd, distance=dist, spacing=2e-3 * g.R_w / 0.25)
    assert a.converged.all() and np.degrees(np.abs(a.eta).max()) > 5.0
    # a profile's spline is only C1 where it joins the level ground (a curvature jump); there the two
    # simulators' finite differences differ at O(h^2)
    tol = 1e-5 if terr == "profile" else 1e-6
    assert _relerr(a.theta_dot, b.theta_dot_paper) < tol
    np.testing.assert_allclose(a.state.omega, b.state.omega, atol=1e-9)
    np.testing.assert_allclose(a.v_body, b.v_body, atol=1e-9)
    ca = contact_angles_for_velocity(g, a.state, a.v_body)
    w = wheel_rates_for_velocity(g, a.state, ca.eta, a.v_body)
    assert _relerr(w.theta_dot, a.theta_dot) < tol


# ------------------------------------------------------------------------------------ I/O and bad input
def test_run_table_round_trips_through_the_log_writer(tmp_path):
    from trctl.io.logs import read_table

    g = RoverGeometry.preset("osr")
    run = simulate(g, T.make("dome", geom=g), COMMANDS["straight"], distance=0.3, spacing=5e-3)
    cols = run.to_table()
    assert {"theta_dot_paper_RF", "eta_geometric_LR", "omega_y", "xdot", "smooth"} <= set(cols)
    assert all(v.shape == (run.n,) for v in cols.values())
    p = run.save(tmp_path / "run.csv")
    back = read_table(p)
    np.testing.assert_array_equal(back.columns["theta_dot_paper_RF"], cols["theta_dot_paper_RF"])


@pytest.mark.parametrize(
    "kw",
    [
        {"spacing": float("nan")},
        {"spacing": -1e-3},
        {"spacing": 0.5},
        {"distance": 0.0},
        {"distance": float("inf")},
    ],
)
def test_bad_arguments_raise_clear_errors(kw):
    g = RoverGeometry.preset("curiosity")
    with pytest.raises(ValueError):
        simulate(g, T.make("flat"), DriveCommand(), **kw)


def test_bad_terrain_and_2d_misuse_raise():
    g = RoverGeometry.preset("curiosity")
    with pytest.raises(ValueError, match="terrain"):
        simulate(g, "flat", DriveCommand())
    with pytest.raises(ValueError, match="straight"):
        simulate_2d(g, T.make("flat"), DriveCommand(3.0, 1))
    with pytest.raises(ValueError, match="y"):
        simulate_2d(g, T.make("dome"), DriveCommand())
