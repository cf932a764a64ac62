"""Visual odometry emulated on the physics testbed: the true body velocity, degraded as a VO system is.

``VOEmulation`` (a ``DriveOptions`` field) says how: a fix every ``1 / rate_hz`` seconds of the true
velocity of O in body axes (conventions §6, from the plant's ground truth), plus Gaussian noise of SD
``noise`` (m/s per axis) and a constant ``bias`` (m/s), delivered ``latency`` seconds after its capture
(stamped with the capture time, as a VO pipeline stamps its images), each fix lost with probability
``dropout``. ``VOSource`` holds the fixes in flight; the drive loop hands each one to the controller as
``ControllerSample.velocity_fix`` in the first cycle at or after its delivery time. Draws come from
``seed``, so runs are reproducible.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["VOEmulation", "VOSource"]


@dataclass(frozen=True)
class VOEmulation:
    """How VO is emulated (module docstring): ``rate_hz`` (fixes per second), ``latency`` (s),
    ``noise`` (m/s, SD per axis), ``bias`` (m/s, body axes), ``dropout`` (probability a fix is lost),
    ``seed``."""

    rate_hz: float = 1.0
    latency: float = 0.5
    noise: float = 0.002
    bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    dropout: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and 0 < self.rate_hz <= 100):
            raise ValueError(f"vo rate_hz: must lie in (0, 100] Hz, got {self.rate_hz!r}")
        if not (math.isfinite(self.latency) and 0 <= self.latency <= 60):
            raise ValueError(f"vo latency: must lie in [0, 60] s, got {self.latency!r}")
        if not (math.isfinite(self.noise) and 0 <= self.noise <= 10):
            raise ValueError(f"vo noise: must lie in [0, 10] m/s, got {self.noise!r}")
        if len(self.bias) != 3 or not all(math.isfinite(b) and abs(b) <= 10 for b in self.bias):
            raise ValueError(f"vo bias: three finite values within 10 m/s, got {self.bias!r}")
        if not (0 <= self.dropout <= 1):
            raise ValueError(f"vo dropout: must lie in [0, 1], got {self.dropout!r}")


class VOSource:
    """The fixes of one drive (module docstring).

    Parameters: ``spec`` — the emulation; ``t0`` — sample time of the drive's start (the first capture).
    """

    def __init__(self, spec: VOEmulation, t0: float) -> None:
        self.spec = spec
        self._rng = np.random.default_rng(spec.seed)
        self._next = float(t0)
        self._pending: deque[tuple[float, tuple[float, float, float, float]]] = deque()

    def due(self, t: float) -> bool:
        """Whether a capture falls due at sample time ``t`` (the loop then calls ``capture``)."""
        return t >= self._next - 1e-9

    def capture(self, t: float, v_true: np.ndarray) -> None:
        """Capture a fix of the true body velocity ``v_true`` (m/s) at sample time ``t``."""
        sp = self.spec
        self._next = t + 1.0 / sp.rate_hz
        noise = self._rng.normal(0.0, sp.noise, 3) if sp.noise > 0 else np.zeros(3)
        lost = bool(self._rng.random() < sp.dropout)
        if lost:
            return
        v = np.asarray(v_true, dtype=float) + noise + np.asarray(sp.bias, dtype=float)
        self._pending.append((t + sp.latency, (t, float(v[0]), float(v[1]), float(v[2]))))

    def deliver(self, t: float) -> tuple[float, float, float, float] | None:
        """The newest fix whose delivery time has come by sample time ``t`` (older ones are dropped: the
        controller takes one fix a cycle), or ``None``."""
        out = None
        while self._pending and self._pending[0][0] <= t + 1e-9:
            out = self._pending.popleft()[1]
        return out
