"""Telemetry schema, record conversion and the TRCTL speed ratio (paper Sec. 4.3, Table 1)."""

from __future__ import annotations

import math
import statistics
import warnings

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from trctl import DriveCommand, RoverGeometry, Wheel, planar_rates
from trctl.io import telemetry as tl

# Paper Table 1, in its order (per-wheel rows expanded with its suffix order lf, lm, lr, rf, rm, rr).
TABLE1_SCALARS = [
    "f_trctl_active", "f_trctl_algorithm", "f_trctl_control_mode", "f_trctl_telem_mode",
    "f_trctl_speed_ratio", "f_differential_rate", "f_bogie_l_rate", "f_bogie_r_rate",
    "f_wheelie_lm", "f_wheelie_lr", "f_wheelie_rm", "f_wheelie_rr",
    "f_world_x_rate", "f_world_y_rate", "f_world_z_rate", "f_rover_x_rate", "f_rover_y_rate",
    "f_rover_z_rate",
]  # fmt: skip
TABLE1_WHEELS = [
    "f_contact_angle", "f_theta_dot_cmd", "f_wheel_rate_cmd", "f_wheel_rate_ack", "f_contact_fail",
    "f_rate_fail",
]  # fmt: skip
SUFFIX_ORDER = ["lf", "lm", "lr", "rf", "rm", "rr"]
EXTRA_SCALARS = [
    "time", "step_id", "cmd_radius", "cmd_direction", "xdot_cmd", "zdot_cmd", "omega_z_cmd", "odometry",
    "limiting_wheel", "f_fault_timeout", "f_input_fault", "roll", "pitch", "yaw", "differential",
    "bogie_l", "bogie_r", "step_length", "step_delta_heading", "step_elapsed", "theta_dot_cap",
    "rate_change_limited", "wheel_lifted_lm", "wheel_lifted_lr", "wheel_lifted_rm", "wheel_lifted_rr",
    "f_trctl_variant", "f_velocity_source", "f_torque_feedback_fail",
]  # fmt: skip
EXTRA_WHEELS = ["steer", "steer_cmd", "current", "wheel_pos_cmd", "f_torque_desired", "f_torque_measured",
                "f_torque_correction", "wheel_stalled"]  # fmt: skip


def _expand(prefixes):
    return [f"{p}_{s}" for p in prefixes for s in SUFFIX_ORDER]


def test_table1_fields_come_first_in_paper_order_with_paper_units():
    names = [f.name for f in tl.FIELDS]
    expected = TABLE1_SCALARS + _expand(TABLE1_WHEELS)
    assert names[: len(expected)] == expected
    assert all(f.table1 for f in tl.FIELDS[: len(expected)])
    assert not any(f.table1 for f in tl.FIELDS[len(expected) :])
    units = {f.name: f.unit for f in tl.FIELDS}
    assert {units[n] for n in _expand(["f_wheel_rate_cmd", "f_wheel_rate_ack"])} == {"cm/s"}
    assert {units[n] for n in _expand(["f_contact_angle"])} == {"rad"}
    assert units["f_bogie_l_rate"] == units["f_rover_z_rate"] == "rad/s"


def test_every_contract_field_is_declared_once_with_its_dtype():
    names = [f.name for f in tl.FIELDS]
    assert len(names) == len(set(names))
    assert set(names) == set(TABLE1_SCALARS + _expand(TABLE1_WHEELS) + EXTRA_SCALARS + _expand(EXTRA_WHEELS))
    dt = {f.name: f.dtype for f in tl.FIELDS}
    bools = ["f_trctl_active", "f_fault_timeout", "f_input_fault", "f_wheelie_rr"]
    bools += _expand(["f_contact_fail", "f_rate_fail"])
    bools += [
        "rate_change_limited",
        "wheel_lifted_lm",
        "wheel_lifted_lr",
        "wheel_lifted_rm",
        "wheel_lifted_rr",
        "f_torque_feedback_fail",
        *_expand(["wheel_stalled"]),
    ]
    ints = ["f_trctl_algorithm", "f_trctl_control_mode", "f_trctl_telem_mode", "step_id"]
    ints += ["f_trctl_variant", "f_velocity_source"]
    ints += ["cmd_direction", "limiting_wheel"]
    assert {dt[n] for n in bools} == {"bool"}
    assert {dt[n] for n in ints} == {"int64"}
    others = set(names) - set(bools) - set(ints) - {"f_wheelie_lm", "f_wheelie_lr", "f_wheelie_rm"}
    assert {dt[n] for n in others} == {"float64"}


