"""Torque-feedback TRCTL (paper Sec. 7.1): TRCTL's no-slip rates plus a bounded per-wheel correction.

The paper closes with a proposed variant that "incorporates torque feedback into wheel speed
commanding to better achieve desired torque at each wheel as a function of contact angle". trctl's
design, stated here and in ``docs/user-guide.md`` §3:

1. **Feed-forward**: TRCTL's rates ``theta_dot_i`` (Sec. 2.7), unchanged.
2. **Desired torque** ``tau*_i``: the drive torque of the quasi-static contact-force distribution of
   ``trctl.core.traction`` (equilibrium of the rover, its bogies and its differential at the estimated
   contact angles, attitude and suspension; the least weighted sum of squared contact forces, by
   default the summed squared resultant). It needs the rover's mass, centre of mass and gravity
   (``TorqueFeedbackParams``).
3. **Measured torque** ``tau_i`` from the signed drive current ``I_i`` through the motor model
   ``tau = sign(I) max(|I| - I_0, 0) k_tau`` (``torque_per_amp`` k_tau at the wheel,
   ``no_load_current`` I_0), as motor controllers report current with the torque's sign.
4. **Correction** of the redistribution only: ``e_i = (tau*_i - tau_i) - mean_j (tau*_j - tau_j)`` (a
   common offset, such as rolling resistance the statics do not model, moves no wheel), then
   ``u_i = gain * cap * e_i / tau_ref`` with ``tau_ref = m g R_w / 6`` (a wheel's share of the weight as
   a torque), low-passed with time constant ``filter_tau`` and clipped to ``max_correction * cap``.
   A wheel that should push harder than it does is sped up relative to the others: ``theta_dot_i + u_i``.
5. **Guarantees kept**: no wheel is reversed against its feed-forward sense; if any command exceeds
   the cap all six are scaled down together (the motion stays one motion); the correction is applied
   only on ADAPTIVE samples (planar fallbacks, turns in place and bad input get TRCTL's own output, the
   correction decaying meanwhile), and not at all while any current or contact angle is non-finite (a
   failed current sensor: ``failed``; the correction restarts from 0). With ``gain = 0`` the commands
   equal TRCTL's exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.geometry import RoverGeometry
from ..core.state import RoverState
from ..core.traction import quasi_static_forces

__all__ = ["TorqueFeedback", "TorqueFeedbackResult", "measured_torque"]


def measured_torque(current: Sequence[float], torque_per_amp: float, no_load_current: float) -> list[float]:
    """Drive torques (N m) from signed currents (A) by the motor model of the module docstring.

    Parameters: ``current`` — six signed drive currents, A; ``torque_per_amp`` — wheel torque per amp
    above the no-load current, N m/A; ``no_load_current`` — A.

    >>> [round(x, 9) for x in measured_torque([1.05, -0.55, 0.0, 0.05, 2.05, math.nan], 10.0, 0.05)]
    [10.0, -5.0, 0.0, 0.0, 20.0, nan]
    """
    out = []
    for c in current:
        m = abs(c) - no_load_current
        out.append(math.copysign(m * torque_per_amp, c) if m > 0 else (0.0 if m == m else math.nan))
    return out


@dataclass(slots=True)
class TorqueFeedbackResult:
    """One cycle of the feedback: commands and the telemetry it adds (six values each, wheel order)."""

    theta_dot: list[float]
    desired: list[float]
    measured: list[float]
    correction: list[float]
    failed: bool


class TorqueFeedback:
    """The stateful correction of the module docstring for rover ``geom``.

    Parameters: ``geom`` — the rover; ``gain`` — fraction of the cap per ``tau_ref`` of torque error;
    ``max_correction`` — fraction of the cap; ``filter_tau`` — s; ``mass`` — kg; ``com`` — centre of mass
    from O, body axes, m; ``gravity`` — m/s^2; ``torque_per_amp`` — N m/A; ``no_load_current`` — A;
    ``weights`` — the objective's ``(w_T, w_N, w_S)`` (``trctl.core.traction``).
    """

    def __init__(
        self,
        geom: RoverGeometry,
        *,
        gain: float,
        max_correction: float,
        filter_tau: float,
        mass: float,
        com: tuple[float, float, float],
        gravity: float,
        torque_per_amp: float,
        no_load_current: float,
        weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
    ) -> None:
        self.geom = geom
        self.gain, self.max_correction, self.filter_tau = gain, max_correction, filter_tau
        self.mass, self.com, self.gravity = mass, com, gravity
        self.torque_per_amp, self.no_load_current, self.weights = torque_per_amp, no_load_current, weights
        self.tau_ref = mass * gravity * geom.R_w / 6.0
        self.reset()

    def reset(self) -> None:
        """Forget the filtered correction (a new step)."""
        self._u = [0.0] * 6

    def update(
        self,
        theta_dot: Sequence[float],
        cap: float,
        dt: float,
        *,
        eta: Sequence[float],
        beta: float,
        rho: Sequence[float],
        psi: Sequence[float],
        roll: float,
        pitch: float,
        current: Sequence[float],
        apply: bool,
    ) -> TorqueFeedbackResult:
        """One cycle: ``theta_dot`` the feed-forward (rad/s, user frame) under ``cap``; ``dt`` the cycle's
        time step (s); the estimated contact angles ``eta`` and the sensed ``beta``, ``rho``, ``psi``,
        ``roll``, ``pitch`` (rad) and signed ``current`` (A); ``apply`` False on samples that are not
        TRCTL's (planar, bad input): the correction decays and the feed-forward passes unchanged."""
        td = [float(v) for v in theta_dot]
        tau = measured_torque(current, self.torque_per_amp, self.no_load_current)
        failed = not all(map(math.isfinite, tau))
        ok = apply and not failed and all(map(math.isfinite, eta))
        if ok:
            st = RoverState(
                beta=np.array([beta]), rho=np.asarray(rho, dtype=float), psi=np.asarray(psi, dtype=float)
            )
            f = quasi_static_forces(
                self.geom, st, np.asarray(eta, dtype=float), roll, pitch, mass=self.mass, com=self.com,
                gravity=self.gravity, weights=self.weights,
            )  # fmt: skip
            desired = f.torque[0].tolist()
            ok = all(map(math.isfinite, desired))
        else:
            desired = [math.nan] * 6
        a = dt / (self.filter_tau + dt) if dt > 0 else 0.0
        lim = self.max_correction * cap
        if ok:
            err = [desired[i] - tau[i] for i in range(6)]
            mean = sum(err) / 6.0
            k = self.gain * cap / self.tau_ref
            target = [min(lim, max(-lim, k * (e - mean))) for e in err]
        else:
            target = [0.0] * 6
        u = self._u = [self._u[i] + a * (target[i] - self._u[i]) for i in range(6)]
        if not apply or not ok:  # not TRCTL's sample, or nothing to trust: TRCTL's own rates
            if not ok:
                self._u = [0.0] * 6
            return TorqueFeedbackResult(td, desired, tau, [0.0] * 6, failed)
        out = []
        for i in range(6):
            v = td[i] + u[i]
            if td[i] > 0.0 and v < 0.0 or td[i] < 0.0 and v > 0.0 or td[i] == 0.0:
                v = 0.0 if td[i] != 0.0 else td[i]  # never against the wheel's rolling sense
            out.append(v)
        big = max(abs(v) for v in out)
        if big > cap:
            s = cap / big
            out = [v * s for v in out]
        return TorqueFeedbackResult(out, desired, tau, [out[i] - td[i] for i in range(6)], failed)
