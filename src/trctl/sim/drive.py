"""The 8 Hz drive loop over the physics plant, with Curiosity's drive primitives (paper Sec. 3, 6).

Primitives (Sec. 6): an **arc** given by its length and delta heading (straight when the delta is 0),
a **turn in place** (length 0), and **drive to waypoint**, a sequence of arcs re-planned after each
step from the rover's pose (the ground truth stands in for visual odometry). Each primitive first
steers the corner wheels with the drive wheels held, then drives.

At every 8 Hz cycle the loop reads the plant's sensors, builds the core's ``RoverState`` and asks the
*driver* for six wheel rates and steering targets, which the plant holds until the next cycle while
the physics runs at its own finer step. Drivers:

- TRCTL on: ``trctl.contact_angles`` + ``trctl.wheel_rates`` (Sec. 2.6-2.7), planar rates where TRCTL
  is not used (turn in place, ICR within 0.5 m of a middle wheel, Sec. 3 and 6), then wheelie
  suppression (``trctl.wheelie``) when enabled;
- TRCTL off: the planar (double-Ackermann) baseline ``trctl.planar_rates``.

The loop samples the plant at ``sample_hz`` (default 16 Hz) for the metrics of
``trctl.analysis.compare``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .. import DriveCommand, RoverState, contact_angles, planar_rates, wheel_rates
from ..geometry import RoverGeometry
from .physics import Plant, Sensors

__all__ = [
    "Arc",
    "TurnInPlace",
    "Waypoint",
    "DriveOptions",
    "DriveResult",
    "run_drive",
    "arc_command",
]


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
    ``max_turn`` rad toward the goal; done within ``tolerance`` metres."""

    x: float
    y: float
    step: float = 1.0
    max_turn: float = math.radians(20.0)
    tolerance: float = 0.25
    max_steps: int = 40


Primitive = Arc | TurnInPlace | Waypoint


def arc_command(arc: Arc | TurnInPlace) -> DriveCommand:
    """The core's ``DriveCommand`` of a primitive (conventions §6)."""
    if isinstance(arc, TurnInPlace):
        return DriveCommand(0.0, 1 if arc.delta_heading > 0 else -1)
    direction = 1 if arc.length > 0 else -1
    if arc.delta_heading == 0.0:
        return DriveCommand(math.inf, direction)
    return DriveCommand(arc.length / arc.delta_heading, direction)


@dataclass(frozen=True)
class DriveOptions:
    """``trctl``: TRCTL on (else the planar baseline); ``wheelie``: wheelie suppression on;
    ``control_hz`` (8 Hz, Sec. 4.1) and ``sample_hz`` (metrics); ``icr_middle_threshold`` (m, Sec. 3);
    ``timeout_factor``: a step ends in a timeout fault after this many times its planar duration plus
    10 s; ``steer_tolerance`` (rad) before driving; ``wheelie_current_threshold`` (A) overrides the
    suppressor's current threshold (it must match the plant's current model)."""

    trctl: bool = True
    wheelie: bool = True
    control_hz: float = 8.0
    sample_hz: float = 16.0
    icr_middle_threshold: float = 0.5
    timeout_factor: float = 2.5
    steer_tolerance: float = math.radians(0.5)
    wheelie_current_threshold: float | None = None


@dataclass(frozen=True)
class DriveResult:
    """Samples at ``sample_hz`` (arrays with a leading sample axis) and one summary per step.

    Samples: ``t``, ``position`` (N, 3) world, ``roll``/``pitch``/``yaw``, ``beta``, ``rho`` (N, 2),
    ``psi`` (N, 6), ``wheel_rate``, ``rate_cmd``, ``torque``, ``current``, ``normal``, ``tangential``,
    ``resultant`` (N, 6), ``velocity`` (N, 3) body, ``odometry`` (N,) path length of O (m),
    ``step`` (N,) step index, ``driving`` (N,) True while driving (not steering/stopping),
    ``wheelie`` (N, 4) suppression flags (lm, lr, rm, rr), ``eta`` (N, 6) contact angles (NaN when
    not computed), ``chassis_contact`` (N,).
    ``steps``: per step a dict (kind, commanded length / delta heading, achieved, duration, timeout).
    """

    samples: dict[str, np.ndarray]
    steps: list[dict]
    options: DriveOptions
    plant_name: str
    geometry_name: str

    def __getitem__(self, k: str) -> np.ndarray:
        return self.samples[k]


