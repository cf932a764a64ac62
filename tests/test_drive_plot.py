"""One drive: the Sec. 5 panels (``trctl plot``), the contact-angle check against the terrain, and the
modelled drive torque from current."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from trctl.analysis.drive_checks import (
    DOME_RATIO,
    MotorModel,
    contact_check,
    modelled_torque,
    terrain_of,
    torque_check,
)
from trctl.analysis.drive_plot import plot_drive
from trctl.cli import main
from trctl.io.logs import write_table
from trctl.io.telemetry import empty_columns

WHEELS = ["lf", "lm", "lr", "rf", "rm", "rr"]


def _drive(n: int = 400, bump: str | None = None, noise: float = 0.5, seed: int = 0) -> dict[str, np.ndarray]:
    """n samples at 8 Hz of one straight step; contact angles ~ N(0, noise) deg, plus a 6 s 20 deg climb
    and descent on wheel ``bump``."""
    rng = np.random.default_rng(seed)
    c = empty_columns(n)
    c["time"] = np.arange(n) / 8.0
    c["step_id"] = np.zeros(n, dtype=np.int64)
    c["step_id"][:5] = -1
    c["cmd_radius"] = np.full(n, np.inf)
    c["cmd_direction"] = np.ones(n, dtype=np.int64)
    c["odometry"] = np.arange(n) * 0.005
    for w in WHEELS:
        eta = rng.normal(0.0, noise, n)
        if w == bump:
            k = np.arange(n)
            eta += 20.0 * np.sin(np.clip((k - 150) / 48.0, 0, 1) * 2 * np.pi) * ((k >= 150) & (k < 198))
        c[f"f_contact_angle_{w}"] = np.radians(eta)
        c[f"current_{w}"] = 0.3 + 0.02 * rng.standard_normal(n)
        c[f"f_theta_dot_cmd_{w}"] = np.full(n, 0.1)
    return c


def test_flat_ground_small_zero_mean_passes_and_offset_fails() -> None:
    assert contact_check(_drive(), terrain="flat")["verdict"] is True
    c = _drive()
    c["f_contact_angle_lm"] = c["f_contact_angle_lm"] + math.radians(3.0)
    r = contact_check(c, terrain="flat")
    assert r["verdict"] is False and "LM" in r["reason"]
    assert r["wheels"]["LM"]["mean_deg"] == pytest.approx(3.0, abs=0.2)


def test_dome_signature_on_one_wheel() -> None:
    r = contact_check(_drive(bump="rf", noise=3.0), terrain=("dome", "RF"))
    assert r["verdict"] is True and r["signature_wheel"] == "RF" and r["signature_ratio"] >= DOME_RATIO
    wrong = contact_check(_drive(bump="lf", noise=3.0), terrain=("dome", "RF"))
    assert wrong["verdict"] is False and wrong["signature_wheel"] == "LF"
    # two wheels with the same signature: not "one wheel only"
    c = _drive(bump="rf", noise=3.0)
    c["f_contact_angle_rm"] = c["f_contact_angle_rf"].copy()
    assert contact_check(c, terrain=("dome", "RF"))["verdict"] is False
    assert contact_check(_drive(), terrain=None)["verdict"] is None


def test_terrain_of_simulate_metadata() -> None:
    assert terrain_of({"scenario": '"flat-straight"'}) == "flat"
    assert terrain_of({"scenario": '"dome-straight"'}) == ("dome", "RF")
    assert terrain_of({"scenario": '"dome-shallow-arc"'}) == ("dome", "LF")
    assert terrain_of({}) is None and terrain_of({"scenario": '"nope"'}) is None


def test_modelled_torque_inverts_the_testbed_current_model() -> None:
    from trctl.sim.mujoco.plant import PlantConfig

    cfg = PlantConfig()
    tau = np.array([0.0, 5.0, 40.0, 120.0, 250.0])
    rate = np.array([0.1, 0.1, -0.1, 0.1, -0.1])
    c = {"current_lf": cfg.current(tau), "f_theta_dot_cmd_lf": rate}
    got = modelled_torque(c, MotorModel.from_plant(cfg))["LF"]
    np.testing.assert_allclose(got, np.sign(rate) * tau, atol=1e-9)
    assert np.isnan(modelled_torque(c)["RR"]).all()
    # with voltage: the power balance eta V I / |theta_dot|
    c["voltage_lf"] = np.full(5, 28.0)
    got = modelled_torque(c, MotorModel(min_rate=0.05))["LF"]
    np.testing.assert_allclose(np.abs(got), 0.5 * 28.0 * c["current_lf"] / 0.1)


def test_torque_check_correlates_with_contact_angle() -> None:
    c = _drive(bump="rf", noise=0.2)
    eta = np.degrees(c["f_contact_angle_rf"])
    c["current_rf"] = MotorModel().no_load_current + 0.05 * np.maximum(eta, 0.0) + 0.01
    r = torque_check(c)
    from scipy.stats import pearsonr

    m = c["step_id"] >= 0
    tau = (c["current_rf"][m] - MotorModel().no_load_current) * 0.025 * 1500 * 0.5
    ref = pearsonr(tau, c["f_contact_angle_rf"][m]).statistic
    assert r["RF"]["corr_with_contact_angle"] == pytest.approx(ref, abs=1e-9) and ref > 0.6
    assert r["LF"]["mae_vs_true_Nm"] is None


def test_plot_drive_full_and_sparse(tmp_path: Path) -> None:
    c = _drive(bump="rf")
    p = plot_drive(c, tmp_path / "a.png", pinned=True, x="odometry")
    assert p.read_bytes()[:4] == b"\x89PNG"
    sparse = {"time": c["time"], "current_lf": c["current_lf"]}
    assert plot_drive(sparse, tmp_path / "b.png").stat().st_size > 0
    with pytest.raises(ValueError, match="x:"):
        plot_drive(c, tmp_path / "c.png", x="distance")


def test_cli_plot(tmp_path: Path) -> None:
    log = tmp_path / "d.parquet"
    write_table(log, _drive(bump="rf", noise=3.0), metadata={"scenario": '"dome-straight"'})
    r = CliRunner().invoke(main, ["plot", str(log), "--pinned", "--json", str(tmp_path / "c.json")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "d.png").exists() and "contact-angle check: PASS" in r.output
    j = json.loads((tmp_path / "c.json").read_text())
    assert j["contact"]["signature_wheel"] == "RF"
    r = CliRunner().invoke(main, ["plot", str(log), "--out", str(log)])
    assert r.exit_code != 0 and "overwrite" in r.output
    (tmp_path / "bad.csv").write_text("garbage\n1,2\n")
    r = CliRunner().invoke(main, ["plot", str(tmp_path / "bad.csv")])
    assert r.exit_code != 0 and "Traceback" not in r.output


def test_flat_ground_physics_run_passes() -> None:
    from trctl.sim.drive import telemetry_table
    from trctl.sim.scenarios import run_scenario

    res, _ = run_scenario("flat-straight", trctl=True, length_scale=0.1)
    c = telemetry_table(res)
    r = contact_check(c, terrain="flat")
    assert r["verdict"] is True, r
    t = torque_check(c)
    for w in t.values():  # the testbed's own current model, inverted: close to its true torque
        assert w["mae_vs_true_Nm"] < 0.5
