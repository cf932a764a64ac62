"""Drive steps: the primitive the controller drives, its timeout and why it may be driven planar.

``DriveStep`` is the user's command (conventions §6); ``DriveStep.command()`` is the core's
``DriveCommand`` of it, including an optional per-step wheel-rate cap ``theta_dot_max`` that the
core, the controller's clamp, the wheelie correction and the timeout all honour. ``step_timeout`` is
the Sec. 6 timeout of a step and ``planar_reason`` the rules of Sec. 3 and 6 that drive a whole step
planar.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..core.ackermann import planar_rates
from ..core.geometry import RoverGeometry
from ..core.state import DriveCommand
from .params import Algorithm, ControllerParams

__all__ = ["DriveStep", "planar_reason", "step_timeout"]


@dataclass(frozen=True)
class DriveStep:
    """One drive primitive (conventions §6).

    ``length`` L (m, sign = direction of travel) and ``delta_heading`` dh (rad, > 0 turns right); the
    radius is ``L / dh`` (inf when dh = 0) and L = 0 with dh != 0 is a turn in place. The step ends
    when the odometry (the heading change for a turn in place) reaches |L| (|dh|). ``step_id`` tells
    two otherwise equal consecutive steps apart. ``theta_dot_max`` (rad/s, ``None``: the rover's cap)
    lowers the wheel-rate cap for this step; the controller refuses a value above the rover's
    ``RoverGeometry.theta_dot_max``.
    """

    length: float
    delta_heading: float = 0.0
    step_id: int = 0
    theta_dot_max: float | None = None

    def __post_init__(self) -> None:
        L, dh = float(self.length), float(self.delta_heading)
        if not (math.isfinite(L) and math.isfinite(dh)):
            raise ValueError(f"drive step: length and delta_heading must be finite, got {L!r}, {dh!r}")
        if L == 0.0 and dh == 0.0:
            raise ValueError("drive step: length and delta_heading are both 0; nothing to drive")
        object.__setattr__(self, "length", L)
        object.__setattr__(self, "delta_heading", dh)
        object.__setattr__(self, "step_id", int(self.step_id))
        if self.theta_dot_max is not None:
            c = float(self.theta_dot_max)
            if not (math.isfinite(c) and c > 0.0):
                raise ValueError(f"drive step: theta_dot_max must be finite and > 0, got {c!r}")
            object.__setattr__(self, "theta_dot_max", c)

    @classmethod
    def arc(
        cls, length: float, delta_heading: float = 0.0, step_id: int = 0, theta_dot_max: float | None = None
    ) -> DriveStep:
        """An arc of signed ``length`` (m) and heading change ``delta_heading`` (rad, > 0 right);
        ``step_id`` and ``theta_dot_max`` as for the class."""
        return cls(length, delta_heading, step_id, theta_dot_max)

    @classmethod
    def with_radius(
        cls, radius: float, length: float, step_id: int = 0, theta_dot_max: float | None = None
    ) -> DriveStep:
        """An arc of signed turn ``radius`` (m, inf straight) and signed ``length`` (m); ``step_id``
        and ``theta_dot_max`` as for the class."""
        r = float(radius)
        if math.isnan(r) or r == 0.0:
            raise ValueError(f"drive step: radius must be non-zero (use turn_in_place), got {radius!r}")
        return cls(length, 0.0 if math.isinf(r) else float(length) / r, step_id, theta_dot_max)

    @classmethod
    def turn_in_place(
        cls, delta_heading: float, step_id: int = 0, theta_dot_max: float | None = None
    ) -> DriveStep:
        """A turn in place by ``delta_heading`` (rad, > 0 right); ``step_id`` and ``theta_dot_max`` as
        for the class."""
        return cls(0.0, delta_heading, step_id, theta_dot_max)

    @property
    def is_turn_in_place(self) -> bool:
        return self.length == 0.0

    # cached (the instance is frozen): the controller reads radius and direction every cycle
    @cached_property
    def radius(self) -> float:
        """Signed turn radius, m: inf straight, 0 in place (conventions §6)."""
        if self.is_turn_in_place:
            return 0.0
        return math.inf if self.delta_heading == 0.0 else self.length / self.delta_heading

    @cached_property
    def direction(self) -> int:
        """+1 / -1: the sign of L (of dh for a turn in place)."""
        v = self.delta_heading if self.is_turn_in_place else self.length
        return 1 if v > 0 else -1

    def command(self) -> DriveCommand:
        """The core's command of this step (radius, direction and the step's cap)."""
        return DriveCommand(self.radius, self.direction, self.theta_dot_max)


def step_timeout(geom: RoverGeometry, step: DriveStep, params: ControllerParams) -> float:
    """The timeout of a drive ``step`` for rover ``geom`` under ``params``, s (Sec. 6): the time the
    planar drive would take at the step's cap, over the expected speed ratio (1 for a turn in place,
    always planar), times the margin, plus the pad.

    With Curiosity's preset cap (4 cm/s) a straight 1 m step gets 1.3 * 25 / 0.9 + 2 = 38.1 s."""
    tp = params.timeout
    p = planar_rates(geom, step.command())
    if step.is_turn_in_place:
        expected = abs(step.delta_heading) / abs(p.omega_z)
    else:
        expected = abs(step.length) / abs(p.xdot) / tp.expected_speed_ratio
    return tp.margin * expected + tp.pad


def planar_reason(geom: RoverGeometry, step: DriveStep, params: ControllerParams) -> str:
    """Why ``step`` is driven planar as a whole by rover ``geom`` under ``params`` ('' if it is not):
    the rules of Sec. 3 and 6."""
    if not params.trctl_enabled:
        return "trctl disabled"
    if params.algorithm == Algorithm.PLANAR:
        return "algorithm planar"
    if step.is_turn_in_place:
        return "turn in place"
    if abs(step.length) < params.min_arc_length:
        return f"arc shorter than {params.min_arc_length} m"
    r = step.radius
    if not math.isinf(r):
        mid = geom.user_wheel_positions[[2, 3]]
        d = float(np.hypot(mid[:, 0], r - mid[:, 1]).min())
        if d < params.icr_middle_threshold:
            return f"ICR {d:.3f} m from a middle wheel"
    return ""
