"""Physics testbed (issue 5): frames at the MuJoCo boundary, settling, differential, rate tracking,
determinism, a complex-terrain smoke run."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from trctl import RoverGeometry  # noqa: E402
from trctl.sim.drive import Arc, DriveOptions, run_drive  # noqa: E402
from trctl.sim.mujoco import (  # noqa: E402
    RAW,
    Plant,
    PlantConfig,
    SurfacePatch,
    from_mujoco,
    patches_from_terrain,
    rotation_from_mujoco,
)

G = RoverGeometry.preset("curiosity")


@pytest.fixture(scope="module")
def settled() -> Plant:
    p = Plant(G)
    p.place()
    p.settle(3.0)
    return p


def test_frame_boundary_maps_z_up_to_z_down():
    # MuJoCo (x, y, z) = trctl (x, -y, -z): up in MuJoCo is -z (up) in trctl, MuJoCo's left is trctl -y
    assert np.allclose(from_mujoco([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])
    # a MuJoCo yaw to the left (about +z) is a trctl yaw to the left: negative about z-down
    a = 0.3
    Rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    R = rotation_from_mujoco(Rz)
    assert math.atan2(R[1, 0], R[0, 0]) == pytest.approx(-a)


@pytest.mark.parametrize("cfg", [PlantConfig.preset("scarecrow"), PlantConfig.preset("curiosity")])
def test_settles_on_flat_with_all_six_wheels_loaded_and_weight_carried(cfg):
    p = Plant(G, cfg)
    p.place()
    p.settle(3.0)
    s = p.sensors()
    W = cfg.mass * cfg.gravity
    assert np.all(s.normal_force > 0.05 * W / 6)
    assert s.normal_force.sum() == pytest.approx(W, rel=0.01)
    # a soft equality constraint: held to well under 0.1 deg
    assert s.rocker_right == pytest.approx(-s.beta, abs=math.radians(0.05))
    assert abs(s.pitch) < math.radians(0.2) and abs(s.roll) < math.radians(0.2)


def test_positive_beta_in_trctl_convention_raises_lf_in_mujoco(settled):
    p = Plant(G, patches=[SurfacePatch("plane")])
    p.place()
    p.data.qpos[p._q_rk[0]] = 0.1  # beta = +0.1
    p.data.qpos[p._q_rk[1]] = -0.1  # differential
    p._mj.mj_forward(p.model, p.data)
    c = p.wheel_centres()  # trctl world axes, z down
    assert c[0, 2] < -G.R_w - 0.05  # LF up
    assert c[1, 2] > -G.R_w + 0.05  # RF down
    s = p.sensors()
    assert s.beta == pytest.approx(0.1) and s.rocker_right == pytest.approx(-0.1)


def test_positive_rho_raises_middle_wheel_and_positive_psi_steers_right():
    p = Plant(G)
    p.place()
    p.data.qpos[p._q_bg[0]] = 0.1
    p._mj.mj_forward(p.model, p.data)
    c = p.wheel_centres()
    assert c[2, 2] < c[4, 2]  # LM above LR (z down)
    p.place()
    p.command(np.zeros(6), np.array([0.3, 0.3, 0, 0, 0, 0]))
    p.step(500)
    s = p.sensors()
    assert s.psi[0] == pytest.approx(0.3, abs=0.01)
    # wheel LF's rolling axis x now points toward +y (right), measured in MuJoCo and converted
    b = p._mj.mj_name2id(p.model, p._mj.mjtObj.mjOBJ_BODY, "wheel_lf")
    x_axis = from_mujoco(p.data.xmat[b].reshape(3, 3)[:, 0])
    assert x_axis[1] > 0.25


def test_gyro_reports_right_turn_as_positive_omega_z_in_body_axes():
    p = Plant(G)
    p.place()
    p.data.qvel[5] = -0.2  # MuJoCo yaw rate about its +z (up) = a right turn seen from above
    s = p.sensors()
    assert s.omega[2] == pytest.approx(0.2)


def test_straight_drive_on_flat_tracks_commanded_rates_with_slip_under_one_percent():
    p = Plant(G)
    p.place()
    p.settle(1.0)
    r = run_drive(p, [Arc(1.0)], DriveOptions(trctl=False))
    s = r.samples
    m = s["driving"]
    rate = s["wheel_rate"][m][len(s["t"][m]) // 4 :]
    assert np.allclose(rate, G.theta_dot_max, rtol=0.01)
    idx = np.flatnonzero(m)
    dist = np.linalg.norm(s["position"][idx[-1], :2] - s["position"][idx[0], :2])
    wheel = np.trapezoid(s["wheel_rate"][idx], s["t"][idx], axis=0) * G.R_w
    slip = 1.0 - dist / wheel
    assert np.all(np.abs(slip) < 0.01), slip
    assert abs(s["yaw"][idx[-1]]) < math.radians(0.1)


def test_forward_command_moves_the_rover_forward_in_trctl_world_x():
    p = Plant(G)
    p.place()
    p.settle(0.5)
    p.command(np.full(6, G.theta_dot_max), np.zeros(6))
    p.step(1000)
    s = p.sensors()
    assert s.position[0] > 0.1
    assert s.velocity[0] > 0.9 * G.R_w * G.theta_dot_max
    assert np.all(s.wheel_rate > 0)


def test_same_seed_gives_identical_numbers_and_noise_depends_on_seed():
    cfg = PlantConfig(gyro_noise=1e-3, angle_noise=1e-4)
    out = []
    for seed in (3, 3, 4):
        p = Plant(G, cfg, seed=seed)
        p.place()
        p.settle(0.5)
        r = run_drive(p, [Arc(0.3)], DriveOptions(trctl=True))
        out.append((r.samples["resultant"].copy(), r.samples["torque"].copy()))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
    assert not np.array_equal(out[0][1], out[2][1])


def test_bad_config_is_refused_clearly():
    with pytest.raises(ValueError, match="timestep"):
        PlantConfig(timestep=0.05).validate()
    with pytest.raises(ValueError, match="mass"):
        PlantConfig(mass=float("nan")).validate()
    p = Plant(G)
    p.place()
    p.command(np.full(6, 0.1), None)
    p.command(np.array([np.nan, 0.2, 0.2, 0.2, 0.2, 0.2]), None)  # NaN held at the previous value
    assert p.data.ctrl[0] == pytest.approx(0.1)


def test_complex_terrain_smoke_run_trctl_lowers_leading_wheel_torque():
    from trctl.sim.scenarios import run_scenario

    res = {}
    for on in (False, True):
        # the course as it was before the soil between the tiles (rigid, mu 1 everywhere)
        r, _ = run_scenario("complex-terrain-rigid", trctl=on, length_scale=0.3)
        s = r.samples
        m = s["driving"] & s["tile_zone"]
        assert m.sum() > 100 and np.isfinite(s["resultant"][m]).all()
        assert not any(st["timeout"] for st in r.steps)
        res[on] = np.abs(s["torque"][m]).mean(axis=0)
    assert res[True][[0, 1]].mean() < res[False][[0, 1]].mean()


def test_trctl_off_is_the_controller_with_trctl_disabled_giving_planar_rates():
    from trctl import DriveCommand, planar_rates

    p = Plant(G)
    p.place()
    p.settle(0.5)
    r = run_drive(p, [Arc(0.4, math.radians(5.0))], DriveOptions(trctl=False))
    tm = r.telemetry
    assert not tm["f_trctl_active"].any()
    assert (tm["f_trctl_algorithm"] == 1).all()  # PLANAR
    s = r.samples
    ref = planar_rates(G, DriveCommand(0.4 / math.radians(5.0), 1)).theta_dot
    assert np.allclose(s["rate_cmd"][s["driving"]], ref, atol=1e-12)
    # the controller ends the step on its commanded odometry; slip on flat ground is tiny
    assert r.steps[0]["commanded_odometry"] == pytest.approx(0.4, abs=0.01)
    assert r.steps[0]["travelled"] == pytest.approx(0.4, abs=0.02)


def test_physics_run_telemetry_round_trips_through_logs_and_is_summarised(tmp_path):
    from trctl.analysis.summary import summarize
    from trctl.io.logs import read_table, write_table
    from trctl.sim.drive import telemetry_table

    p = Plant(G)
    p.place()
    p.settle(0.5)
    r = run_drive(p, [Arc(0.5)], DriveOptions(trctl=True))
    cols = telemetry_table(r)
    path = write_table(tmp_path / "run.parquet", cols, metadata={"scenario": "flat"})
    back = read_table(path).columns
    assert list(back) == list(cols)
    for k in ("f_trctl_active", "f_theta_dot_cmd_lf", "load_lm", "sim_x"):
        assert np.array_equal(back[k], cols[k], equal_nan=True)
    summ = summarize(back)
    assert summ["distance_m"] == pytest.approx(0.5, abs=0.02)
    # TRCTL on flat ground drives at the planar rates: speed ratio 1
    assert summ["mean_speed_ratio"] == pytest.approx(1.0, abs=0.01)
    # the ground truth per cycle is the state the controller sensed: loads carry the weight
    drv = back["driving"]
    load = np.stack([back[f"normal_{w}"] for w in ("lf", "lm", "lr", "rf", "rm", "rr")], axis=1)[drv]
    assert load.sum(axis=1).mean() == pytest.approx(318.0 * 9.81, rel=0.02)


@pytest.fixture(scope="module")
def fig13():
    from trctl.analysis.wheelie_plot import wheelie_case

    return wheelie_case()


def test_fig13_wheelie_grows_to_the_bogie_limit_with_trctl_and_no_suppression(fig13):
    off, on, supp = (fig13[k] for k in ("TRCTL off", "TRCTL on, suppression off", "TRCTL on, suppression on"))
    rho = {k: r.samples["rho"][:, 0] for k, r in fig13.items()}
    s = on.samples
    lifted = s["driving"] & (s["normal"][:, 2] < 1.0)
    assert rho["TRCTL on, suppression off"].max() > G.rho_limit - math.radians(1.0)  # runs to the stop
    assert lifted.sum() / 16.0 > 10.0  # LM in the air for over 10 s
    assert not s["wheelie"].any()  # suppression disabled: never flagged
    # why it grows: TRCTL slows LF at the rock face while LR keeps pushing near the cap
    growing = lifted & (s["rho_dot"][:, 0] > math.radians(1.0))
    assert growing.sum() > 16
    assert s["rate_cmd"][growing, 4].mean() > 2.0 * s["rate_cmd"][growing, 0].mean()
    # planar driving pushes LF over the rock: LM floats but the bogie does not run away
    assert rho["TRCTL off"].max() < 0.5 * rho["TRCTL on, suppression off"].max()


def test_fig13_wheelie_is_detected_and_released_by_suppression(fig13):
    s = fig13["TRCTL on, suppression on"].samples
    nosupp = fig13["TRCTL on, suppression off"].samples
    flag = s["wheelie"][:, 0]
    assert flag.any() and not s["wheelie"][:, 1:].any()  # LM only
    k0 = int(np.flatnonzero(flag)[0])
    assert s["normal"][k0, 2] < 1.0  # flagged while LM is really off the ground
    assert s["rho"][:, 0].max() < 0.3 * nosupp["rho"][:, 0].max()
    # released: the bogie comes back below the release angle within 8 s of the detection and the flag clears
    after = np.flatnonzero((s["t"] > s["t"][k0]) & (s["rho"][:, 0] < math.radians(3.0)))
    assert after.size and s["t"][after[0]] - s["t"][k0] < 8.0
    assert not flag[s["t"] > s["t"][after[0]] + 0.25].any()  # flags are held for one 8 Hz cycle
    # the correction slowed LR, the other wheel of the bogie
    assert np.all(s["rate_cmd"][flag, 4] < G.theta_dot_max)
    lifted = lambda q: (q["driving"] & (q["normal"][:, 2] < 1.0)).sum()  # noqa: E731
    assert lifted(s) < 0.3 * lifted(nosupp)


def test_fig13_plot_and_simulate_verb_show_the_wheelie(fig13, tmp_path):
    from click.testing import CliRunner

    from trctl.analysis.wheelie_plot import plot_wheelie_case
    from trctl.cli import main

    png = plot_wheelie_case(fig13, tmp_path / "fig13.png")
    assert png.stat().st_size > 10_000
    out = tmp_path / "w.parquet"
    res = CliRunner().invoke(main, ["simulate", "--scenario", "wheelie", "--no-wheelie", "--out", str(out),
                                    "--plot", str(tmp_path / "w.png")])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "wheelie detections 0" in res.output and out.exists() and (tmp_path / "w.png").exists()
    peak = float(res.output.split("max bogie angle L ")[1].split(" deg")[0])
    assert peak > math.degrees(G.rho_limit) - 1.0


def test_other_campaign_groups_run_to_completion_with_sane_numbers():
    from trctl.sim.scenarios import run_scenario

    out = {}
    for name in ("sand-incline-up", "sand-incline-down", "waypoint", "disabled-wheel"):
        r, p = run_scenario(name, length_scale=0.3 if name != "waypoint" else 1.0)
        s = r.samples
        m = s["driving"]
        assert m.sum() > 50 and np.isfinite(s["resultant"]).all() and np.isfinite(s["torque"]).all()
        arcs = [st for st in r.steps if st["kind"] == "arc"]
        assert arcs and not any(st["timeout"] for st in arcs), name
        for st in arcs:  # slip below 20 % on every arc
            assert st["travelled"] > 0.8 * abs(st["length"]), (name, st)
        out[name] = r
    up, down = (np.abs(out[k].samples["torque"][out[k].samples["driving"]]).mean() for k in
                ("sand-incline-up", "sand-incline-down"))  # fmt: skip
    assert up > 2.0 * down  # climbing costs torque, descending brakes little
    wp = [st for st in out["waypoint"].steps if st["kind"] == "waypoint"][0]
    assert wp["reached"] and wp["error"] < 0.25
    s = out["disabled-wheel"].samples
    m = s["driving"]
    assert np.abs(s["wheel_rate"][m, 5]).max() < 0.01  # RR locked...
    assert s["normal"][m, 5].mean() > 100.0 and s["tangential"][m, 5].mean() > 50.0  # ...and dragged


@pytest.mark.parametrize(
    "name, params",
    [("ramp", {}), ("ramp", {"ahead": -7.5}), ("bump", {}), ("bump", {"height": 0.3, "length": 3.0}),
     ("step", {}), ("profile", {})],
)  # fmt: skip
def test_profile_terrains_are_built_as_boxes_whose_tops_follow_terrain_height_within_half_a_mm(name, params):
    from trctl import terrain as T
    from trctl.sim.mujoco import patches_from_terrain

    terr = T.make(name, G, **params)
    patches = patches_from_terrain(terr)
    assert [q.kind for q in patches] == ["plane", "profile"]
    prof = patches[1]
    assert 0.0 < prof.max_error <= 5e-4
    # the built MuJoCo ground, probed by vertical rays (rover moved away), against the terrain itself
    p = Plant(G, patches=patches)
    p.place()
    p.data.qpos[0:3] = [0.0, 0.0, 200.0]
    p._mj.mj_forward(p.model, p.data)
    v = prof.heights
    lo, hi = max(v[0, 0], terr.bounds[0]), min(v[-1, 0], terr.bounds[1])
    rng = np.random.default_rng(0)
    xs, ys = rng.uniform(lo, hi, 400), rng.uniform(-1.5, 1.5, 400)
    ray = np.array([p.ground_height(a, b) for a, b in zip(xs, ys, strict=True)])
    true = terr.height(xs, ys)
    assert np.abs(ray - true).max() <= prof.max_error + 1e-6
    assert np.ptp(true) > 0.05  # the probes did cross the feature


def _short_run(name: str, scale: float = 1.0):
    from trctl.sim.scenarios import run_scenario

    r, p = run_scenario(name, length_scale=scale)
    s = r.samples
    arcs = [st for st in r.steps if st["kind"] == "arc"]
    assert arcs and not any(st["timeout"] for st in arcs), name
    assert all(st["travelled"] > 0.9 * abs(st["length"]) for st in arcs), (name, arcs)  # slip < 10 %
    for k in ("resultant", "torque", "normal", "position"):
        assert np.isfinite(s[k]).all(), (name, k)
    assert not s["chassis_contact"].any(), name
    return s


@pytest.mark.parametrize("name", ["ramp-9", "ramp-9-backward"])
def test_rigid_ramp_up_over_and_down_lifts_and_pitches_the_rover_as_the_9_deg_profile_does(name):
    s = _short_run(name)
    m = s["driving"]
    rise = -s["position"][m, 2]  # z down: O's elevation
    # 0.25 m ramp with a 1 m plateau, shorter than the wheelbase: O rises most of the way, then back
    # down (the 6.5 m drive ends with the rear wheels still on the foot of the descent)
    assert 0.15 < rise.max() < 0.26 and 0.0 < rise[-1] < 0.25 * rise.max()
    pitch = np.degrees(s["pitch"][m])
    assert 5.0 < pitch.max() < 9.5 and -9.5 < pitch.min() < -5.0  # never steeper than the ramp
    # driving toward the ramp, the nose-up phase (climbing) comes before the nose-down one
    up, down = np.argmax(pitch), np.argmin(pitch)
    forward = name == "ramp-9"
    assert (s["t"][m][up] < s["t"][m][down]) == forward
    tq = np.abs(s["torque"][m]).sum(axis=1)
    climbing = rise > 0.05
    assert tq[climbing & (np.gradient(rise) > 0)].mean() > 1.5 * tq[rise < 0.005].mean()


def test_speed_bump_and_sand_dune_are_crossed_by_every_wheel_and_the_rover_ends_level():
    from trctl.sim.scenarios import get

    for name, height in (("speed-bump", 0.1), ("sand-dune", 0.3)):
        s = _short_run(name)
        m = s["driving"]
        rho = np.degrees(s["rho"][m])
        # every bogie swings both ways as its middle wheel and its rear wheel each cross the hump
        assert rho.max(axis=0).min() > 2.0 and rho.min(axis=0).max() < -2.0, name
        # O's elevation above where it stood settled (on the sand it settles ~1 cm into the soft contact)
        rise = -(s["position"][m, 2] - s["position"][0, 2])
        assert 0.3 * height < rise.max() < height + 0.01, name
        assert abs(rise[-1]) < 0.01 and abs(np.degrees(s["pitch"][m][-1])) < 0.5, name
        # the rover does not turn: the hump is symmetric left/right
        assert abs(np.degrees(s["yaw"][m][-1])) < 1.0, name
        assert get(name).terrain[1]["height"] == height


# ---------------------------------------------------------------------------------------------- fidelity
def _ground_patch_of_geoms(p: Plant, patches) -> dict[int, object]:
    from trctl.sim.mujoco.ground import ground_geom_names

    out = {}
    for k, patch in enumerate(patches):
        for n in ground_geom_names(k, patch):
            out[p._mj.mj_name2id(p.model, p._mj.mjtObj.mjOBJ_GEOM, n)] = patch
    return out


@pytest.mark.parametrize("scenario", ["complex-terrain", "sand-incline-up"])
def test_every_wheel_contact_uses_the_friction_and_softness_of_the_patch_it_touches(scenario):
    from trctl.sim.mujoco import PlantConfig, patches_from_terrain
    from trctl.sim.mujoco.ground import contact_params
    from trctl.sim.scenarios import get

    terr = get(scenario).make_terrain(G)
    patches = patches_from_terrain(terr)
    cfg = PlantConfig()  # rover side: friction 0.8, solref 0.01: must never show in a contact
    p = Plant(G, cfg, patches, terrain=terr)
    by_geom = _ground_patch_of_geoms(p, patches)
    seen = {"soft": 0, "hard": 0}
    # stand the rover where its wheels meet soil and tiles (complex) or the slope, and drive a little
    x0 = 1.6 if scenario == "complex-terrain" else 0.0
    p.place(x0, 0.0)
    p.settle(1.0)
    p.command(np.full(6, G.theta_dot_max), np.zeros(6))
    for _ in range(40):
        p.step(16)
        d = p.data
        for i in range(d.ncon):
            c = d.contact[i]
            ground = [g for g in c.geom if g in by_geom]
            if not ground or p.geom_wheel[[g for g in c.geom if g not in by_geom]].min() < 0:
                continue
            patch = by_geom[ground[0]]
            ref, imp = contact_params(patch, cfg)
            assert c.friction[0] == pytest.approx(patch.friction, abs=1e-12)
            assert np.allclose(c.solref, ref, atol=1e-12) and np.allclose(c.solimp[:3], imp, atol=1e-12)
            seen["soft" if patch.soft else "hard"] += 1
    if scenario == "complex-terrain":
        assert seen["soft"] > 0 and seen["hard"] > 0, seen  # soil and tiles both touched
        assert {q.friction for q in patches if q.soft} == {0.6}
    else:
        assert seen["soft"] > 0 and all(q.friction == 0.6 for q in patches)


def _hand_statics(p: Plant) -> tuple[np.ndarray, float]:
    """Vertical wheel loads of a rocker-bogie at rest on level ground from moment balances alone: each
    bogie about its pivot, the two rockers' moments about theirs equal (the differential), and the
    whole rover's force and moments; positions and masses read from the settled model."""
    mj, m, d = p._mj, p.model, p.data
    gz = -m.opt.gravity[2]

    def bid(n):
        return mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, n)

    def subtree(root):
        ids = [root]
        for b in range(m.nbody):
            q = b
            while q > 0 and q != root:
                q = m.body_parentid[q]
            if q == root and b != root:
                ids.append(b)
        return ids

    wheels = [bid(f"wheel_{n}") for n in ("lf", "rf", "lm", "rm", "lr", "rr")]
    contact = d.xpos[wheels].copy()
    contact[:, 2] = 0.0

    def moment_row(pivot, axis, bodies):
        # rows: moment of unit loads at the contacts in the subtree; rhs: minus the weights' moment
        row = np.zeros(6)
        for i, w in enumerate(wheels):
            if w in bodies:
                row[i] = np.cross(contact[i] - pivot, [0.0, 0.0, 1.0]) @ axis
        rhs = -sum(np.cross(d.xipos[b] - pivot, [0.0, 0.0, -m.body_mass[b] * gz]) @ axis for b in bodies)
        return row, rhs

    A, rhs = [], []
    for side in ("l", "r"):
        b = bid(f"bogie_{side}")
        r, v = moment_row(d.xpos[b], d.xmat[b].reshape(3, 3)[:, 1], subtree(b))
        A.append(r)
        rhs.append(v)
    rows = []
    for side in ("l", "r"):
        b = bid(f"rocker_{side}")
        rows.append(moment_row(d.xpos[b], d.xmat[b].reshape(3, 3)[:, 1], subtree(b)))
    A.append(rows[0][0] - rows[1][0])
    rhs.append(rows[0][1] - rows[1][1])
    W = float(m.body_mass.sum() * gz)
    A.append(np.ones(6))
    rhs.append(W)
    for ax in (0, 1):  # moments of the whole rover about world x and y through the origin
        other = 1 - ax
        A.append(contact[:, other])
        rhs.append(float((m.body_mass * d.xipos[:, other]).sum() * gz))
    return np.linalg.solve(np.array(A), np.array(rhs)), W


