"""Wheelie detection and suppression (paper Sec. 3, 6): detection on synthetic bogie traces, the sign
of the correction (from the bogie's statics), flag clearing, cap, event statistics (Table 2)."""

import math

import numpy as np
import pytest

from trctl import RoverGeometry
from trctl.control.controller import Controller, ControllerSample, DriveStep
from trctl.control.params import ControllerParams, WheelieParams
from trctl.control.wheelie import WheelieSuppressor, wheelie_events
from trctl.core.kinematics import chain

CUR = RoverGeometry.preset("curiosity")
LM, RM, LR, RR = 2, 3, 4, 5


def lm_wheelie_trace(n: int = 64, dt: float = 0.125):
    """Left bogie: rho_l rises to 8 deg at 4 deg/s with LM unloaded, then settles back with LM
    loaded again."""
    t = np.arange(n) * dt
    up = np.minimum(t * math.radians(4.0), math.radians(8.0))
    down = np.clip(math.radians(8.0) - (t - 4.0) * math.radians(4.0), 0.0, None)
    rho_l = np.where(t < 4.0, up, down)
    rho_dot = np.gradient(rho_l, dt)
    cur = np.full((n, 6), 0.35)
    cur[(t > 0.5) & (t < 5.0), LM] = 0.03
    return t, rho_l, rho_dot, cur


def test_bogie_statics_forward_traction_on_the_other_wheel_raises_the_middle_wheel():
    """The physics behind the correction's sign (wheelie.py docstring), from the project geometry:
    +rho lifts LM (conventions §4) and a +x ground force at LR's contact point, which lies below the
    bogie pivot, does positive work on rho (virtual work: Q_rho = F_x r_z - F_z r_x)."""
    b, r = np.zeros(1), np.zeros((1, 2))
    ch0 = chain(CUR, b, r)
    ch1 = chain(CUR, b, r + [1e-6, 0.0])
    assert ch1.Az[0, LM] < ch0.Az[0, LM] and ch1.Az[0, LR] > ch0.Az[0, LR]  # z down: LM up, LR down
    # B -> contact point of LR: B -> A5 plus R_w straight down on flat ground
    r_z = ch0.r2z[0, LR] + CUR.R_w
    assert r_z > 0  # below the pivot
    F_x = 1.0
    assert F_x * r_z > 0  # generalised force on rho: forward traction lifts the middle wheel
    # and for a rear wheelie the middle wheel's forward traction turns the bogie to +rho (lowers LR)
    assert ch0.r2z[0, LM] + CUR.R_w > 0


@pytest.mark.parametrize("direction", [1, -1])
def test_lm_wheelie_is_detected_corrected_downwards_and_clears(direction):
    t, rho_l, rho_dot, cur = lm_wheelie_trace()
    p = WheelieParams()
    w = WheelieSuppressor(p)
    cap = CUR.theta_dot_max
    base = [direction * cap * 0.9] * 6
    flags, lr = [], []
    for i in range(t.size):
        td, fl, f = w.update((rho_l[i], 0.0), (rho_dot[i], 0.0), cur[i].tolist(), base, cap)
        flags.append(fl)
        lr.append(td[LR])
        assert max(abs(v) for v in td) <= cap * (1 + 1e-12)
        assert td[LM] == base[LM] * f and td[0] == base[0] * f  # only LR is re-commanded
    flags = np.array(flags)
    lr = np.array(lr)
    on = flags[:, 0]
    first = np.flatnonzero(on)[0]
    # onset: angle and rate beyond thresholds with LM's current low
    assert rho_l[first] > p.angle_threshold and rho_dot[first] > p.rate_threshold and cur[first, LM] < 0.15
    assert not on[:first].any() and not flags[:, 1:].any()
    # the correction lowers LM: LR's signed rate goes down (slower forward, faster in reverse)
    assert (lr[on] - base[LR] <= 0).all() and (lr[on] < base[LR]).any()
    # held while the bogie is still high (rate fell to 0), cleared once LM is loaded again
    assert on[(t > 2.1) & (t < 4.0)].all()
    assert not on[t >= 5.0].any()
    assert (lr[t >= 5.0] == base[LR]).all()


def test_rear_wheelie_speeds_the_middle_wheel_up_and_never_reverses_a_wheel():
    n = 40
    t = np.arange(n) * 0.125
    rho_r = -np.minimum(t * math.radians(4.0), math.radians(9.0))
    rho_dot = np.gradient(rho_r, 0.125)
    cur = np.full((n, 6), 0.4)
    cur[:, RR] = 0.02
    w = WheelieSuppressor(WheelieParams(max_correction=1.0, gain_angle=20.0))
    cap = CUR.theta_dot_max
    base = [0.5 * cap] * 6
    rm = []
    for i in range(n):
        td, fl, f = w.update((0.0, rho_r[i]), (0.0, rho_dot[i]), cur[i].tolist(), base, cap)
        assert fl[0] is False and fl[1] is False and fl[2] is False
        if fl[3]:
            rm.append(td[RM] / f)
            assert max(abs(v) for v in td) <= cap * (1 + 1e-12)
    assert rm and all(v > 0.5 * cap for v in rm)  # RM sped up forward: +M_y on the bogie, lowers RR
    # slowing a wheel stops at zero: a big LM-wheelie correction on a slow forward LR
    w2 = WheelieSuppressor(WheelieParams(max_correction=1.0, gain_angle=50.0))
    td, fl, _ = w2.update((0.3, 0.0), (0.1, 0.0), [0.3, 0.3, 0.0, 0.3, 0.3, 0.3], [0.01] * 6, cap)
    assert fl[0] and td[LR] == 0.0


