"""Drive sequences: one file format for "a drive" (paper Sec. 4.2, 6), its model and its expansion.

A drive sequence is a TOML file that names the rover and lists its commands in order; the terrain and
the plant come from the scenario or the command line, so a scenario is terrain + plant + sequence. The
same file drives ``trctl plan`` (predictions and RP-check warnings), ``trctl kinematic --plan`` and
``trctl simulate --plan``. Layout (``docs/user-guide.md`` §5)::

    [sequence]
    name = "vo-traverse"
    description = "10 m in 1 m VO steps"
    rover = "curiosity"          # a geometry preset, or
    # geometry = "rover.toml"    # a geometry file (relative to this file)
    # params = "params.toml"     # controller parameters (relative to this file)
    trctl = true                 # TRCTL enabled at the start (the startup sequence enables it)
    wheelie = true               # wheelie suppression at the start

    [[step]]
    kind = "vo"                  # VO stepping from here on: arcs split into steps of at most
    step_length = 1.0            # step_length m, each followed by stop_time s of imaging
    stop_time = 50.0

    [[step]]
    kind = "arc"                 # length > 0 m; delta_heading (rad) or delta_heading_deg; > 0 right
    length = 10.0
    delta_heading_deg = 5.0
    direction = "forward"        # or "backward"

    [[step]]
    kind = "turn"                # turn in place by delta_heading (rad) or delta_heading_deg
    delta_heading_deg = -90.0

    [[step]]
    kind = "waypoint"            # go to world (x, y) m in arcs (Sec. 6), re-planned after each arc
    x = 4.0
    y = 1.5                      # optional: step, max_turn(_deg), tolerance, max_steps

    [[step]]
    kind = "trctl"               # also "wheelie" and "vo": enabled = true | false
    enabled = false

Steps are numbered from 1 in file order (mode commands included); a command that expands into several
drive steps (VO stepping, a waypoint) numbers them ``N.1, N.2, ...``. Angles follow conventions §6
(> 0 turns right); positions conventions §10 (world x along the initial heading, y to its right).

Validation errors raise ``SequenceError`` (a ``ValueError``) with one line naming the file, the step
and the field.

Size: about 600 lines for one job, the drive-sequence format: its schema, validation that names the
step and field of every error, and the expansion into drive steps.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from ..core.config import ConfigError, load_config
from ..core.geometry import PRESETS, RoverGeometry
from . import DriveStep  # the package's public name (wherever the controller layer keeps it)
from .params import ControllerParams

__all__ = [
    "Arc",
    "Command",
    "DriveSequence",
    "Leg",
    "Pose",
    "SequenceError",
    "SetTrctl",
    "SetVO",
    "SetWheelie",
    "TurnInPlace",
    "Waypoint",
    "drive_step",
    "effective_waypoint",
    "end_pose",
    "expand",
    "load_sequence",
    "packaged",
    "packaged_names",
    "vo_pieces",
    "waypoint_leg",
    "wrap_angle",
    "write_text_atomic",
]


class SequenceError(ValueError):
    """A malformed drive sequence; the message is one line naming the file, step and field."""


# ---------------------------------------------------------------------------------------------- commands
@dataclass(frozen=True)
class Arc:
    """Drive ``length`` metres (negative: backward) while turning by ``delta_heading`` rad (> 0 turns
    right, conventions §6); the turn radius is ``length / delta_heading``."""

    length: float
    delta_heading: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length) and math.isfinite(self.delta_heading)):
            raise ValueError(f"Arc: length and delta_heading must be finite, got {self}")
        if self.length == 0.0:
            raise ValueError("Arc: length 0 is a turn in place; use TurnInPlace")


@dataclass(frozen=True)
class TurnInPlace:
    """Turn about O by ``delta_heading`` rad (> 0 turns right)."""

    delta_heading: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.delta_heading) or self.delta_heading == 0.0:
            raise ValueError(f"TurnInPlace: delta_heading must be finite and non-zero, got {self}")


@dataclass(frozen=True)
class Waypoint:
    """Go to world (x, y) (conventions §10) in arcs of at most ``step`` metres, each turning at most
    ``max_turn`` rad toward the goal; done within ``tolerance`` metres (``waypoint_leg``), or given up
    after ``max_steps`` arcs."""

    x: float
    y: float
    step: float = 1.0
    max_turn: float = math.radians(20.0)
    tolerance: float = 0.25
    max_steps: int = 40


@dataclass(frozen=True)
class SetTrctl:
    """Sequence command: TRCTL enabled (``ControllerParams.trctl_enabled``) from here on."""

    enabled: bool


@dataclass(frozen=True)
class SetWheelie:
    """Sequence command: wheelie suppression (``WheelieParams.enabled``) from here on."""

    enabled: bool


@dataclass(frozen=True)
class SetVO:
    """Sequence command: visual-odometry stepping from here on (Sec. 4.2): arcs are driven in equal
    steps of at most ``step_length`` m, each followed by a stop of ``stop_time`` s to take and process
    an image pair (turns in place and waypoint arcs are followed by one stop each)."""

    enabled: bool
    step_length: float = 1.0
    stop_time: float = 0.0


Command = Arc | TurnInPlace | Waypoint | SetTrctl | SetWheelie | SetVO


@dataclass(frozen=True)
class DriveSequence:
    """A drive: the rover (``rover`` preset, or ``geometry`` file), optional controller ``params`` file,
    the TRCTL and wheelie-suppression states at the start, and the commands in order. ``geometry`` and
    ``params`` are stored as written; ``base`` is the folder they are relative to (not compared)."""

    steps: tuple[Command, ...]
    name: str = ""
    description: str = ""
    rover: str = "curiosity"
    geometry: str | None = None
    params: str | None = None
    trctl: bool = True
    wheelie: bool = True
    base: str = field(default=".", compare=False)

    # ------------------------------------------------------------------ I/O
    @classmethod
    def loads(cls, text: str, source: str = "sequence", base: str = ".") -> DriveSequence:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise SequenceError(f"{source}: not valid TOML ({e})") from None
        return cls.from_dict(data, source=source, base=base)

    @classmethod
    def load(cls, path: str | Path) -> DriveSequence:
        """Read a sequence file; any problem raises ``SequenceError`` with one line."""
        p = Path(path)
        try:
            data = load_config(p, "sequence", syntax="toml")
        except ConfigError as e:
            raise SequenceError(str(e)) from None
        return cls.from_dict(data, source=str(p), base=str(p.parent))

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "sequence", base: str = ".") -> DriveSequence:
        unknown = sorted(set(data) - {"sequence", "step"})
        if unknown:
            raise SequenceError(f"{source}: unknown table(s) {unknown}; known are [sequence] and [[step]]")
        head = data.get("sequence", {})
        if not isinstance(head, dict):
            raise SequenceError(f"{source}: [sequence] must be a table")
        r = _Reader(source, "[sequence]", head)
        name = r.string("name", "")
        description = r.string("description", "")
        rover = r.string("rover", "curiosity")
        geometry = r.string_or_none("geometry")
        params = r.string_or_none("params")
        trctl = r.boolean("trctl", True)
        wheelie = r.boolean("wheelie", True)
        r.done()
        if "rover" in head and geometry is not None:
            raise SequenceError(f"{source}: [sequence]: give rover or geometry, not both")
        if rover.strip().lower() not in PRESETS:
            raise SequenceError(f"{source}: [sequence]: rover: unknown preset {rover!r}; choose one of "
                                f"{sorted(PRESETS)} or give a geometry file")  # fmt: skip
        raw = data.get("step", [])
        if not isinstance(raw, list) or not all(isinstance(s, dict) for s in raw):
            raise SequenceError(f"{source}: step must be an array of tables ([[step]])")
        if not raw:
            raise SequenceError(f"{source}: no [[step]]: a sequence needs at least one step")
        steps = tuple(_parse_step(source, i + 1, s) for i, s in enumerate(raw))
        return cls(steps, name, description, rover.strip().lower(), geometry, params, trctl, wheelie, base)

    def to_dict(self) -> dict[str, Any]:
        """The TOML tables (``loads(dumps())`` gives an equal sequence)."""
        head: dict[str, Any] = {"name": self.name, "description": self.description}
        if self.geometry is not None:
            head["geometry"] = self.geometry
        else:
            head["rover"] = self.rover
        if self.params is not None:
            head["params"] = self.params
        head["trctl"] = self.trctl
        head["wheelie"] = self.wheelie
        return {"sequence": head, "step": [_step_dict(s) for s in self.steps]}

    def dumps(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def save(self, path: str | Path) -> None:
        """Write the TOML file atomically (a temporary file beside it, renamed over it when complete)."""
        write_text_atomic(Path(path), self.dumps())

    # ------------------------------------------------------------------ what it names
    def geometry_model(self) -> RoverGeometry:
        """The rover: the geometry file (relative to the sequence's folder) or the preset."""
        if self.geometry is not None:
            p = Path(self.geometry)
            return RoverGeometry.load(p if p.is_absolute() else Path(self.base) / p)
        return RoverGeometry.preset(self.rover)

    def controller_params(self) -> ControllerParams:
        """The controller parameters at the start: the params file (or the defaults) with this
        sequence's initial TRCTL and wheelie-suppression states."""
        if self.params is not None:
            p = Path(self.params)
            base = ControllerParams.load(p if p.is_absolute() else Path(self.base) / p)
        else:
            base = ControllerParams()
        return replace(base, trctl_enabled=self.trctl, wheelie=replace(base.wheelie, enabled=self.wheelie))


def write_text_atomic(path: Path, text: str) -> None:
    """``text`` to ``path`` through a temporary file beside it: a crash never leaves half a file."""
    import os
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


# ---------------------------------------------------------------------------------------------- parsing
_KINDS = ("arc", "turn", "waypoint", "trctl", "wheelie", "vo")
#: Plausibility bounds of a file's values (a drive step of a rover, not a typo): m, rad, s, count.
MAX_LENGTH = 1000.0
MAX_TURN = 2.0 * math.pi
MAX_DISTANCE = 1.0e5
MAX_STOP = 86400.0
MAX_WAYPOINT_ARCS = 10000


class _Reader:
    """Typed access to one table, each error naming ``source: where: field``."""

    def __init__(self, source: str, where: str, table: dict[str, Any]) -> None:
        self.source, self.where, self.t = source, where, table
        self.used: set[str] = set()

    def fail(self, key: str, msg: str) -> SequenceError:
        return SequenceError(f"{self.source}: {self.where}: {key}: {msg}")

    def get(self, key: str) -> Any:
        self.used.add(key)
        return self.t.get(key)

    def has(self, key: str) -> bool:
        return key in self.t

    def number(self, key: str, default: float | None = None, *, lo: float = -math.inf,
               lo_open: bool = False, hi: float = math.inf) -> float:  # fmt: skip
        v = self.get(key)
        if v is None:
            if default is None:
                raise self.fail(key, "missing (a number)")
            return default
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.fail(key, f"must be a finite number, got {v!r}")
        v = float(v)
        if v < lo or (lo_open and v == lo) or v > hi:
            raise self.fail(key, f"must lie in {'(' if lo_open else '['}{lo}, {hi}], got {v!r}")
        return v

    def angle(self, key: str, default: float | None = None, *, hi: float = MAX_TURN,
              positive: bool = False) -> float:  # fmt: skip
        """``key`` in radians or ``key_deg`` in degrees (exactly one), converted to radians; within
        [-hi, hi] rad, or (0, hi] when ``positive``."""
        deg = f"{key}_deg"
        if self.has(key) and self.has(deg):
            raise self.fail(key, f"give {key} (rad) or {deg} (deg), not both")
        if self.has(deg):
            h = math.degrees(hi)
            return math.radians(self.number(deg, lo=0.0 if positive else -h, lo_open=positive, hi=h))
        if default is None and not self.has(key):
            raise self.fail(key, f"missing (a number: {key} in rad or {deg} in deg)")
        return self.number(key, default, lo=0.0 if positive else -hi, lo_open=positive, hi=hi)

    def integer(self, key: str, default: int, lo: int, hi: int) -> int:
        v = self.get(key)
        if v is None:
            return default
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise self.fail(key, f"must be an integer in [{lo}, {hi}], got {v!r}")
        return v

    def boolean(self, key: str, default: bool | None = None) -> bool:
        v = self.get(key)
        if v is None:
            if default is None:
                raise self.fail(key, "missing (true or false)")
            return default
        if not isinstance(v, bool):
            raise self.fail(key, f"must be true or false, got {v!r}")
        return v

    def string(self, key: str, default: str) -> str:
        v = self.get(key)
        if v is None:
            return default
        if not isinstance(v, str):
            raise self.fail(key, f"must be a string, got {v!r}")
        return v

    def string_or_none(self, key: str) -> str | None:
        v = self.get(key)
        if v is not None and (not isinstance(v, str) or not v.strip()):
            raise self.fail(key, f"must be a non-empty string, got {v!r}")
        return v

    def done(self) -> None:
        extra = sorted(set(self.t) - self.used)
        if extra:
            raise SequenceError(f"{self.source}: {self.where}: unknown field(s) {extra}")


def _parse_step(source: str, n: int, t: dict[str, Any]) -> Command:
    kind = t.get("kind")
    if kind not in _KINDS:
        raise SequenceError(f"{source}: step {n}: kind: must be one of {list(_KINDS)}, got {kind!r}")
    r = _Reader(source, f"step {n} ({kind})", t)
    r.used.add("kind")
    cmd: Command
    if kind == "arc":
        length = r.number("length", lo=0.0, lo_open=True, hi=MAX_LENGTH)
        dh = r.angle("delta_heading", 0.0)
        direction = r.string("direction", "forward")
        if direction not in ("forward", "backward"):
            raise r.fail("direction", f"must be 'forward' or 'backward', got {direction!r}")
        cmd = Arc(-length if direction == "backward" else length, dh)
    elif kind == "turn":
        dh = r.angle("delta_heading")
        if dh == 0.0:
            raise r.fail("delta_heading", "must be non-zero (a turn in place by 0 does nothing)")
        cmd = TurnInPlace(dh)
    elif kind == "waypoint":
        d = Waypoint(0.0, 0.0)
        cmd = Waypoint(
            r.number("x", lo=-MAX_DISTANCE, hi=MAX_DISTANCE),
            r.number("y", lo=-MAX_DISTANCE, hi=MAX_DISTANCE),
            r.number("step", d.step, lo=0.0, lo_open=True, hi=MAX_LENGTH),
            r.angle("max_turn", d.max_turn, hi=math.pi, positive=True),
            r.number("tolerance", d.tolerance, lo=0.0, lo_open=True, hi=MAX_LENGTH),
            r.integer("max_steps", d.max_steps, 1, MAX_WAYPOINT_ARCS),
        )  # fmt: skip
    elif kind == "vo":
        on = r.boolean("enabled", True)
        if on:
            cmd = SetVO(True, r.number("step_length", lo=0.0, lo_open=True, hi=MAX_LENGTH),
                        r.number("stop_time", lo=0.0, hi=MAX_STOP))  # fmt: skip
        else:
            cmd = SetVO(False)
    else:
        on = r.boolean("enabled")
        cmd = SetTrctl(on) if kind == "trctl" else SetWheelie(on)
    r.done()
    return cmd


def _step_dict(c: Command) -> dict[str, Any]:
    if isinstance(c, Arc):
        d: dict[str, Any] = {"kind": "arc", "length": abs(c.length), "delta_heading": c.delta_heading}
        d["direction"] = "backward" if c.length < 0 else "forward"
        return d
    if isinstance(c, TurnInPlace):
        return {"kind": "turn", "delta_heading": c.delta_heading}
    if isinstance(c, Waypoint):
        return {"kind": "waypoint", "x": c.x, "y": c.y, "step": c.step, "max_turn": c.max_turn,
                "tolerance": c.tolerance, "max_steps": c.max_steps}  # fmt: skip
    if isinstance(c, SetVO):
        if not c.enabled:
            return {"kind": "vo", "enabled": False}
        return {"kind": "vo", "enabled": True, "step_length": c.step_length, "stop_time": c.stop_time}
    return {"kind": "trctl" if isinstance(c, SetTrctl) else "wheelie", "enabled": c.enabled}


# ---------------------------------------------------------------------------------------------- packaged
def packaged_names() -> list[str]:
    """Names of the sequences shipped with trctl (``trctl/data/sequences/*.toml``)."""
    d = resources.files("trctl").joinpath("data", "sequences")
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml"))


def load_sequence(file_or_name: str | Path) -> DriveSequence:
    """A sequence file, or when no such file exists a packaged sequence of that name (``straight-3m``):
    what the verbs' ``--plan`` and ``trctl plan`` accept."""
    p = Path(file_or_name)
    if not p.exists() and str(file_or_name) in packaged_names():
        return packaged(str(file_or_name))
    try:
        return DriveSequence.load(p)
    except SequenceError as e:
        if not p.exists():
            raise SequenceError(f"{e} (nor a packaged sequence: {', '.join(packaged_names())})") from None
        raise


def packaged(name: str) -> DriveSequence:
    """A sequence shipped with trctl, by name (the scenarios' drives)."""
    f = resources.files("trctl").joinpath("data", "sequences", f"{name}.toml")
    if not f.is_file():
        raise SequenceError(f"sequence: no packaged sequence {name!r}; choose one of {packaged_names()}")
    return DriveSequence.loads(f.read_text(encoding="utf-8"), source=f"trctl/data/sequences/{name}.toml")


# ---------------------------------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class Pose:
    """World position (m) of O and yaw (rad), conventions §10."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0


def wrap_angle(a: float) -> float:
    """``a`` wrapped into [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def drive_step(prim: Arc | TurnInPlace, step_id: int = 0) -> DriveStep:
    """The controller's ``DriveStep`` of a primitive."""
    if isinstance(prim, TurnInPlace):
        return DriveStep.turn_in_place(prim.delta_heading, step_id)
    return DriveStep(prim.length, prim.delta_heading, step_id)


def end_pose(pose: Pose, prim: Arc | TurnInPlace) -> Pose:
    """Where an ideal (no-slip) drive of ``prim`` from ``pose`` ends: O moves on the arc about the ICR
    at body (0, L / dh) (conventions §6), heading turned by dh."""
    dh = prim.delta_heading
    if isinstance(prim, TurnInPlace):
        return Pose(pose.x, pose.y, pose.yaw + dh)
    L = prim.length
    if dh == 0.0:
        fx, fy = L, 0.0
    else:
        r = L / dh
        fx, fy = r * math.sin(dh), r * (1.0 - math.cos(dh))
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return Pose(pose.x + c * fx - s * fy, pose.y + s * fx + c * fy, pose.yaw + dh)


def waypoint_leg(x: float, y: float, yaw: float, wp: Waypoint) -> Arc | TurnInPlace | None:
    """The next arc toward ``wp`` from O at world (x, y) with ``yaw`` (Sec. 6), ``None`` once within
    the tolerance: a turn in place if the goal is more than 60 deg off the heading, else an arc of at
    most ``wp.step`` m turning twice the bearing (an arc that ends on the goal), limited to
    ``wp.max_turn``."""
    dx, dy = wp.x - x, wp.y - y
    dist = math.hypot(dx, dy)
    if dist <= wp.tolerance:
        return None
    bearing = wrap_angle(math.atan2(dy, dx) - yaw)  # > 0: goal to the right (y right, §10)
    if abs(bearing) > math.radians(60.0):
        return TurnInPlace(bearing)
    length = min(wp.step, dist)
    dh = max(-wp.max_turn, min(wp.max_turn, 2.0 * bearing))
    return Arc(length, dh)


def vo_pieces(arc: Arc, step_length: float) -> list[Arc]:
    """``arc`` in equal pieces of at most ``step_length`` m (VO stepping), heading change shared."""
    n = max(1, math.ceil(abs(arc.length) / step_length - 1e-9))
    return [Arc(arc.length / n, arc.delta_heading / n) for _ in range(n)]


# ---------------------------------------------------------------------------------------------- expansion
@dataclass(frozen=True)
class Leg:
    """One drive step of an expanded sequence: its ``number`` ("4" or "4.2"), the file ``command``
    index (1-based), the ``kind`` of command it comes from ("arc", "turn", "waypoint"), the primitive
    and its ``DriveStep``, the modes in force (``trctl``, ``wheelie``, ``vo`` stepping or ``None``),
    the ideal start and end poses, and for a waypoint's last arc whether the goal was ``reached``."""

    number: str
    command: int
    kind: str
    primitive: Arc | TurnInPlace
    step: DriveStep
    trctl: bool
    wheelie: bool
    vo: SetVO | None
    start: Pose
    end: Pose
    waypoint: Waypoint | None = None
    reached: bool | None = None


def expand(seq: DriveSequence, start: Pose | None = None) -> Iterator[Leg]:
    """The drive steps of ``seq`` in order, with the modes in force and the ideal poses: VO stepping
    splits arcs (``vo_pieces``) and shortens waypoint arcs to the VO step; waypoints are broken into
    arcs by ``waypoint_leg`` from the ideal pose (what the simulators do from the true pose)."""
    pose = start or Pose()
    trctl, wheelie = seq.trctl, seq.wheelie
    vo: SetVO | None = None
    sid = 0
    for n, c in enumerate(seq.steps, start=1):
        if isinstance(c, SetTrctl):
            trctl = c.enabled
            continue
        if isinstance(c, SetWheelie):
            wheelie = c.enabled
            continue
        if isinstance(c, SetVO):
            vo = c if c.enabled else None
            continue
        prims: list[tuple[Arc | TurnInPlace, bool | None]]
        wp: Waypoint | None = None
        if isinstance(c, Waypoint):
            wp = effective_waypoint(c, vo)
            prims = []
            p = pose
            while len(prims) < wp.max_steps:
                nxt = waypoint_leg(p.x, p.y, p.yaw, wp)
                if nxt is None:
                    break
                prims.append((nxt, None))
                p = end_pose(p, nxt)
            reached = waypoint_leg(p.x, p.y, p.yaw, wp) is None
            if prims:
                prims[-1] = (prims[-1][0], reached)
            kind = "waypoint"
        elif isinstance(c, Arc):
            prims = [(a, None) for a in (vo_pieces(c, vo.step_length) if vo is not None else [c])]
            kind = "arc"
        else:
            prims, kind = [(c, None)], "turn"
        for k, (prim, reached_) in enumerate(prims, start=1):
            end = end_pose(pose, prim)
            number = f"{n}" if len(prims) == 1 and kind != "waypoint" else f"{n}.{k}"
            ds = drive_step(prim, sid)
            yield Leg(number, n, kind, prim, ds, trctl, wheelie, vo, pose, end, wp, reached_)
            sid += 1
            pose = end


def effective_waypoint(wp: Waypoint, vo: SetVO | None) -> Waypoint:
    """The waypoint as driven: with VO stepping on, its arcs are no longer than the VO step."""
    if vo is not None and vo.step_length < wp.step:
        return replace(wp, step=vo.step_length)
    return wp