@pytest.mark.parametrize("com_x", [0.0, 0.2])
def test_static_wheel_loads_equal_hand_statics_within_one_newton_and_sum_to_the_weight(com_x):
    # free-rolling wheels: no horizontal contact forces, the premise of the hand statics (held wheels
    # keep the 1-2 N of tangential force the squat of settling leaves, which moves the loads by < 2 N)
    cfg = PlantConfig(chassis_com_x=com_x)
    p = Plant(G, cfg)
    p.place()
    for i in range(6):
        p.disable_wheel(i, "free")
    p.settle(4.0)
    s = p.sensors()
    hand, W = _hand_statics(p)
    assert W == pytest.approx(cfg.mass * cfg.gravity, rel=1e-9)
    assert s.normal_force.sum() == pytest.approx(W, abs=1.0)
    assert np.abs(s.normal_force - hand).max() <= 1.0, (s.normal_force, hand)
    if com_x > 0:  # the centre of mass moved forward loads the front wheels more
        assert hand[0] > 480.0


def test_hub_load_cell_reads_the_contact_force_less_the_wheel_weight_at_rest_and_more_when_driving():
    cfg = PlantConfig()
    p = Plant(G, cfg)
    p.place()
    p.settle(3.0)
    s = p.sensors()
    assert np.allclose(s.hub_force, s.resultant_force - cfg.wheel_mass * cfg.gravity, atol=1.0)
    r = run_drive(p, [Arc(0.3)], DriveOptions(trctl=False))
    smp = r.samples
    m = smp["driving"]
    assert np.all(smp["hub"][m] < smp["resultant"][m] + 1e-6)  # the wheel's weight is not in the hub


