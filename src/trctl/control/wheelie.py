"""Wheelie detection and suppression for the bogie wheels (paper Sec. 3 and 6, Table 2).

Detection (Sec. 3): a bogie wheel is in a wheelie when its bogie's angle and rate both exceed their
thresholds in the sense that lifts it while that wheel's drive current magnitude is below a threshold
(a lifted wheel carries no load). With conventions §4, +rho raises the middle wheel, so

- middle wheel (LM / RM) lifted: ``rho > angle_threshold`` and ``rho_dot > rate_threshold``;
- rear wheel (LR / RR) lifted: ``rho < -angle_threshold`` and ``rho_dot < -rate_threshold``;

each with ``|current of the lifted wheel| < current_threshold``. A detection holds, without the rate
condition, while ``|rho| > release_angle`` and the current stays low, so the flag does not chatter
while the correction stops the bogie rising; it clears when the wheel is down (angle back or current
back). Onset thresholds are low (5 deg, 1 deg/s) to err towards suppressing (Sec. 6).

Suppression (Sec. 3, 6): the *other* wheel on that bogie is re-commanded by an amount proportional to
the bogie angle and rate. Which way? Take the bogie with its two wheels as one free body, pinned at its
pivot B (no moment about the pivot axis, body y). With the lifted wheel off the ground, the only
ground force on it is at the other wheel's contact point C, which lies *below* B (z down: ``r_BC,z =
+h > 0``). A traction force ``F_x`` along body +x there gives a moment ``M_y = r_z F_x - r_x F_z``
whose traction part ``h F_x`` is positive for forward traction; positive M_y turns the bogie towards
+rho (conventions §3: R_y(+a) lifts the +x end), i.e. lifts the middle wheel and lowers the rear one.
Drive torques are internal to the body and do not enter. The traction of a wheel grows with its
commanded rate relative to the rover's motion (signed, conventions §8), so

    increasing the other wheel's signed rate -> more +x traction -> +M_y -> rho grows.

Hence the correction, on the other wheel of the bogie, in rad/s and whatever the driving direction,

    delta = -cap * (gain_angle * rho + gain_rate * rho_dot),

kept of the lowering sign (<= 0 for a middle wheelie, >= 0 for a rear one) and within
``max_correction * cap``. Driving forward with an LM wheelie this *slows LR* (it drags, the bogie's
nose goes down); driving backward it speeds LR up in reverse (backward traction, again -M_y). For a
rear wheelie (rho < 0) it speeds LM up forward (slows it in reverse). A corrected wheel never reverses
(its rate stops at 0), and if the corrected wheel would exceed the cap all six rates are scaled by the
same factor so the fastest is at the cap, which keeps the relative correction.

Everything here works in the paper's internal frame (bogie wheels 3-6); the controller converts for a
reversed rover (conventions §9), where the flags f_wheelie_lr / f_wheelie_rr mark the bogie's outer
wheel (the user's front wheel).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .params import WheelieParams

__all__ = ["WheelieStats", "WheelieSuppressor", "wheelie_events"]

#: Internal wheel indices (middle, rear) of the (left, right) bogies.
_MID = (2, 3)
_REAR = (4, 5)


class WheelieSuppressor:
    """Stateful per-cycle detector and corrector (module docstring for the physics and signs).

    ``active`` (the detections) and ``lifted`` (the wheels suspected lifted) are ``[lm, lr, rm, rr]``
    in the internal frame. A wheel is suspected lifted while it is detected, or, whatever the bogie
    rate, while its |current| is below ``current_threshold`` with its bogie turned beyond
    ``angle_threshold`` in the sense that lifts it: a wheel lifted on a steady bogie is reported
    though the detection rule (which needs the onset rate, Sec. 3) does not correct it. ``lifted`` is
    reported even with suppression disabled.
    """

    __slots__ = ("p", "active", "lifted")

    def __init__(self, params: WheelieParams) -> None:
        self.p = params
        self.active = [False, False, False, False]
        self.lifted = [False, False, False, False]

    def reset(self) -> None:
        """Forget the detections (a new step, or a sample whose bogie angles are not to be trusted)."""
        self.active = [False, False, False, False]
        self.lifted = [False, False, False, False]

    def update(
        self,
        rho: Sequence[float],
        rho_dot: Sequence[float],
        current: Sequence[float],
        theta_dot: Sequence[float],
        cap: float,
        correct: bool = True,
    ) -> tuple[Sequence[float], list[bool], float]:
        """One control cycle, internal frame: bogie angles ``rho`` and rates ``rho_dot`` (left,
        right), the six drive ``current`` values (A), the six commanded rates ``theta_dot`` (rad/s),
        the wheel-rate ``cap``. ``correct`` false (a sample TRCTL does not drive adaptively) keeps
        the detection going but changes no rate. Returns the corrected rates, the correction flags
        ``[lm, lr, rm, rr]`` (all false when not correcting) and the uniform factor applied to keep
        the cap (1 if none). Non-finite inputs never detect (comparisons with NaN are false) and
        clear a detection."""
        p = self.p
        a_on, r_on, i_thr, rel = p.angle_threshold, p.rate_threshold, p.current_threshold, p.release_angle
        act = self.active
        if -a_on <= rho[0] <= a_on and -a_on <= rho[1] <= a_on and not (act[0] or act[1] or act[2] or act[3]):
            # both bogies within the onset angle and nothing detected: nothing to detect, lift or correct
            self.lifted = [False, False, False, False]
            return theta_dot, [False, False, False, False], 1.0
        on = p.enabled
        lifted = [False, False, False, False]
        td: Sequence[float] = theta_dot
        out: list[float] = []
        corrected = False
        for s in (0, 1):
            r, rd = rho[s], rho_dot[s]
            m, q = _MID[s], _REAR[s]
            low_mid, low_rear = abs(current[m]) < i_thr, abs(current[q]) < i_thr
            mid = on and low_mid and ((r > a_on and rd > r_on) or (act[2 * s] and r > rel))
            rear = on and low_rear and ((r < -a_on and rd < -r_on) or (act[2 * s + 1] and r < -rel))
            act[2 * s], act[2 * s + 1] = mid, rear
            lifted[2 * s] = mid or (low_mid and r > a_on)
            lifted[2 * s + 1] = rear or (low_rear and r < -a_on)
            if not (correct and (mid or rear)):
                continue
            delta = -cap * (p.gain_angle * r + p.gain_rate * rd)
            lim = p.max_correction * cap
            if mid:  # lower the middle wheel: other (rear) wheel's signed rate down
                delta, other = min(0.0, max(-lim, delta)), q
            else:  # lower the rear wheel: other (middle) wheel's signed rate up
                delta, other = max(0.0, min(lim, delta)), m
            if not math.isfinite(delta) or delta == 0.0:
                continue
            if not corrected:
                td = out = list(td)  # the caller's sequence is never changed
            nominal = out[other]
            new = nominal + delta
            if nominal * new < 0.0:  # never reverse the wheel
                new = 0.0
            out[other] = new
            corrected = True
        self.lifted = lifted
        f = 1.0
        if corrected:
            peak = max(abs(t) for t in td)
            if peak > cap:
                f = cap / peak
                td = [t * f for t in td]
        return td, (list(act) if correct else [False, False, False, False]), f


@dataclass(frozen=True)
class WheelieStats:
    """Wheelie detections over a run (paper Table 2: 2.7 s mean duration, 4.6 m mean distance).

    An event is a maximal run of samples with any wheelie flag set; its duration runs from its first
    flagged sample to the first sample after it (or the last sample of the run). ``mean_distance`` is
    the distance driven (odometry span of the run) per detection, as ``trctl info`` reports it (NaN
    without detections)."""

    n_events: int
    durations: np.ndarray
    onset_time: np.ndarray
    onset_odometry: np.ndarray
    mean_duration: float
    mean_distance: float


def wheelie_events(time: np.ndarray, odometry: np.ndarray, flags: np.ndarray) -> WheelieStats:
    """Count wheelie detections: ``time`` (N,) s, ``odometry`` (N,) m, ``flags`` (N,) or (N, k) bool
    (any column set counts). Vectorised; non-finite times or odometry give NaN for the events they
    touch, never an exception."""
    t = np.asarray(time, dtype=float).reshape(-1)
    od = np.asarray(odometry, dtype=float).reshape(-1)
    f: np.ndarray = np.asarray(flags, dtype=bool)
    if f.ndim == 2:
        f = np.asarray(f.any(axis=1))
    if not (t.shape == od.shape == f.shape):
        raise ValueError(f"wheelie_events: time {t.shape}, odometry {od.shape}, flags {f.shape} differ")
    edges = np.diff(np.concatenate([[False], f, [False]]).astype(np.int8))
    on = np.flatnonzero(edges == 1)
    off = np.flatnonzero(edges == -1)  # index of the first sample after the event (may be N)
    end_t = t[np.minimum(off, t.size - 1)] if t.size else t
    dur = end_t - t[on] if on.size else np.zeros(0)
    span = float(od[-1] - od[0]) if od.size else math.nan
    return WheelieStats(
        n_events=int(on.size),
        durations=dur,
        onset_time=t[on],
        onset_odometry=od[on],
        mean_duration=float(dur.mean()) if dur.size else math.nan,
        mean_distance=span / on.size if on.size else math.nan,
    )
