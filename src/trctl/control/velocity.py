"""A measured body velocity for the contact-angle estimate: visual odometry held between fixes by the gyro.

TRCTL's contact angles assume the flat-ground velocity of eq 10 (O moves along body x at the planar
speed). Where a measured velocity of O is available — visual odometry (VO) at a low rate, arriving
late — it can replace that assumption (``trctl.contact_angles_for_velocity``). ``VelocityEstimator``
keeps such a measurement usable between fixes:

- a fix is the velocity of O in body axes (user frame, conventions §6) at its capture time;
- between fixes the world velocity is held and the body turns under it, so the body-frame velocity
  turns the other way: ``v(t + dt) = R(-omega dt) v(t)`` with the gyro's rates ``omega``
  (conventions §4), integrated exactly over each cycle (Rodrigues);
- a fix that arrives late (latency) is applied at its capture time and carried forward through the
  gyro samples received since, kept for ``max_age`` seconds;
- the estimate is *stale* once its last fix is older than ``max_age``, and then ``estimate`` returns
  ``None`` so the controller falls back to eq 10. Non-finite, out-of-order or future fixes are rejected
  and counted in ``rejected``.

Sample time only (never wall-clock), so runs are deterministic.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

__all__ = ["VelocityEstimator", "rotate_back"]


def rotate_back(v: Sequence[float], omega: Sequence[float], dt: float) -> tuple[float, float, float]:
    """``R(-omega dt) v``: a world-fixed vector seen from a body that turned at ``omega`` for ``dt``.

    Parameters: ``v`` — the vector in body axes at the start; ``omega`` — body rates, rad/s;
    ``dt`` — the interval, s.

    >>> [round(c, 12) for c in rotate_back((1.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2), 1.0)]
    [0.0, -1.0, 0.0]
    """
    wx, wy, wz = (float(c) * dt for c in omega)
    th = math.sqrt(wx * wx + wy * wy + wz * wz)
    x, y, z = (float(c) for c in v)
    if th < 1e-12:
        return x, y, z
    kx, ky, kz = -wx / th, -wy / th, -wz / th
    c, s = math.cos(th), math.sin(th)
    dot = kx * x + ky * y + kz * z
    cx, cy, cz = ky * z - kz * y, kz * x - kx * z, kx * y - ky * x
    return (
        x * c + cx * s + kx * dot * (1 - c),
        y * c + cy * s + ky * dot * (1 - c),
        z * c + cz * s + kz * dot * (1 - c),
    )


class VelocityEstimator:
    """Body velocity of O from late, low-rate fixes carried forward by the gyro (module docstring).

    Parameters: ``max_age`` — seconds after its capture time that a fix stays usable (and the length of
    the gyro history kept for late fixes).

    >>> e = VelocityEstimator(max_age=2.0)
    >>> e.gyro(0.0, (0.0, 0.0, 0.0)); e.gyro(0.125, (0.0, 0.0, 0.0))
    >>> e.fix(0.0, (0.04, 0.0, 0.0))
    True
    >>> e.estimate(0.125)
    (0.04, 0.0, 0.0)
    >>> e.estimate(3.0) is None
    True
    """

    def __init__(self, max_age: float = 2.0) -> None:
        if not (math.isfinite(max_age) and max_age > 0):
            raise ValueError(f"max_age: must be a positive number of seconds, got {max_age!r}")
        self.max_age = float(max_age)
        self._gyro: deque[tuple[float, tuple[float, float, float]]] = deque()
        self._fix_time = -math.inf
        self._v: tuple[float, float, float] | None = None
        self._t = -math.inf  # the time the estimate refers to
        self.rejected = 0

    def gyro(self, t: float, omega: Sequence[float]) -> None:
        """Record the body rates ``omega`` (rad/s) of sample time ``t`` and carry the estimate to ``t``."""
        w = (float(omega[0]), float(omega[1]), float(omega[2]))
        if not (math.isfinite(t) and all(map(math.isfinite, w))):
            return
        if self._gyro and t <= self._gyro[-1][0]:
            return
        self._gyro.append((t, w))
        while self._gyro and self._gyro[0][0] < t - self.max_age:
            self._gyro.popleft()
        if self._v is not None and t > self._t:
            self._v = rotate_back(self._v, w, t - self._t)
            self._t = t

    def fix(self, t_capture: float, v_body: Sequence[float]) -> bool:
        """Apply a measured body velocity ``v_body`` (m/s) captured at sample time ``t_capture``;
        ``False`` (and counted in ``rejected``) when it is non-finite, older than the last fix or
        later than the last gyro sample."""
        v = (float(v_body[0]), float(v_body[1]), float(v_body[2]))
        now = self._gyro[-1][0] if self._gyro else t_capture
        if not (math.isfinite(t_capture) and all(map(math.isfinite, v))) or t_capture <= self._fix_time:
            self.rejected += 1
            return False
        if t_capture > now:
            self.rejected += 1
            return False
        t = t_capture
        for tg, w in self._gyro:  # the rates held over (t_prev, tg] are those sampled at tg
            if tg > t:
                v = rotate_back(v, w, tg - t)
                t = tg
        self._fix_time, self._v, self._t = t_capture, v, t
        return True

    def estimate(self, t: float) -> tuple[float, float, float] | None:
        """The body velocity at sample time ``t``, or ``None`` when no fix is younger than ``max_age``."""
        if self._v is None or not (t - self._fix_time <= self.max_age):
            return None
        return self._v

    @property
    def fix_time(self) -> float:
        """Capture time of the last accepted fix (``-inf`` before the first)."""
        return self._fix_time