def test_drive_servo_integral_action_lives_in_mujoco_and_removes_the_steady_rate_error():
    rates = {}
    for ti in (0.25, 0.0):
        cfg = PlantConfig(rolling_resistance=0.3, drive_integral_time=ti)
        p = Plant(G, cfg)
        assert p.model.na == (6 if ti > 0 else 6)  # one integrator state per wheel, inside MuJoCo
        p.place()
        p.settle(0.5)
        p.command(np.full(6, G.theta_dot_max), np.zeros(6))
        p.step(int(4.0 / cfg.timestep))
        rates[ti] = np.mean([p.sensors().wheel_rate for _ in range(8) if p.step(32) is None], axis=0)
    err_pi = np.abs(rates[0.25] / G.theta_dot_max - 1.0).max()
    err_p = np.abs(rates[0.0] / G.theta_dot_max - 1.0).min()
    assert err_pi < 1e-3 < 5e-3 < err_p, (err_pi, err_p)


def test_current_is_signed_like_the_torque_with_the_no_load_current_in_magnitude():
    cfg = PlantConfig()
    tau = np.array([-18.75, 0.0, 18.75])
    i = cfg.current(tau)
    k = cfg.motor_kt * cfg.gear_ratio * cfg.gear_efficiency
    assert np.allclose(i, [-(18.75 / k + cfg.no_load_current), 0.0, 18.75 / k + cfg.no_load_current])