# ---------------------------------------------------------------------------------------------- driver
class _Driver:
    """Turns sensors into commands for one primitive (module docstring)."""

    def __init__(self, geom: RoverGeometry, opts: DriveOptions, plant: Plant) -> None:
        self.g = geom
        self.o = opts
        self.plant = plant
        self.supp = None
        if opts.trctl and opts.wheelie:
            try:
                from ..params import WheelieParams
                from ..wheelie import WheelieSuppressor
            except ImportError:  # the controller's modules are optional for the testbed
                self.supp = None
            else:
                kw = {}
                if opts.wheelie_current_threshold is not None:
                    kw["current_threshold"] = opts.wheelie_current_threshold
                self.supp = WheelieSuppressor(WheelieParams(**kw))
        self.eta_last = np.zeros(6)

    def uses_trctl(self, cmd: DriveCommand) -> bool:
        if not self.o.trctl or cmd.is_turn_in_place:
            return False
        if cmd.is_straight:
            return True
        return abs(abs(cmd.radius) - self.g.Y_om) >= self.o.icr_middle_threshold

    def __call__(
        self, s: Sensors, cmd: DriveCommand
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[bool]]:
        p = planar_rates(self.g, cmd)
        flags = [False, False, False, False]
        eta = np.full(6, np.nan)
        if not self.uses_trctl(cmd):
            return p.theta_dot, p.psi, eta, flags
        st = RoverState(
            omega=s.omega, beta=s.beta, beta_dot=s.beta_dot, rho=s.rho, rho_dot=s.rho_dot, psi=s.psi
        )
        ca = contact_angles(self.g, st, cmd, fallback=self.eta_last)
        self.eta_last = ca.eta[0]
        w = wheel_rates(self.g, st, ca.eta, cmd)
        td = w.theta_dot[0]
        eta = ca.eta[0]
        if self.supp is not None:
            out = self.supp.update(
                (float(s.rho[0]), float(s.rho[1])),
                (float(s.rho_dot[0]), float(s.rho_dot[1])),
                [float(c) for c in s.drive_current],
                [float(t) for t in td],
                cmd.cap(self.g.theta_dot_max),
            )
            td, flags = np.asarray(out[0], dtype=float), list(out[1])  # (rates, flags[, ...])
        return td, p.psi, eta, list(flags)


# ---------------------------------------------------------------------------------------------- loop
_KEYS6 = ("psi", "wheel_rate", "rate_cmd", "torque", "current", "normal", "tangential", "resultant", "eta")


class _Recorder:
    def __init__(self) -> None:
        self.rows: dict[str, list] = {k: [] for k in ("t", "position", "roll", "pitch", "yaw", "beta",
                                                      "rho", "velocity", "odometry", "step", "driving",
                                                      "wheelie", "chassis_contact", *_KEYS6)}  # fmt: skip

    def add(self, s: Sensors, rate_cmd, eta, odo: float, step: int, driving: bool, flags) -> None:
        r = self.rows
        r["t"].append(s.t)
        r["position"].append(s.position)
        r["roll"].append(s.roll)
        r["pitch"].append(s.pitch)
        r["yaw"].append(s.yaw)
        r["beta"].append(s.beta)
        r["rho"].append(s.rho)
        r["velocity"].append(s.velocity)
        r["odometry"].append(odo)
        r["step"].append(step)
        r["driving"].append(driving)
        r["wheelie"].append(list(flags))
        r["chassis_contact"].append(s.chassis_contact)
        r["psi"].append(s.psi)
        r["wheel_rate"].append(s.wheel_rate)
        r["rate_cmd"].append(np.asarray(rate_cmd, dtype=float))
        r["torque"].append(s.drive_torque)
        r["current"].append(s.drive_current)
        r["normal"].append(s.normal_force)
        r["tangential"].append(s.tangential_force)
        r["resultant"].append(s.resultant_force)
        r["eta"].append(np.asarray(eta, dtype=float))

    def arrays(self) -> dict[str, np.ndarray]:
        out = {}
        for k, v in self.rows.items():
            out[k] = np.asarray(v)
        if out["t"].size == 0:
            for k in _KEYS6:
                out[k] = np.zeros((0, 6))
        return out


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _plan_waypoint(s: Sensors, wp: Waypoint) -> Arc | TurnInPlace | None:
    dx, dy = wp.x - s.position[0], wp.y - s.position[1]
    dist = math.hypot(dx, dy)
    if dist <= wp.tolerance:
        return None
    bearing = _wrap(math.atan2(dy, dx) - s.yaw)  # > 0: goal to the right (y right, §10)
    if abs(bearing) > math.radians(60.0):
        return TurnInPlace(bearing)
    length = min(wp.step, dist)
    dh = max(-wp.max_turn, min(wp.max_turn, 2.0 * bearing))  # an arc ending on the goal turns 2x bearing
    return Arc(length, dh)


