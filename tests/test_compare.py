"""Fig. 12 metrics of trctl.analysis.compare on synthetic drive results (no physics: fast)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from trctl.analysis.compare import PAPER_FIG12, compare_runs, format_table
from trctl.sim.drive import DriveOptions, DriveResult


def _result(load: np.ndarray, torque: np.ndarray, n: int = 200, speed: float = 0.04) -> DriveResult:
    t = np.arange(n) * 0.0625
    pos = np.zeros((n, 3))
    pos[:, 0] = speed * t
    s = {
        "t": t, "position": pos, "resultant": np.tile(load, (n, 1)), "torque": np.tile(torque, (n, 1)),
        "wheel_rate": np.full((n, 6), speed / 0.25), "driving": np.ones(n, bool),
        "tile_zone": np.ones(n, bool), "wheelie": np.zeros((n, 4), bool), "odometry": speed * t,
        "hub": np.tile(load, (n, 1)) - 50.0, "rim_speed": np.full((n, 6), speed),
        "ground_speed": np.full((n, 6), speed),
    }  # fmt: skip
    steps = [{"kind": "arc", "duration": float(t[-1]), "heading_error": 0.01, "timeout": False}]
    return DriveResult(s, steps, DriveOptions(), "scarecrow", "curiosity")


def test_group_means_and_reductions_follow_the_fig12_definition():
    off = _result(np.array([200, 200, 150, 150, 180, 180.0]), np.array([40, -40, 20, 20, 30, 30.0]))
    on = _result(np.array([150, 150, 150, 150, 162, 162.0]), np.array([20, 20, 20, -20, 27, 27.0]))
    c = compare_runs([off], [on], "synthetic", 0.25)
    assert c.groups["front"]["load_reduction"] == pytest.approx(0.25)
    assert c.groups["middle"]["load_reduction"] == pytest.approx(0.0)
    assert c.groups["rear"]["torque_reduction"] == pytest.approx(0.1)
    # torque is averaged as |torque|, so a reversed sign does not cancel
    assert c.groups["front"]["torque_off"] == pytest.approx(40.0)
    assert c.groups["all"]["load_off"] == pytest.approx(np.mean([200, 200, 150, 150, 180, 180]))
    assert np.allclose(c.slip_off, 0.0, atol=1e-9)
    table = format_table(c)
    assert "front" in table and f"{PAPER_FIG12['all'][2]:5.1f}%" in table


def test_slip_is_one_minus_ground_speed_over_rim_speed():
    r = _result(np.ones(6), np.ones(6))
    r.samples["rim_speed"][:] = 0.04 / 0.9  # the rims turn 1/0.9 as fast as the wheels move over ground
    r.samples["ground_speed"][:20, 0] = np.nan  # LF off the ground for a while: not counted
    c = compare_runs([r], [r], "synthetic", 0.25)
    assert np.allclose(c.slip_on, 0.1, atol=1e-6)
    # driving backward: the same slip, not its negative
    r.samples["rim_speed"] *= -1.0
    r.samples["ground_speed"] *= -1.0
    assert np.allclose(compare_runs([r], [r], "synthetic", 0.25).slip_on, 0.1, atol=1e-6)


def test_tables_give_hub_and_resultant_loads_pooled_and_starboard_and_lifted_fractions():
    off = _result(np.array([200, 100, 150, 150, 0.5, 180.0]), np.full(6, 10.0))
    on = _result(np.array([150, 100, 150, 120, 2.0, 162.0]), np.full(6, 10.0))
    c = compare_runs([off], [on], "synthetic", 0.25)
    assert set(c.load_tables) == {"resultant/pooled", "resultant/starboard", "hub/pooled", "hub/starboard"}
    sb = c.load_tables["resultant/starboard"]
    assert sb["front"]["load_off"] == pytest.approx(100.0) and sb["middle"][
        "load_reduction"
    ] == pytest.approx(0.2)
    assert c.load_tables["hub/starboard"]["rear"]["load_off"] == pytest.approx(130.0)
    assert c.lifted_off == [0, 0, 0, 0, 1.0, 0] and c.lifted_on == [0.0] * 6
    table = format_table(c)
    assert (
        "hub load cell, starboard wheels only" in table
        and "contact resultant, left and right pooled" in table
    )
    assert "lifted off%" in table


def test_telemetry_volume_per_metre_is_reported_off_and_on():
    """Paper Table 2's Mbit/m: the compressed 8 Hz records over the distance driven, TRCTL off vs on."""
    from trctl.analysis.summary import summarize
    from trctl.io.telemetry import empty_columns

    def with_tlm(r: DriveResult, n: int, noisy: bool) -> DriveResult:
        cols = empty_columns(n)
        cols["time"] = np.arange(n) * 0.125
        cols["odometry"] = np.linspace(0.0, 1.0, n)
        if noisy:  # TRCTL's rates change every cycle; the planar ones are constant
            cols["f_theta_dot_cmd_lf"] = np.random.default_rng(0).normal(0.16, 0.01, n)
        return dataclasses.replace(r, telemetry=cols)

    off = with_tlm(_result(np.full(6, 100.0), np.full(6, 10.0)), 400, False)
    on = with_tlm(_result(np.full(6, 100.0), np.full(6, 10.0)), 400, True)
    c = compare_runs([off], [on], "synthetic", 0.25)
    assert c.telemetry_mbit_per_m_off == pytest.approx(summarize(off.telemetry)["mbit_per_m"])
    assert c.telemetry_mbit_per_m_on > c.telemetry_mbit_per_m_off
    assert "Mbit/m" in format_table(c)
    assert np.isnan(compare_runs([_result(np.full(6, 1.0), np.full(6, 1.0))], [on], "s", 0.25)
                    .telemetry_mbit_per_m_off)  # fmt: skip