def test_plant_config_from_dict_sets_fields_and_names_bad_ones():
    c = PlantConfig.from_dict(
        {"preset": "curiosity", "chassis_com_x": 0.1, "solref": [0.02, 1.0], "grousers": 12}
    )
    assert c.name == "curiosity" and c.mass == 899.0 and c.chassis_com_x == 0.1 and c.solref == (0.02, 1.0)
    assert c.grousers == 12
    with pytest.raises(ValueError, match=r"\[plant\]: unknown field\(s\) masss"):
        PlantConfig.from_dict({"masss": 300.0})
    with pytest.raises(ValueError, match=r"\[plant\]\.mass"):
        PlantConfig.from_dict({"mass": "heavy"})
    with pytest.raises(ValueError, match=r"\[plant\]\.solref: expected 2 numbers"):
        PlantConfig.from_dict({"solref": [0.02]})
    with pytest.raises(ValueError, match=r"\[plant\]\.timestep"):
        PlantConfig.from_dict({"timestep": 0.5})


def test_grousers_are_optional_boxes_on_the_tread_and_the_rover_still_settles_and_drives():
    plain = Plant(G)
    p = Plant(G, PlantConfig(grousers=12))
    assert p.model.ngeom == plain.model.ngeom + 6 * 12
    p.place()
    p.settle(2.0)
    s = p.sensors()
    assert np.all(s.normal_force > 100.0)
    p.command(np.full(6, G.theta_dot_max), np.zeros(6))
    p.step(1000)
    assert p.sensors().position[0] > 0.1