def test_wheel_field_maps_trctl_wheel_order_to_table1_suffixes():
    assert [tl.wheel_field("f_contact_angle", w) for w in Wheel] == [
        "f_contact_angle_lf", "f_contact_angle_rf", "f_contact_angle_lm",
        "f_contact_angle_rm", "f_contact_angle_lr", "f_contact_angle_rr",
    ]  # fmt: skip
    assert tl.wheel_field("current_", Wheel.RR) == "current_rr"
    for bad in (-1, 6, 2.5):
        with pytest.raises(ValueError):
            tl.wheel_field("steer", bad)


def test_stack_and_split_wheels_keep_trctl_wheel_order():
    v = np.arange(12.0).reshape(2, 6)
    cols = tl.split_wheels("f_theta_dot_cmd", v)
    assert np.array_equal(cols["f_theta_dot_cmd_rf"], v[:, Wheel.RF])
    assert np.array_equal(cols["f_theta_dot_cmd_lr"], v[:, Wheel.LR])
    assert np.array_equal(tl.stack_wheels(cols, "f_theta_dot_cmd"), v)
    with pytest.raises(KeyError, match="f_steer"):
        tl.stack_wheels(cols, "f_steer")


def test_records_to_columns_gives_declared_dtypes_and_defaults_for_missing_keys():
    r0 = tl.empty_record()
    assert list(r0) == [f.name for f in tl.FIELDS]
    r1 = {"time": 0.125, "f_trctl_active": True, "limiting_wheel": 3, "f_contact_fail_rm": 1}
    cols = tl.records_to_columns([r0, r1])
    assert list(cols) == list(r0)
    for f in tl.FIELDS:
        assert cols[f.name].dtype == f.np_dtype and cols[f.name].shape == (2,)
    assert np.array_equal(cols["limiting_wheel"], [-1, 3])
    assert np.array_equal(cols["f_contact_fail_rm"], [False, True])
    assert np.isnan(cols["time"][0]) and cols["time"][1] == 0.125
    assert np.array_equal(cols["f_trctl_algorithm"], [tl.ALGORITHM_PLANAR] * 2)


def test_records_to_columns_of_no_records_is_an_empty_typed_table():
    cols = tl.records_to_columns([])
    assert all(cols[f.name].shape == (0,) and cols[f.name].dtype == f.np_dtype for f in tl.FIELDS)
    e = tl.empty_columns(3)
    assert all(e[f.name].dtype == f.np_dtype and e[f.name].shape == (3,) for f in tl.FIELDS)


@pytest.mark.parametrize(
    "record, match",
    [
        ({"f_wheelie_lm": math.nan}, "f_wheelie_lm"),
        ({"f_rate_fail_lf": 2}, "f_rate_fail_lf"),
        ({"limiting_wheel": 2.5}, "limiting_wheel"),
        ({"step_id": math.nan}, "step_id"),
        ({"time": "0.1"}, "time"),
        ({"odometry": [1.0, 2.0]}, "odometry"),
        ({"f_contact_angel_lf": 0.1}, "f_contact_angel_lf"),
    ],
)
def test_records_to_columns_refuses_values_that_would_change_silently(record, match):
    with pytest.raises(ValueError, match=match):
        tl.records_to_columns([tl.empty_record(), record])


def test_records_to_columns_non_strict_appends_extra_fields():
    cols = tl.records_to_columns([{"my_gain": 2}, {"my_gain": 3}], strict=False)
    assert list(cols)[-1] == "my_gain" and cols["my_gain"].dtype == np.int64


