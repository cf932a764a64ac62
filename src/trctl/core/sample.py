"""One sample at a time: ``contact_angles`` + ``wheel_rates`` for the 8 Hz control loop.

The batch functions pay for their generality (a ``RoverState``, result dataclasses, broadcasting) on
every call: tens of microseconds at N = 1, a large share of one control cycle in Python.
``SampleSolver`` runs the *same* compiled passes, rules and frame conversion (conventions §9) in one
compiled call (``_kernel.sample_kernel``) on arrays it allocates once per command;
``tests/test_sample.py`` proves its results equal to the batch functions' bit for bit, including bad
inputs and reversed rovers.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from . import _kernel, frames
from .ackermann import planar_internal, rolling_sense
from .contact import MIN_SPEED_FRACTION
from .geometry import RoverGeometry
from .state import DriveCommand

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
        self._L, self._lim = _kernel.link_table(geom)
        self._x = np.zeros(_kernel.SAMPLE_IN)
        self._f = np.empty(_kernel.SAMPLE_F)
        self._b = np.empty(_kernel.SAMPLE_B, dtype=bool)
        self._cmd: DriveCommand | None = None  # the command the per-command constants below are for
        self._par = np.zeros(_kernel.SAMPLE_PAR)
        self._sigma = self._planar = np.zeros(6)
        self._turn = False
        self._set_command(None)

    def solve(
        self,
        cmd: DriveCommand | None,
        omega: Sequence[float] | np.ndarray,
        beta: float,
        beta_dot: float,
        rho: Sequence[float] | np.ndarray,
        rho_dot: Sequence[float] | np.ndarray,
        psi: Sequence[float] | np.ndarray,
        fallback: Sequence[float] | np.ndarray,
        *,
        rates: bool = True,
    ) -> SampleResult:
        """Contact angles (Sec. 2.6, flat-ground velocity of ``cmd``; ``fallback`` (6,) for the wheels
        that fail) and, if ``rates`` and ``cmd`` is not a turn in place, the TRCTL rates (Sec. 2.7);
        otherwise the planar rates. ``cmd=None`` (not driving) estimates nothing: it gives
        ``inputs_valid``, the fallback angles and zero rates. Inputs are sequences in the user's
        frame (``RoverState``'s fields, one row): ``omega`` (3,), ``beta``, ``beta_dot``, ``rho`` and
        ``rho_dot`` (2,), ``psi`` (6,); ``rates`` asks for step (1)-(2) rates."""
        f = np.empty(_kernel.SAMPLE_F)
        b = np.empty(_kernel.SAMPLE_B, dtype=bool)
        self._run(cmd, omega, beta, beta_dot, rho, rho_dot, psi, fallback, rates, f, b)
        return SampleResult(
            f[0:6],
            b[0:6],
            b[6:12],
            f[6:12],
            float(f[12]),
            float(f[13]),
            float(f[14]),
            int(f[15]),
            b[12:18],
            bool(b[18]),
            bool(b[19]),
        )

    def solve_lists(
        self,
        cmd: DriveCommand | None,
        omega: Sequence[float] | np.ndarray,
        beta: float,
        beta_dot: float,
        rho: Sequence[float] | np.ndarray,
        rho_dot: Sequence[float] | np.ndarray,
        psi: Sequence[float] | np.ndarray,
        fallback: Sequence[float] | np.ndarray,
        rates: bool = True,
    ) -> tuple[list[float], list[bool]]:
        """``solve`` (same parameters ``cmd``, ``omega``, ``beta``, ``beta_dot``, ``rho``, ``rho_dot``,
        ``psi``, ``fallback``, ``rates``) with its results as two flat Python lists, for a caller
        that goes on in Python (the controller): floats ``eta`` (6), ``theta_dot`` (6), ``xdot``,
        ``zdot``, ``omega_z``, ``limiting_wheel``; flags ``contact_failed`` (6), ``inputs_valid``
        (6), ``rate_failed`` (6), ``fallback``, ``scaled``. The same bits as ``solve``."""
        f, b = self._f, self._b  # reused: the lists below are copies
        self._run(cmd, omega, beta, beta_dot, rho, rho_dot, psi, fallback, rates, f, b)
        return f.tolist(), b.tolist()

    def _run(
        self,
        cmd: DriveCommand | None,
        omega: Sequence[float] | np.ndarray,
        beta: float,
        beta_dot: float,
        rho: Sequence[float] | np.ndarray,
        rho_dot: Sequence[float] | np.ndarray,
        psi: Sequence[float] | np.ndarray,
        fallback: Sequence[float] | np.ndarray,
        rates: bool,
        f: np.ndarray,
        b: np.ndarray,
    ) -> None:
        if cmd is not self._cmd:
            self._set_command(cmd)
        x = self._x
        x[0:3] = omega
        x[3] = beta
        x[4] = beta_dot
        x[5:7] = rho
        x[7:9] = rho_dot
        x[9:15] = psi
        x[15:21] = fallback
        par = self._par
        par[9] = 0.0 if cmd is None else (2.0 if rates and not self._turn else 1.0)
        _kernel.sample_kernel(x, par, self._L, self._lim, self._sigma, self._planar, f, b)

    def _set_command(self, cmd: DriveCommand | None) -> None:
        """Per-command constants (internal command, planar rates, rolling sense, cap), kept while the
        command stays the same object (the loop asks for one command for many cycles)."""
        g = self.geom
        par = self._par
        if cmd is None:
            cap = g.theta_dot_max
            par[0:3] = 0.0
            par[6:9] = (1.0, 0.0, 1.0)
            self._turn = False
        else:
            ci = frames.cmd_in(g, cmd)
            pl = planar_internal(g, ci)
            cap = cmd.cap(g.theta_dot_max)
            par[0:3] = (pl.xdot, pl.omega_z, pl.xdot)  # the flat-ground velocity of O is (xdot, 0, 0)
            par[6:9] = (float(ci.is_straight), 0.0 if ci.is_straight else ci.radius, float(ci.direction))
            self._sigma = rolling_sense(g, ci)
            self._planar = pl.theta_dot
            self._turn = ci.is_turn_in_place
        par[3] = MIN_SPEED_FRACTION * g.R_w * cap
        par[4] = g.R_w
        par[5] = cap
        par[10] = float(g.reversed)
        self._cmd = cmd