def test_wheelie_with_unknown_current_or_disabled_never_corrects():
    cap = CUR.theta_dot_max
    w = WheelieSuppressor(WheelieParams())
    td, fl, _ = w.update((0.3, 0.0), (0.1, 0.0), [0.3, 0.3, math.nan, 0.3, 0.3, 0.3], [cap] * 6, cap)
    assert not any(fl) and td == [cap] * 6
    w = WheelieSuppressor(WheelieParams(enabled=False))
    td, fl, _ = w.update((0.3, 0.0), (0.1, 0.0), [0.0] * 6, [cap] * 6, cap)
    assert not any(fl) and td == [cap] * 6


def run_trace(g: RoverGeometry, params: ControllerParams):
    step = DriveStep.arc(5.0)
    t, rho_l, rho_dot, cur = lm_wheelie_trace()
    c = Controller(g, params)
    outs = []
    for i in range(t.size):
        rho, rd, current = (rho_l[i], 0.0), (rho_dot[i], 0.0), cur[i]
        if g.reversed:
            # the OSR's bogie is at the front; the paper frame's left bogie is the user's right one, with
            # rho of the opposite sign (conventions §9)
            rho, rd = (0.0, -rho_l[i]), (0.0, -rho_dot[i])
            current = cur[i][[5, 4, 3, 2, 1, 0]]
        outs.append(
            c.step(ControllerSample(time=t[i], rho=rho, rho_dot=rd, current=tuple(current), step=step))
        )
    return outs


@pytest.mark.parametrize("preset", ["curiosity", "osr"])
def test_controller_flags_lm_wheelie_and_recommands_lr_to_lower_lm(preset):
    g = RoverGeometry.preset(preset)
    outs = run_trace(g, ControllerParams())
    ref = run_trace(g, ControllerParams(wheelie=WheelieParams(enabled=False)))
    key = "f_wheelie_lm" if not g.reversed else "f_wheelie_rm"
    on = np.array([o.telemetry[key] for o in outs])
    assert on.any() and not on[-4:].any()
    other = [k for k in ("f_wheelie_lm", "f_wheelie_lr", "f_wheelie_rm", "f_wheelie_rr") if k != key]
    assert not any(o.telemetry[k] for o in outs for k in other)
    assert not any(o.telemetry[k] for o in ref for k in ("f_wheelie_lm", "f_wheelie_rm"))
    # the corrected wheel: paper-frame LR, i.e. the user's LR (curiosity) or RF (osr, REVERSED_WHEELS[4])
    j = 4 if not g.reversed else 1
    td = np.array([o.theta_dot for o in outs])
    td0 = np.array([o.theta_dot for o in ref])
    np.testing.assert_array_equal(td[~on], td0[~on])
    rel = np.abs(td[:, j]) / np.abs(np.delete(td, j, axis=1)).max(axis=1)
    rel0 = np.abs(td0[:, j]) / np.abs(np.delete(td0, j, axis=1)).max(axis=1)
    # the correction pushes while gain_angle rho + gain_rate rho_dot > 0 (rising, or high); once the
    # bogie comes down fast enough it is 0 (never the raising sign) though the detection holds
    t, rho_l, rho_dot, _ = lm_wheelie_trace()
    p = WheelieParams()
    push = on & (p.gain_angle * rho_l + p.gain_rate * rho_dot > 1e-3)
    assert push[t < 4.0].sum() >= 10
    sgn = 1 if not g.reversed else -1  # the OSR's forward is the paper's backward: LR speeds up
    assert (sgn * (rel[push] - rel0[push]) < -1e-9).all()  # forward in the paper frame: LR slowed
    assert (sgn * (rel[on] - rel0[on]) <= 1e-12).all()
    assert (np.abs(td) <= g.theta_dot_max).all()


def test_wheelie_events_count_durations_and_distances():
    t = np.arange(100) * 0.125
    odo = t * 0.04
    f = np.zeros((100, 4), dtype=bool)
    f[10:30, 0] = True  # 2.5 s
    f[50:58, 3] = True  # 1.0 s
    f[90:, 1] = True  # runs to the end: 9 samples, 1.125 s to the last sample
    s = wheelie_events(t, odo, f)
    assert s.n_events == 3
    np.testing.assert_allclose(s.durations, [2.5, 1.0, 1.125])
    assert s.mean_duration == pytest.approx((2.5 + 1.0 + 1.125) / 3)
    assert s.mean_distance == pytest.approx(99 * 0.125 * 0.04 / 3)  # distance per detection
    none = wheelie_events(t, odo, np.zeros(100, dtype=bool))
    assert none.n_events == 0 and math.isnan(none.mean_duration) and math.isnan(none.mean_distance)
    with pytest.raises(ValueError):
        wheelie_events(t, odo[:5], f)