def test_slip_is_rim_speed_against_ground_speed_small_on_flat_and_larger_up_the_sand_incline():
    from trctl.analysis.compare import slip
    from trctl.sim.scenarios import run_scenario

    p = Plant(G)
    p.place()
    p.settle(1.0)
    flat = run_drive(p, [Arc(0.5)], DriveOptions(trctl=False))
    s_flat = slip([flat])
    assert np.all(np.abs(s_flat) < 0.01), s_flat
    sand, _ = run_scenario("sand-incline-up", length_scale=0.5)
    s_sand = slip([sand])
    assert np.all(s_sand > s_flat) and np.all(s_sand < 0.5), s_sand


def test_lifted_wheel_fraction_counts_driving_on_course_samples_under_one_newton():
    from trctl.analysis.compare import lifted_fraction

    class R:
        samples = {
            "driving": np.array([True, True, True, False]),
            "tile_zone": np.array([True, True, False, True]),
            "resultant": np.array(
                [[0.5, 2, 2, 2, 2, 2], [0.9, 0.1, 2, 2, 2, 2], [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]]
            ),  # fmt: skip
        }

    assert np.allclose(lifted_fraction([R()]), [1.0, 0.5, 0, 0, 0, 0])


# ---------------------------------------------------------------------------------------------- any rover
@pytest.mark.parametrize("name", ["osr", "perseverance"])
def test_other_rovers_settle_with_all_wheels_loaded_in_their_own_frame(name):
    g = RoverGeometry.preset(name)
    cfg = PlantConfig.for_geometry(g)
    p = Plant(g, cfg)
    p.place(yaw=0.3)
    p.settle(3.0)
    s = p.sensors()
    W = cfg.mass * cfg.gravity
    assert np.all(s.normal_force > 0.1 * W / 6) and s.normal_force.sum() == pytest.approx(W, rel=1e-3)
    assert s.yaw == pytest.approx(0.3, abs=1e-6)  # the user's heading, also for the reversed OSR
    # the user's wheel order and frame: LF ahead and to the left of O, RR behind and to the right
    c = p.wheel_centres() - s.position
    R = np.array([[math.cos(0.3), math.sin(0.3)], [-math.sin(0.3), math.cos(0.3)]])  # world -> heading
    xy = c[:, :2] @ R.T
    assert np.allclose(xy, g.user_wheel_positions[:, :2], atol=0.02)
    # a forward command moves the rover forward along its heading, all wheels turning forward
    p.command(np.full(6, g.theta_dot_max), np.zeros(6))
    p.step(512)
    s = p.sensors()
    assert s.velocity[0] > 0.8 * g.R_w * g.theta_dot_max and np.all(s.wheel_rate > 0)
    if name == "osr":
        assert cfg.mass < 20.0 and cfg.name.startswith("scarecrow-scaled")


