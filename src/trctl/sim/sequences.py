"""Drive sequences on the testbeds: a ``trctl.control.sequence.DriveSequence`` as physics primitives
(``trctl.sim.drive``) and the scenarios' drives as packaged sequence files.

``primitives(seq)`` lists the drive loop's primitives: arcs (split into VO steps while VO stepping is
on), turns in place, waypoints (their arcs no longer than the VO step; the loop re-plans them from the
rover's true pose after each arc) and ``Modes`` for the TRCTL and wheelie-suppression commands. VO
stops are the imaging time between steps: the testbeds do not simulate them (nothing moves), the plan
adds them (``trctl plan``).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..control.sequence import (
    Arc,
    DriveSequence,
    SetTrctl,
    SetVO,
    SetWheelie,
    TurnInPlace,
    Waypoint,
    effective_waypoint,
    packaged,
    vo_pieces,
)
from ..core.geometry import RoverGeometry
from .drive import Modes, Primitive

__all__ = ["PackagedPlan", "primitives"]


def primitives(seq: DriveSequence) -> list[Primitive]:
    """The drive loop's primitives for ``seq`` (module docstring). The sequence's initial TRCTL and
    wheelie states come first as a ``Modes``."""
    out: list[Primitive] = [Modes(trctl=seq.trctl, wheelie=seq.wheelie)]
    vo: SetVO | None = None
    for c in seq.steps:
        if isinstance(c, SetTrctl):
            out.append(Modes(trctl=c.enabled))
        elif isinstance(c, SetWheelie):
            out.append(Modes(wheelie=c.enabled))
        elif isinstance(c, SetVO):
            vo = c if c.enabled else None
        elif isinstance(c, Arc):
            out.extend(vo_pieces(c, vo.step_length) if vo is not None else [c])
        elif isinstance(c, Waypoint):
            out.append(effective_waypoint(c, vo))
        else:
            assert isinstance(c, TurnInPlace)
            out.append(c)
    return out


@dataclass(frozen=True)
class PackagedPlan:
    """A scenario's drive: the packaged sequence ``sequence`` (``trctl/data/sequences``) as primitives;
    called with the geometry like any scenario plan."""

    sequence: str

    def __call__(self, geom: RoverGeometry) -> list[Primitive]:
        return primitives(packaged(self.sequence))
