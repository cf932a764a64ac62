"""The testbed's drive current carries the torque's sign (as motor controllers report it), so the
torque-feedback variant can tell a braking wheel from a driving one."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from trctl.control.torque_feedback import measured_torque  # noqa: E402
from trctl.sim.mujoco import RAW, PlantConfig, decode_raw  # noqa: E402


def _row(torque: list[float]) -> np.ndarray:
    raw = np.zeros(RAW.width)
    raw[RAW.qroot] = [0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0]  # level, identity quaternion
    raw[RAW.torque] = torque
    return raw


def test_decoded_current_has_the_sign_of_the_drive_torque_and_inverts_to_it():
    cfg = PlantConfig.preset("scarecrow")
    tau = [-40.0, -0.5, 0.0, 0.5, 12.0, 250.0]  # braking, idle and driving wheels
    cur = decode_raw(_row(tau), cfg)["current"][0]
    np.testing.assert_array_equal(np.sign(cur), np.sign(tau))
    k = cfg.motor_kt * cfg.gear_ratio * cfg.gear_efficiency
    np.testing.assert_allclose(
        np.abs(cur[[0, 1, 3, 4, 5]]), np.abs(np.array(tau)[[0, 1, 3, 4, 5]]) / k + 0.05
    )
    np.testing.assert_allclose(measured_torque(cur.tolist(), k, cfg.no_load_current), tau, atol=1e-9)


def test_a_braking_wheel_reads_as_braking_not_as_driving():
    # the unsigned model (|tau| / k + I0) read a wheel braking at 40 N m as one driving at 40 N m
    cfg = PlantConfig.preset("scarecrow")
    k = cfg.motor_kt * cfg.gear_ratio * cfg.gear_efficiency
    cur = cfg.current(np.array([-40.0]))
    assert measured_torque(cur.tolist(), k, cfg.no_load_current)[0] == pytest.approx(-40.0)