def _controller_records(n: int) -> list[tl.TelemetryRecord]:
    from trctl.control.record import LAYOUT

    rng = np.random.default_rng(3)
    out = []
    for k in range(n):
        v = {f"f_contact_angle_{s}": float(x) for s, x in zip(SUFFIX_ORDER, rng.normal(size=6), strict=True)}
        v.update(time=0.125 * k, step_id=k // 3, f_contact_fail_rm=bool(k % 2), limiting_wheel=k % 6)
        out.append(LAYOUT.record(v))
    return out


@pytest.mark.parametrize("n", [0, 1, 3, 7, 9])
def test_record_columns_in_chunks_equal_records_to_columns_of_all(n):
    recs = _controller_records(n)
    acc = tl.RecordColumns(chunk=3)
    for r in recs:
        acc.append(r)
    got = acc.columns()
    want = tl.records_to_columns(recs) if recs else tl.empty_columns(0)
    assert len(acc) == n and list(got) == list(want)
    for k, a in want.items():
        assert got[k].dtype == a.dtype and np.array_equal(got[k], a, equal_nan=True), k
    acc.append(recs[0] if recs else tl.empty_record())  # appending after columns() goes on
    assert len(acc.columns()["time"]) == n + 1


def test_controller_records_convert_as_their_plain_dicts_do():
    from trctl.control.controller import Controller, ControllerSample, DriveStep

    c = Controller(RoverGeometry.preset("curiosity"))
    steps = [None] * 5 + [DriveStep.arc(0.3, 0.1, step_id=1)] * 60 + [DriveStep(0.5, 0.0, 2)] * 40
    rng = np.random.default_rng(0)
    recs = [
        c.step(ControllerSample(time=k * 0.125, beta=0.01 * rng.normal(),
                                rho=tuple(0.02 * rng.normal(size=2)), current=tuple(rng.uniform(0.1, 0.5, 6)),
                                step=s)).telemetry
        for k, s in enumerate(steps)
    ]  # fmt: skip
    # within one step, the step's constants are one object in every record (converted once)
    j = recs[0].layout.index["steer_cmd_lf"][0]
    assert recs[10].values_[j] is recs[59].values_[j] and recs[10]["steer_cmd_lf"] != 0.0
    for part in (recs, recs[10:60]):
        fast, plain = tl.records_to_columns(part), tl.records_to_columns([r.to_dict() for r in part])
        assert list(fast) == list(plain)
        for k in plain:
            assert fast[k].dtype == plain[k].dtype and np.array_equal(fast[k], plain[k], equal_nan=True), k


def test_record_columns_refuse_a_bad_value_in_a_group_naming_the_field():
    from trctl.control.record import LAYOUT

    recs = _controller_records(4) + [LAYOUT.record({"f_contact_fail_lf": math.nan})]
    with pytest.raises(ValueError, match="f_contact_fail_lf"):
        tl.records_to_columns(recs)
    ragged = tl.TelemetryRecord(tuple(v[:-1] if isinstance(v, tuple) else v for v in recs[0].values_), LAYOUT)
    with pytest.raises(ValueError):
        tl.records_to_columns([recs[1], ragged])
    with pytest.raises(ValueError, match="chunk"):
        tl.RecordColumns(chunk=0)


@given(st.floats(-1e3, 1e3), st.floats(0.01, 2.0))
def test_cm_s_conversions_invert_each_other(rate, R_w):
    v = tl.rate_to_cm_s(rate, R_w)
    assert v == pytest.approx(100 * R_w * rate)
    assert tl.cm_s_to_rate(v, R_w) == pytest.approx(rate, rel=1e-12, abs=1e-12)
    assert tl.cm_s_to_m_s(tl.m_s_to_cm_s(rate)) == pytest.approx(rate)


# ---------------------------------------------------------------------------------------- speed ratio
def _reference_ratio(cmd: np.ndarray, planar: np.ndarray) -> float:
    """Per-row statement of Sec. 4.3: drop the slowest commanded wheel (zero planar first), median."""
    c, p = np.abs(cmd), np.abs(planar)
    order = sorted(range(6), key=lambda i: (p[i] != 0, c[i]))
    return statistics.median(c[i] / p[i] for i in order[1:])


speeds = hnp.arrays(np.float64, (6,), elements=st.floats(0.0, 10.0))
nonzero = hnp.arrays(np.float64, (6,), elements=st.floats(0.05, 10.0))
signs = hnp.arrays(np.float64, (6,), elements=st.sampled_from([-1.0, 1.0]))


@given(nonzero, st.floats(0.0, 3.0), signs)
def test_speed_ratio_of_equal_wheel_ratios_is_that_ratio(planar, k, sign):
    """Whatever each wheel's planar direction (``sign``), commanding it k times its planar rate gives k."""
    r = tl.speed_ratio((sign * k * planar)[None], (sign * planar)[None])
    assert r.shape == (1,)
    assert r[0] == pytest.approx(k, rel=1e-12, abs=1e-300)


@given(speeds, nonzero)
def test_speed_ratio_follows_drop_slowest_median_rule(cmd, planar):
    r = tl.speed_ratio(cmd[None], planar[None])[0]
    assert r == pytest.approx(_reference_ratio(cmd, planar), rel=1e-12)
    ratios = cmd / planar
    assert 0.0 <= r <= ratios.max()


@given(speeds, nonzero, st.floats(0.0, 1.0))
def test_speed_ratio_ignores_the_slowest_wheel_whatever_its_ratio(cmd, planar, tiny_planar):
    i = int(np.argmin(cmd))
    assume(np.sum(cmd == cmd[i]) == 1)
    base = tl.speed_ratio(cmd[None], planar[None])[0]
    p2 = planar.copy()
    p2[i] = tiny_planar if tiny_planar > 0 else 1e-9  # its ratio becomes anything up to huge
    assert tl.speed_ratio(cmd[None], p2[None])[0] == base


@given(speeds, nonzero, st.integers(0, 5))
def test_speed_ratio_with_a_zero_planar_wheel_is_finite_without_warnings(cmd, planar, i):
    planar = planar.copy()
    planar[i] = 0.0
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        r = tl.speed_ratio(cmd[None], planar[None])[0]
    assert math.isfinite(r)
    rest = np.delete(cmd / np.where(planar == 0, 1.0, planar), i)
    assert r == pytest.approx(float(np.median(rest)), rel=1e-12)


def test_speed_ratio_degenerate_rows_never_warn_and_nan_input_gives_nan():
    cmd = np.array([[0.0] * 6, [1.0] * 6, [1, 1, 1, 1, 1, np.nan]])
    planar = np.array([[0.0] * 6, [0.0] * 6, [1.0] * 6])
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        r = tl.speed_ratio(cmd, planar)
    assert r[0] == 1.0 and r[1] == math.inf and math.isnan(r[2])
    with pytest.raises(ValueError):
        tl.speed_ratio(np.ones((2, 5)), np.ones((2, 5)))


def test_speed_ratio_is_vectorised_over_samples():
    rng = np.random.default_rng(3)
    cmd, planar = rng.uniform(0, 2, (500, 6)), rng.uniform(0.1, 2, (500, 6))
    r = tl.speed_ratio(cmd, planar)
    assert r.shape == (500,)
    assert np.allclose(r, [_reference_ratio(c, p) for c, p in zip(cmd, planar, strict=True)], rtol=1e-12)


@pytest.mark.parametrize("radius", [math.inf, 3.0, -1.5, 0.0])
def test_speed_ratio_of_planar_driving_is_one(radius):
    p = planar_rates(RoverGeometry.preset("curiosity"), DriveCommand(radius, 1))
    assert tl.speed_ratio(p.theta_dot[None], p.theta_dot[None])[0] == pytest.approx(1.0, rel=1e-14)


def test_clip_speed_ratio_bounds_table1_field_and_keeps_nan():
    out = tl.clip_speed_ratio(np.array([-0.1, 0.5, 1.3, np.nan]))
    assert np.array_equal(out, [0.0, 0.5, 1.0, np.nan], equal_nan=True)


def _ratio_table(cmd: np.ndarray, ack: np.ndarray, active: np.ndarray) -> dict[str, np.ndarray]:
    cols = {**tl.split_wheels("f_wheel_rate_cmd", cmd), **tl.split_wheels("f_wheel_rate_ack", ack)}
    cols["f_trctl_active"] = active
    cols["f_trctl_speed_ratio"] = tl.clip_speed_ratio(tl.speed_ratio(cmd, ack))
    return cols


def test_mean_speed_ratio_uses_active_moving_samples_unclipped():
    ack = np.array([[4.0] * 6, [4.0] * 6, [0.0] * 6, [4.0] * 6])
    cmd = np.array([[2.0] * 6, [6.0] * 6, [0.0] * 6, [1.0] * 6])
    active = np.array([True, True, True, False])  # stationary sample 2 and inactive sample 3 excluded
    cols = _ratio_table(cmd, ack, active)
    m, n = tl.mean_speed_ratio(cols, return_count=True)
    assert n == 2 and m == pytest.approx((0.5 + 1.5) / 2)
    assert tl.mean_speed_ratio(cols, clipped=True) == pytest.approx((0.5 + 1.0) / 2)
    only_field = {k: cols[k] for k in ("f_trctl_speed_ratio", "f_trctl_active")}
    assert tl.mean_speed_ratio(only_field) == pytest.approx((0.5 + 1.0 + 1.0) / 3)  # clipped field
    assert math.isnan(tl.mean_speed_ratio(_ratio_table(cmd[:0], ack[:0], active[:0])))
    with pytest.raises(KeyError):
        tl.mean_speed_ratio({"time": np.zeros(3)})