def run_drive(
    plant: Plant,
    plan: Sequence[Primitive],
    options: DriveOptions | None = None,
    *,
    progress: Callable[[float], None] | None = None,
) -> DriveResult:
    """Execute ``plan`` on ``plant`` (already placed and settled) and record it (module docstring).

    ``progress``, if given, is called with the odometry increment (m) after each control cycle.
    """
    o = options or DriveOptions()
    g = plant.geom
    dt = plant.cfg.timestep
    n_ctrl = max(1, int(round(1.0 / (o.control_hz * dt))))
    n_samp = max(1, int(round(1.0 / (o.sample_hz * dt))))
    if n_ctrl % n_samp:
        n_samp = n_ctrl // max(1, round(n_ctrl / n_samp))
    driver = _Driver(g, o, plant)
    rec = _Recorder()
    steps: list[dict] = []
    odo = 0.0
    s = plant.sensors()
    last_cmd = np.zeros(6)
    last_eta = np.full(6, np.nan)
    flags = [False] * 4
    queue: list[Primitive] = list(plan)
    step_id = 0
    wp_steps = 0
    while queue:
        prim = queue[0]
        if isinstance(prim, Waypoint):
            nxt = _plan_waypoint(s, prim) if wp_steps < prim.max_steps else None
            if nxt is None:
                steps.append({"kind": "waypoint", "goal": [prim.x, prim.y],
                              "reached": wp_steps < prim.max_steps,
                              "error": float(math.hypot(prim.x - s.position[0], prim.y - s.position[1])),
                              "n_arcs": wp_steps})  # fmt: skip
                queue.pop(0)
                wp_steps = 0
                continue
            wp_steps += 1
            prim_now: Arc | TurnInPlace = nxt
        else:
            queue.pop(0)
            prim_now = prim
        cmd = arc_command(prim_now)
        pr = planar_rates(g, cmd)
        # steering phase: wheels held, corners to the arc's angles
        plant.command(np.zeros(6), pr.psi)
        t_end = plant.time + 20.0
        while plant.time < t_end:
            plant.step(n_ctrl)
            s = plant.sensors()
            rec.add(s, np.zeros(6), np.full(6, np.nan), odo, step_id, False, [False] * 4)
            if np.max(np.abs(s.psi - pr.psi)) < o.steer_tolerance:
                break
        # driving phase
        t0, yaw0 = plant.time, s.yaw
        xy_prev = s.position[:2].copy()
        yaw_prev = s.yaw
        turned = 0.0
        travelled = 0.0
        if isinstance(prim_now, TurnInPlace):
            nominal = abs(prim_now.delta_heading) / max(abs(pr.omega_z), 1e-9)
        else:
            nominal = abs(prim_now.length) / max(abs(pr.xdot), 1e-9)
        t_limit = t0 + o.timeout_factor * nominal + 10.0
        timeout = False
        while True:
            td, psi, eta, flags = driver(s, cmd)
            plant.command(td, psi)
            last_cmd, last_eta = td, eta
            for _ in range(n_ctrl // n_samp):
                plant.step(n_samp)
                s = plant.sensors()
                rec.add(s, last_cmd, last_eta, odo, step_id, True, flags)
            d = float(np.linalg.norm(s.position[:2] - xy_prev))
            xy_prev = s.position[:2].copy()
            travelled += d
            odo += d
            turned += _wrap(s.yaw - yaw_prev)
            yaw_prev = s.yaw
            if progress is not None:
                progress(d)
            if isinstance(prim_now, TurnInPlace):
                if abs(turned) >= abs(prim_now.delta_heading):
                    break
            elif travelled >= abs(prim_now.length):
                break
            if plant.time >= t_limit:
                timeout = True
                break
        duration = plant.time - t0
        # stop: wheels held for a moment
        plant.command(np.zeros(6), None)
        for _ in range(2):
            plant.step(n_ctrl)
            s = plant.sensors()
            rec.add(s, np.zeros(6), np.full(6, np.nan), odo, step_id, False, [False] * 4)
        kind = "turn_in_place" if isinstance(prim_now, TurnInPlace) else "arc"
        steps.append({
            "kind": kind,
            "length": 0.0 if kind == "turn_in_place" else prim_now.length,
            "delta_heading": prim_now.delta_heading,
            "radius": cmd.radius,
            "travelled": travelled,
            "turned": turned,
            "heading_error": turned - prim_now.delta_heading,
            "duration": duration,
            "nominal_duration": nominal,
            "timeout": timeout,
            "trctl": driver.uses_trctl(cmd),
            "yaw_start": yaw0,
        })  # fmt: skip
        step_id += 1
    return DriveResult(rec.arrays(), steps, o, plant.cfg.name, g.name)
