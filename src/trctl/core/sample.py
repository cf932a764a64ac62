"""One sample at a time: ``contact_angles`` + ``wheel_rates`` for the 8 Hz control loop.

The batch functions pay for their generality (a ``RoverState``, result dataclasses, broadcasting) on
every call: tens of microseconds at N = 1, a large share of one control cycle in Python.
``SampleSolver`` runs the *same* compiled kernels, rules and frame conversion (conventions §9) on
arrays it allocates once; ``tests/test_sample.py`` proves its results equal to the batch functions',
including bad inputs and reversed rovers. Without numba it calls the batch functions.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import _kernel, frames
from .ackermann import planar_internal, rolling_sense
from .contact import MIN_SPEED_FRACTION, contact_angles
from .geometry import RoverGeometry
from .rates import wheel_rates
from .state import DriveCommand, RoverState

__all__ = ["SampleResult", "SampleSolver"]


class SampleResult(NamedTuple):
    """One sample's results, user frame; arrays are (6,) in wheel order LF, RF, LM, RM, LR, RR.

    ``inputs_valid``: each wheel's inputs are finite and in range (``contact.input_valid``). The rate
    fields are those of ``WheelRates``; with ``rates=False`` they are the planar rates (``fallback``).
    """

    eta: np.ndarray
    contact_failed: np.ndarray
    inputs_valid: np.ndarray
    theta_dot: np.ndarray
    xdot: float
    zdot: float
    omega_z: float
    limiting_wheel: int
    rate_failed: np.ndarray
    fallback: bool
    scaled: bool


class SampleSolver:
    """Contact angles and wheel rates of one sample, for one rover, with no per-call set-up."""

    def __init__(self, geom: RoverGeometry) -> None:
        self.geom = geom
        self._omega = np.zeros((1, 3))
        self._beta = np.zeros(1)
        self._beta_dot = np.zeros(1)
        self._rho = np.zeros((1, 2))
        self._rho_dot = np.zeros((1, 2))
        self._psi = np.zeros((1, 6))
        self._fb = np.zeros((1, 6))
        self._v = np.zeros((1, 3))
        self._no_fail = np.zeros(6, dtype=bool)
        self._cmd: DriveCommand | None = None  # the command the per-command constants below are for
        self._per_cmd: tuple = ()
        if _kernel.AVAILABLE:
            self._L, self._lim = _kernel.link_table(geom)

    def solve(
        self,
        cmd: DriveCommand | None,
        omega,
        beta: float,
        beta_dot: float,
        rho,
        rho_dot,
        psi,
        fallback,
        *,
        rates: bool = True,
    ) -> SampleResult:
        """Contact angles (Sec. 2.6, flat-ground velocity of ``cmd``; ``fallback`` (6,) for the wheels
        that fail) and, if ``rates`` and ``cmd`` is not a turn in place, the TRCTL rates (Sec. 2.7);
        otherwise the planar rates. ``cmd=None`` (not driving) estimates nothing: it gives
        ``inputs_valid``, the fallback angles and zero rates. Inputs are sequences in the user's
        frame (``RoverState``'s fields, one row)."""
        g = self.geom
        if not _kernel.AVAILABLE:
            return self._via_batch(cmd, omega, beta, beta_dot, rho, rho_dot, psi, fallback, rates)
        o, b, bd, r, rd, p, fb = (
            self._omega, self._beta, self._beta_dot, self._rho, self._rho_dot, self._psi, self._fb
        )  # fmt: skip
        o[0] = omega
        b[0] = beta
        bd[0] = beta_dot
        r[0] = rho
        rd[0] = rho_dot
        p[0] = psi
        fb[0] = fallback
        if g.reversed:
            o, b, bd, r, rd, p = frames.arrays_in(g, o, b, bd, r, rd, p)
            fb = frames.wheels_in(g, fb, odd=True)
        ci, pl, sense, cap = self._constants(cmd)
        eta, cfail, valid = _kernel.contact_kernel(
            o, b, bd, r, rd, p, self._v, fb, MIN_SPEED_FRACTION * g.R_w * cap, self._L, self._lim
        )
        if ci is None:
            return self._idle(fallback, frames.wheels_out(g, valid[0], odd=False))
        if not rates or ci.is_turn_in_place:
            k = int(np.argmax(np.abs(pl.theta_dot)))
            return self._out(eta[0], cfail[0], valid[0], pl.theta_dot, pl.xdot, 0.0, pl.omega_z, k,
                             self._no_fail, True, False)  # fmt: skip
        td, xd, zd, wz, k, rf, fbk, sc = _kernel.rates_kernel(
            o, b, bd, r, rd, p, eta, self._L, self._lim, g.R_w, cap, ci.is_straight,
            0.0 if ci.is_straight else ci.radius, float(ci.direction),
            sense, pl.theta_dot, pl.xdot, pl.omega_z,
        )  # fmt: skip
        return self._out(eta[0], cfail[0], valid[0], td[0], float(xd[0]), float(zd[0]), float(wz[0]),
                         int(k[0]), rf[0], bool(fbk[0]), bool(sc[0]))  # fmt: skip

    def _constants(self, cmd: DriveCommand | None) -> tuple:
        """Internal command, planar rates, rolling sense and cap of ``cmd``, kept while it stays the
        same (the loop asks for one command for many cycles; hashing it each cycle costs)."""
        if cmd is not self._cmd or not self._per_cmd:
            g = self.geom
            if cmd is None:
                self._per_cmd = (None, None, None, g.theta_dot_max)
                self._v[0, 0] = 0.0
            else:
                ci = frames.cmd_in(g, cmd)
                pl = planar_internal(g, ci)
                self._per_cmd = (ci, pl, rolling_sense(g, ci), cmd.cap(g.theta_dot_max))
                self._v[0, 0] = pl.xdot  # the flat-ground velocity of O (eqs 10-12)
            self._cmd = cmd
        return self._per_cmd

    def _out(self, eta, cfail, valid, td, xd, zd, wz, k, rfail, fallback, scaled) -> SampleResult:
        g = self.geom
        if g.reversed:
            eta = frames.wheels_out(g, eta, odd=True)
            cfail = frames.wheels_out(g, cfail, odd=False)
            valid = frames.wheels_out(g, valid, odd=False)
            td = frames.wheels_out(g, td, odd=True)
            rfail = frames.wheels_out(g, rfail, odd=False)
            xd = -xd
            k = int(frames.wheel_index_out(g, k)) if k >= 0 else k
        return SampleResult(eta, cfail, valid, td, xd, zd, wz, k, rfail, fallback, scaled)

    def _idle(self, fallback, valid) -> SampleResult:
        fb = np.asarray(fallback, dtype=float)
        fb = np.where(np.isfinite(fb), fb, 0.0)
        return SampleResult(
            fb, self._no_fail, valid, np.zeros(6), 0.0, 0.0, 0.0, -1, self._no_fail, True, False
        )

    def _via_batch(self, cmd, omega, beta, beta_dot, rho, rho_dot, psi, fallback, rates) -> SampleResult:
        from .contact import input_valid

        g = self.geom
        st = RoverState(omega=omega, beta=beta, beta_dot=beta_dot, rho=rho, rho_dot=rho_dot, psi=psi)
        valid = frames.wheels_out(g, input_valid(g, frames.state_in(g, st))[0], odd=False)
        c = cmd if cmd is not None else DriveCommand()
        ca = contact_angles(g, st, c, fallback=np.asarray(fallback, dtype=float))
        if cmd is None:
            return self._idle(fallback, valid)
        if not rates or cmd.is_turn_in_place:
            from .ackermann import planar_rates

            pr = planar_rates(g, cmd)
            return SampleResult(ca.eta[0], ca.failed[0], valid, pr.theta_dot, pr.xdot, 0.0, pr.omega_z,
                                int(np.argmax(np.abs(pr.theta_dot))), self._no_fail, True, False)  # fmt: skip
        w = wheel_rates(g, st, ca.eta, cmd)
        return SampleResult(ca.eta[0], ca.failed[0], valid, w.theta_dot[0], float(w.xdot[0]),
                            float(w.zdot[0]), float(w.omega_z[0]), int(w.limiting_wheel[0]), w.failed[0],
                            bool(w.fallback[0]), bool(w.scaled[0]))  # fmt: skip