@pytest.mark.parametrize("name", ["osr", "perseverance"])
def test_trctl_lowers_the_torque_of_the_wheel_climbing_the_dome_on_other_rovers(name):
    from trctl.sim.scenarios import run_scenario

    g = RoverGeometry.preset(name)
    tq = {}
    for on in (False, True):
        r, _ = run_scenario("dome-straight", geom=g, trctl=on)
        s = r.samples
        m = s["driving"]
        assert not any(st["timeout"] for st in r.steps) and not s["chassis_contact"].any()
        assert r.steps[0]["travelled"] > 0.9 * 3.0
        tq[on] = np.abs(s["torque"][m]).mean(axis=0)
    assert tq[True][1] < 0.9 * tq[False][1], tq  # RF crosses the dome


def test_simulate_takes_rover_and_geometry_file_with_a_plant_table_and_names_bad_fields(tmp_path):
    import json

    from click.testing import CliRunner

    from trctl.cli import main

    geo = tmp_path / "osr.toml"
    RoverGeometry.preset("osr").save(geo)
    geo.write_text(geo.read_text() + "\n[plant]\nchassis_com_x = 0.01\nwheel_mass = 0.2\n")
    out = tmp_path / "o.parquet"
    res = CliRunner().invoke(main, ["simulate", "--scenario", "flat-straight", "--geometry", str(geo),
                                    "--length-scale", "0.1", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["rover"] == "osr" and side["plant"].startswith("scarecrow-scaled")
    assert side["steps"][0]["travelled"] > 0.25
    res = CliRunner().invoke(main, ["simulate", "--scenario", "flat-straight", "--rover", "perseverance",
                                    "--length-scale", "0.05", "--out", str(tmp_path / "p.csv")])  # fmt: skip
    assert res.exit_code == 0, res.output
    geo.write_text(geo.read_text() + "masss = 3.0\n")
    res = CliRunner().invoke(main, ["simulate", "--scenario", "flat-straight", "--geometry", str(geo),
                                    "--out", str(out)])  # fmt: skip
    assert res.exit_code != 0 and "masss" in res.output and "Traceback" not in res.output


def test_height_field_ground_compiles_and_carries_the_rover_at_the_terrain_height():
    from trctl import terrain as T
    from trctl.sim.mujoco import patches_from_terrain

    terr = T.make("bump", G, height=0.2, length=2.0)
    patches = patches_from_terrain(terr, profile_boxes=False)
    assert [q.kind for q in patches] == ["hfield", "plane"]
    p = Plant(G, patches=patches)  # no terrain given: ground_height casts MuJoCo rays at the built ground
    p.place(-3.0)
    p.data.qpos[0:3] = [0.0, 0.0, 200.0]
    p._mj.mj_forward(p.model, p.data)
    xs = np.linspace(terr.bounds[0] + 0.5, terr.bounds[1] - 0.5, 50)
    ray = np.array([p.ground_height(a, 0.3) for a in xs])
    true = terr.height(xs, np.full_like(xs, 0.3))
    assert np.ptp(true) > 0.1 and np.abs(ray - true).max() < 0.01


def _bits(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=float)).view(np.uint64)


@pytest.mark.parametrize("scenario", ["complex-terrain", "sand-dune-left", "flat-straight"])
def test_plant_kernels_give_the_numpy_references_bits_on_drive_states(scenario):
    # the compiled raw row and rolling-resistance moments are the numpy code's, bit for bit: mixed
    # surfaces (c_rr weighted by contact), a height field under one track, a plane
    from trctl.sim.scenarios import get

    terr = get(scenario).make_terrain(G)
    p = Plant(G, PlantConfig.for_geometry(G, "scarecrow"), patches_from_terrain(terr, soft_below=0.7),
              terrain=terr)  # fmt: skip
    p.place()
    p.settle(0.5)
    p.command(np.full(6, G.theta_dot_max), np.array([0.3, 0.3, 0.0, 0.0, -0.3, -0.3]))
    multi = 0
    for _ in range(120):
        p.step(13)
        a, b = p.read(np.empty(RAW.width)), p.read_reference(np.empty(RAW.width))
        assert np.array_equal(_bits(a), _bits(b))
        p._update_resistance()
        x = p.data.xfrc_applied.copy()
        p._update_resistance_reference()
        assert np.array_equal(_bits(x), _bits(p.data.xfrc_applied))
        multi += int(p.data.ncon > 12)
    assert np.any(p.data.xfrc_applied[p._wheel_body, 3:6] != 0.0)  # the moments were applied
    if scenario == "sand-dune-left":
        assert multi > 0  # height-field contacts: many per wheel


def test_fast_pose_and_sensors_equal_the_decoded_ones_bit_for_bit():
    from trctl.sim.mujoco.frames import pose_from_qroot, pose_one

    rng = np.random.default_rng(1)
    for i in range(2000):
        q = rng.normal(size=7)
        q[3:7] /= np.linalg.norm(q[3:7])
        if i % 5 == 0:  # yaw only, and the identity: exact zeros in the rotation
            q[3:7] = [math.cos(q[0]), 0.0, 0.0, math.sin(q[0])] if i % 2 else [1.0, -0.0, 0.0, -0.0]
        (pa, Ra), (pb, Rb) = pose_one(q), pose_from_qroot(q)
        assert np.array_equal(_bits(pa), _bits(pb[0])) and np.array_equal(_bits(Ra), _bits(Rb))
    cfg = PlantConfig(angle_noise=0.002, gyro_noise=0.001)
    p = Plant(G, cfg, seed=4)
    p.place()
    p.settle(0.5)
    p.command(np.full(6, G.theta_dot_max), np.array([0.2, 0.2, 0.0, 0.0, -0.2, -0.2]))
    for _ in range(40):
        p.step(16)
        r = p.read()
        state = p.rng.bit_generator.state
        a = p.sensors(r)
        p.rng.bit_generator.state = state
        b = p.sensors_reference(r)
        for f in a.__dataclass_fields__:
            if f != "extra":
                x, y = getattr(a, f), getattr(b, f)
                assert type(x) is type(y) and np.array_equal(_bits(x), _bits(y)), f


def test_crr_weights_equal_blas_or_leave_it_to_blas():
    # the kernel's c_rr weights are BLAS's bits whenever it gives them: up to two nonzero forces on a
    # wheel always, three when every order of summing agrees; four, or a non-finite force, go to BLAS
    from trctl.sim.mujoco import _kernels as K

    rng = np.random.default_rng(2)
    geom_wheel = np.array([-1, -1, 0, 1, 2, 3, 4, 5], dtype=np.int64)  # geoms 0, 1: ground
    geom_crr = np.array([0.05, 0.15, 0, 0, 0, 0, 0, 0])
    seen = {True: 0, False: 0}
    for trial in range(400):
        n_on_lf = 1 + trial % 4
        pairs = [(2, int(rng.integers(2)))] * n_on_lf + [(1, 3), (4, 0), (0, 5), (6, 1), (7, 0)]
        con_geom = np.array(pairs, dtype=np.int32)
        adr = np.arange(len(pairs), dtype=np.int32) * 3
        efc = rng.uniform(1.0, 300.0, 3 * len(pairs)) * 10.0 ** rng.uniform(-3, 3)
        if trial % 50 == 7:
            efc[3 * len(pairs) - 3] = np.inf
        crr = np.full(6, -1.0)
        ok = K.crr_of_contacts(len(pairs), con_geom, adr, efc, geom_wheel, geom_crr, crr)
        onehot, fn, fc = K.resistance_contacts(len(pairs), con_geom, adr, efc, geom_wheel, geom_crr)
        ref = np.full(6, -1.0)
        with np.errstate(invalid="ignore"):  # 0 x inf: BLAS spreads a non-finite force
            K.crr_weighted(onehot @ fn, onehot @ fc, ref)
        if not np.all(np.isfinite(efc)) or n_on_lf == 4:
            assert not ok
        elif n_on_lf <= 2:
            assert ok
        if ok:
            assert np.array_equal(_bits(crr), _bits(ref))
        else:
            assert np.all(crr == -1.0)
        if n_on_lf == 3 and np.all(np.isfinite(efc)):
            seen[bool(ok)] += 1
    assert seen[True] > 0 and seen[False] > 0  # both ways of a three-contact wheel were exercised


def test_read_takes_the_reference_row_when_a_contact_force_is_not_finite():
    p = Plant(G)
    p.place()
    p.settle(0.5)
    a = p.data.contact.efc_address[: p.data.ncon]
    p.data.efc_force[a[a >= 0][0] + 1] = np.inf  # a diverged solve: 0 x inf reaches every wheel
    with np.errstate(invalid="ignore"):
        r, ref = p.read(np.empty(RAW.width)), p.read_reference(np.empty(RAW.width))
    assert np.isnan(r[RAW.resultant]).sum() >= 5
    assert np.array_equal(np.isnan(r), np.isnan(ref)) and np.array_equal(r[~np.isnan(r)], ref[~np.isnan(ref)])
