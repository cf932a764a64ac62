"""Inputs of the numerical core: the sensed rover state and the drive command (conventions §4, §6)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["RoverState", "DriveCommand"]

_SHAPES = (("omega", 3), ("beta", 0), ("beta_dot", 0), ("rho", 2), ("rho_dot", 2), ("psi", 6))


def _as_samples(name: str, value: object, width: int) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if width == 0:
        if a.ndim == 1:
            return a
        if a.ndim > 1:
            raise ValueError(f"{name}: expected a scalar or shape (N,), got {a.shape}")
        return a.reshape(1)
    if a.ndim == 1 and a.shape[0] == width:
        return a.reshape(1, width)
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"{name}: expected shape ({width},) or (N, {width}), got {a.shape}")
    return a


@dataclass(frozen=True)
class RoverState:
    """Sensed state, one row per sample (leading axis N; scalars and single rows broadcast).

    - ``omega`` (N, 3): body attitude rates (omega_x, omega_y, omega_z), rad/s, body axes.
    - ``beta``, ``beta_dot`` (N,): rocker (differential) angle and rate; +beta raises LF.
    - ``rho``, ``rho_dot`` (N, 2): (left, right) bogie angles and rates; +rho raises the middle wheel.
    - ``psi`` (N, 6): steering angles in wheel order LF, RF, LM, RM, LR, RR; +psi steers right.

    Signs are those of conventions §4, in the user's frame (§9 for reversed rovers).

    A state built from one sample without a sample axis (every field a scalar or a single row such as
    ``omega=[0, 0.01, 0]``) is ``scalar``: the core's public functions then return one sample without
    a sample axis too (``(6,)`` rather than ``(1, 6)``).
    """

    omega: np.ndarray = field(default_factory=lambda: np.zeros(3))
    beta: np.ndarray = field(default_factory=lambda: np.zeros(()))
    beta_dot: np.ndarray = field(default_factory=lambda: np.zeros(()))
    rho: np.ndarray = field(default_factory=lambda: np.zeros(2))
    rho_dot: np.ndarray = field(default_factory=lambda: np.zeros(2))
    psi: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        # Runs once per 8 Hz cycle in the controller, so it is written for N = 1 as much as for N = 1e6.
        arrays = []
        n = 1
        scalar = True
        for k, w in _SHAPES:
            v = getattr(self, k)
            a = _as_samples(k, v, w)
            if scalar and np.ndim(v) != (0 if w == 0 else 1):
                scalar = False
            m = a.shape[0]
            if m != 1 and m != n:
                if n != 1:
                    raise ValueError(f"RoverState: inconsistent sample counts ({n} and {m}, {k})")
                n = m
            # an array made here from a scalar or list is private; a caller's array is copied unless it
            # is already a read-only, contiguous owner (another RoverState's), so nothing aliases
            arrays.append((k, a, not isinstance(v, np.ndarray)))
        for k, a, private in arrays:
            if a.shape[0] != n:
                a = np.array(np.broadcast_to(a, (n, *a.shape[1:])))
            elif not private and not (a.flags.c_contiguous and not a.flags.writeable and a.base is None):
                a = np.array(a, dtype=float, order="C")
            a.flags.writeable = False
            object.__setattr__(self, k, a)
        object.__setattr__(self, "_scalar", scalar)

    @property
    def scalar(self) -> bool:
        """True when the state was given as one sample without a sample axis (class docstring)."""
        return bool(self.__dict__.get("_scalar", False))

    @property
    def n(self) -> int:
        """Number of samples."""
        return self.beta.shape[0]

    def finite(self) -> np.ndarray:
        """``(N,)`` True where every field of the sample is finite."""
        ok = np.isfinite(self.beta) & np.isfinite(self.beta_dot)
        for a in (self.omega, self.rho, self.rho_dot, self.psi):
            ok &= np.isfinite(a).all(axis=1)
        return ok

    def take(self, idx: np.ndarray | slice | int) -> RoverState:
        """A sub-state of some samples."""
        s = idx if not isinstance(idx, int) else slice(idx, idx + 1)
        return RoverState(**{k: getattr(self, k)[s] for k, _ in _SHAPES})


@dataclass(frozen=True)
class DriveCommand:
    """The active drive primitive (conventions §6).

    - ``radius``: signed turn radius, m; ``math.inf`` straight, ``0`` turn in place, ``r > 0`` right
      turn (ICR at body (0, r)).
    - ``direction``: +1 / -1; the sign of xdot for arcs and straight driving, the sign of omega_z
      (+1 turns right) for a turn in place.
    - ``theta_dot_max``: optional override of the geometry's wheel-rate cap, rad/s.
    """

    radius: float = math.inf
    direction: int = 1
    theta_dot_max: float | None = None

    def __post_init__(self) -> None:
        r = float(self.radius)
        if math.isnan(r):
            raise ValueError("radius: must not be NaN (use math.inf for straight driving)")
        if math.isinf(r):
            r = math.inf  # -inf is the same straight line
        object.__setattr__(self, "radius", r)
        if self.direction not in (1, -1):
            raise ValueError(f"direction: must be +1 or -1, got {self.direction!r}")
        object.__setattr__(self, "direction", int(self.direction))
        if self.theta_dot_max is not None:
            t = float(self.theta_dot_max)
            if not (math.isfinite(t) and t > 0):
                raise ValueError(f"theta_dot_max: must be finite and > 0, got {self.theta_dot_max!r}")
            object.__setattr__(self, "theta_dot_max", t)

    @property
    def is_straight(self) -> bool:
        return math.isinf(self.radius)

    @property
    def is_turn_in_place(self) -> bool:
        return self.radius == 0.0

    def cap(self, geom_theta_dot_max: float) -> float:
        """The wheel-rate cap in force for this command."""
        return geom_theta_dot_max if self.theta_dot_max is None else self.theta_dot_max

    def reversed_frame(self) -> DriveCommand:
        """The same motion described in a frame turned 180 deg about z (conventions §9)."""
        if self.is_turn_in_place:
            return self
        r = self.radius if self.is_straight else -self.radius
        return DriveCommand(r, -self.direction, self.theta_dot_max)
