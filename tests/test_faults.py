"""Injected faults (trctl.sim.faults): each kind changes exactly what it says, from its start."""

import math

import pytest

from trctl.control.controller import ControllerSample
from trctl.sim.faults import FAULT_KINDS, Fault, SensorFaults, faults_from_dicts


def _samples(n=10, t0=100.0):
    return [
        ControllerSample(time=t0 + 0.125 * k, omega=(0.01, 0.02, 0.03), beta=0.1, rho=(0.2, -0.2),
                         steer=(0.1,) * 6, current=(1.0,) * 6, roll=0.0)
        for k in range(n)
    ]  # fmt: skip


def _run(f, n=10):
    sf = SensorFaults([f], t0=100.0, seed=3)
    return [sf.apply(s) for s in _samples(n)]


def test_nothing_changes_before_the_start_or_after_the_end():
    out = _run(Fault("gyro_bias", start=0.5, duration=0.5, magnitude=0.1))
    assert [o[0].omega[2] for o in out] == pytest.approx([0.03] * 4 + [0.13] * 4 + [0.03] * 2)


@pytest.mark.parametrize(
    "f,check",
    [
        (
            Fault("gyro_spike", start=0.25, magnitude=1.0, axis=0),
            lambda out: [o[0].omega[0] for o in out] == pytest.approx([0.01, 0.01, 1.01] + [0.01] * 7),
        ),
        (Fault("gyro_dropout", start=0.0), lambda out: all(math.isnan(o[0].omega[1]) for o in out)),
        (Fault("encoder_stuck", target="bogie_r"), lambda out: all(o[0].rho[1] == -0.2 for o in out)),
        (
            Fault("encoder_offset", target="differential", magnitude=0.05),
            lambda out: all(o[0].beta == pytest.approx(0.15) for o in out),
        ),
        (
            Fault("steer_offset", wheel=4, magnitude=0.02),
            lambda out: all(o[0].steer[4] == pytest.approx(0.12) and o[0].steer[0] == 0.1 for o in out),
        ),
        (Fault("clock_stall", start=0.25), lambda out: [o[0].time for o in out][2:] == [100.25] * 8),
        (
            Fault("clock_jump", start=0.25, magnitude=30.0),
            lambda out: out[3][0].time == pytest.approx(130.375),
        ),
        (
            Fault("sample_drop", start=0.25, duration=0.25),
            lambda out: [len(o) for o in out] == [1, 1, 0, 0] + [1] * 6,
        ),
        (
            Fault("sample_duplicate", start=0.0, duration=0.2),
            lambda out: [len(o) for o in out] == [2, 2] + [1] * 8,
        ),
        (
            Fault("current_fail", wheel=2, magnitude=math.nan),
            lambda out: all(math.isnan(o[0].current[2]) for o in out),
        ),
    ],
)
def test_each_kind(f, check):
    assert check(_run(f))


def test_stuck_encoder_holds_the_value_at_onset_while_the_truth_moves():
    sf = SensorFaults([Fault("encoder_stuck", start=0.25, target="bogie_l")], t0=0.0)
    seen = [sf.apply(ControllerSample(time=0.125 * k, rho=(0.01 * k, 0.0)))[0].rho[0] for k in range(6)]
    assert seen == pytest.approx([0.0, 0.01, 0.02, 0.02, 0.02, 0.02])


def test_noise_is_reproducible_from_the_seed():
    a = [o[0].beta for o in _run(Fault("encoder_noise", magnitude=0.01))]
    b = [o[0].beta for o in _run(Fault("encoder_noise", magnitude=0.01))]
    assert a == b and len(set(a)) == len(a)


def test_wheel_stall_is_the_plants():
    sf = SensorFaults([Fault("wheel_stall", wheel=3, start=1.0)], t0=10.0)
    assert sf.wheel_stalled(10.5) == (False,) * 6
    assert sf.wheel_stalled(11.0) == (False, False, False, True, False, False)


def test_bad_fault_tables_name_the_entry_and_field():
    with pytest.raises(ValueError, match=r"faults\[1\]: unknown key\(s\) \['wheels'\]"):
        faults_from_dicts([{"kind": "gyro_bias"}, {"kind": "wheel_stall", "wheels": 2}])
    with pytest.raises(ValueError, match=r"faults\[0\]: fault kind: unknown 'gyro'"):
        faults_from_dicts([{"kind": "gyro"}])
    with pytest.raises(ValueError, match="fault wheel"):
        Fault("steer_offset", wheel=6)
    assert len(FAULT_KINDS) == 13


# ------------------------------------------------------------------ on the physics testbed
mujoco = pytest.importorskip("mujoco")


def _drive(faults):
    from trctl.sim.drive import DriveOptions
    from trctl.sim.scenarios import run_scenario

    return run_scenario("flat-straight", length_scale=0.15, options=DriveOptions(faults=tuple(faults)))[0]


def test_a_dropped_sample_holds_the_command_and_a_duplicated_one_is_recorded_twice():
    import numpy as np

    base = _drive([])
    drop = _drive([Fault("sample_drop", start=3.0, duration=0.5)])
    dup = _drive([Fault("sample_duplicate", start=3.0, duration=0.5)])
    t0 = base.telemetry["time"][0]
    window = (t0 + 3.0, t0 + 3.5)

    def in_window(r):
        t = np.asarray(r.telemetry["time"])
        return t[(t >= window[0] - 1e-9) & (t < window[1] - 1e-9)]

    assert len(in_window(base)) == 4
    assert len(in_window(drop)) == 0  # the controller never saw those samples
    assert len(in_window(dup)) == 8 and len(set(in_window(dup))) == 4  # each seen twice
    for r in (drop, dup):
        td = np.stack([r.telemetry[f"f_theta_dot_cmd_{w}"] for w in ("lf", "rf", "lm", "rm", "lr", "rr")], 1)
        assert np.isfinite(td).all()
        assert np.abs(td).max() <= 0.16 + 1e-12  # Curiosity's cap
        assert r.steps[0]["travelled"] > 0.1


def test_a_jammed_wheel_stays_jammed_and_the_drive_ends_finite():
    import numpy as np

    r = _drive([Fault("wheel_stall", wheel=2, start=1.0)])
    s = r.samples
    late = s["t"] > s["t"][0] + 2.0
    assert np.abs(s["wheel_rate"][late, 2]).max() < 0.02
    assert np.isfinite(s["rate_cmd"]).all()
    # the measured wheel rates let the controller report the jam from the first driven cycle after it
    tel = r.telemetry
    t = np.asarray(tel["time"]) - tel["time"][0]
    driving = np.asarray(tel["f_trctl_active"], dtype=bool)
    flagged = np.asarray(tel["wheel_stalled_lm"], dtype=bool)
    after = np.flatnonzero((t >= 1.0) & driving)
    assert flagged[after[:3]].any()  # within one cycle of the first command that meets the jam
    assert flagged[after].mean() > 0.5
    assert not flagged[t < 1.0].any()
    assert not np.asarray(tel["wheel_stalled_rm"], dtype=bool).any()
