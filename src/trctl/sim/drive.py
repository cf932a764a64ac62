"""The 8 Hz drive loop over the physics plant, driven by ``trctl.Controller`` (paper Sec. 3, 4.1, 6).

Primitives (Sec. 6): an **arc** given by its length and delta heading (straight when the delta is 0),
a **turn in place** (length 0), and **drive to waypoint**, a sequence of arcs re-planned after each
step from the rover's pose (the ground truth stands in for visual odometry). Each primitive first
steers the corner wheels with the drive wheels held, then drives.

Every control cycle (8 Hz, Sec. 4.1) the loop reads the plant's sensors, as a rover would (gyro,
attitude, suspension and steering angles, estimated drive currents; no measured suspension rates
unless ``DriveOptions.measured_rates``: the controller differentiates the angles, Sec. 5), hands them
to ``trctl.Controller.step`` as a ``ControllerSample`` and applies its ``ControllerOutput`` (wheel rates
and steering targets), which the plant holds while MuJoCo runs at its finer step. The controller
decides everything a rover's flight software decides: TRCTL or planar (turn in place, short arcs, ICR
near a middle wheel), wheelie suppression, the end of the step (its commanded odometry reaches the
step length) and the drive-step timeout. TRCTL off is the same controller with ``trctl_enabled =
false`` (the planar, double-Ackermann baseline).

Between cycles the loop samples the plant at ``sample_hz`` (16 Hz) into a preallocated buffer of raw
MuJoCo rows (``Plant.read``), decoded to trctl frames in one vectorised pass at the end
(``Plant.decode``); the controller's telemetry records (paper Table 1 field names) come back as
``DriveResult.telemetry``, ready for ``trctl.logs.write_table``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .. import DriveCommand, planar_rates
from ..control.controller import Controller, ControllerSample, DriveStep
from ..control.params import ControllerParams
from ..core import frames
from ..io import telemetry as tl
from .mujoco import RAW, Plant
from .mujoco.frames import heading_from_qroot

__all__ = [
    "Arc",
    "TurnInPlace",
    "Waypoint",
    "DriveOptions",
    "DriveResult",
    "run_drive",
    "arc_command",
    "telemetry_table",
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
    return _drive_step(arc, 0).command()


def _drive_step(prim: Arc | TurnInPlace, step_id: int) -> DriveStep:
    if isinstance(prim, TurnInPlace):
        return DriveStep.turn_in_place(prim.delta_heading, step_id)
    return DriveStep(prim.length, prim.delta_heading, step_id)


@dataclass(frozen=True)
class DriveOptions:
    """``trctl``: TRCTL on (else the controller's planar baseline); ``wheelie``: wheelie suppression on;
    ``control_hz`` (8 Hz, Sec. 4.1) and ``sample_hz`` (metrics); ``icr_middle_threshold`` (m, Sec. 3);
    ``timeout_factor``: the loop's own guard ends a step after this many times its planar duration plus
    10 s (the controller's drive-step timeout, Sec. 6, normally ends it first when TRCTL is on);
    ``steer_tolerance`` (rad) before driving; ``wheelie_current_threshold`` (A) overrides the
    suppressor's current threshold (it must match the plant's current model); ``measured_rates``:
    hand the controller the plant's true suspension rates instead of letting it differentiate the
    angles as Curiosity does; ``params``: full controller parameters (``trctl`` and ``wheelie`` still
    set ``trctl_enabled`` and ``wheelie.enabled``)."""

    trctl: bool = True
    wheelie: bool = True
    control_hz: float = 8.0
    sample_hz: float = 16.0
    icr_middle_threshold: float = 0.5
    timeout_factor: float = 2.5
    steer_tolerance: float = math.radians(0.5)
    wheelie_current_threshold: float | None = None
    measured_rates: bool = False
    params: ControllerParams | None = None

    def controller_params(self) -> ControllerParams:
        p = self.params or ControllerParams()
        w = replace(p.wheelie, enabled=self.wheelie)
        if self.wheelie_current_threshold is not None:
            w = replace(w, current_threshold=self.wheelie_current_threshold)
        icr = p.icr_middle_threshold if self.params is not None else self.icr_middle_threshold
        return replace(p, trctl_enabled=self.trctl, icr_middle_threshold=icr, wheelie=w)


@dataclass(frozen=True)
class DriveResult:
    """Samples at ``sample_hz`` (arrays with a leading sample axis), one summary per step, and the
    controller's telemetry.

    Samples (ground truth from the plant, trctl frames): ``t``, ``position`` (N, 3) world,
    ``roll``/``pitch``/``yaw``, ``omega`` (N, 3), ``beta``, ``rho`` (N, 2), ``rho_dot``, ``psi`` (N, 6),
    ``wheel_rate``, ``torque``, ``current`` (signed like the torque), ``normal``, ``tangential``,
    ``resultant`` (contact), ``hub`` (hub load cell), ``rim_speed``, ``ground_speed`` (m/s, slip truth,
    NaN off the ground) (N, 6),
    ``velocity`` (N, 3) body, ``odometry`` (N,) path length of O (m), ``chassis_contact`` (N,); and,
    held from the last control cycle: ``rate_cmd`` (N, 6), ``step`` (N,) step index, ``driving`` (N,)
    True while a step is being driven (not steering/stopping), ``wheelie`` (N, 4) suppression flags
    (lm, lr, rm, rr), ``eta`` (N, 6) contact angles (NaN when not driving), ``cycle`` (N,) index of
    the telemetry record in force.
    ``steps``: per step a dict (kind, commanded length / delta heading, achieved, duration, timeout).
    ``telemetry``: column table of the controller's 8 Hz records (``trctl.telemetry`` fields).
    """

    samples: dict[str, np.ndarray]
    steps: list[dict]
    options: DriveOptions
    plant_name: str
    geometry_name: str
    telemetry: dict[str, np.ndarray] = field(default_factory=dict)
    raw: np.ndarray | None = field(default=None, repr=False)

    def __getitem__(self, k: str) -> np.ndarray:
        return self.samples[k]


# ---------------------------------------------------------------------------------------------- buffer
class _Buffer:
    """Preallocated raw sample rows plus the index of the control cycle in force; doubles when full."""

    def __init__(self, capacity: int) -> None:
        self.raw = np.empty((max(capacity, 64), RAW.width))
        self.cycle = np.empty(self.raw.shape[0], dtype=np.int64)
        self.n = 0

    def row(self, cycle: int) -> np.ndarray:
        if self.n == self.raw.shape[0]:
            self.raw = np.concatenate([self.raw, np.empty_like(self.raw)])
            self.cycle = np.concatenate([self.cycle, np.empty_like(self.cycle)])
        self.cycle[self.n] = cycle
        self.n += 1
        return self.raw[self.n - 1]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _plan_waypoint(pos: np.ndarray, yaw: float, wp: Waypoint) -> Arc | TurnInPlace | None:
    dx, dy = wp.x - pos[0], wp.y - pos[1]
    dist = math.hypot(dx, dy)
    if dist <= wp.tolerance:
        return None
    bearing = _wrap(math.atan2(dy, dx) - yaw)  # > 0: goal to the right (y right, §10)
    if abs(bearing) > math.radians(60.0):
        return TurnInPlace(bearing)
    length = min(wp.step, dist)
    dh = max(-wp.max_turn, min(wp.max_turn, 2.0 * bearing))  # an arc ending on the goal turns 2x bearing
    return Arc(length, dh)


class _Loop:
    """The cycle machinery of ``run_drive``: sense, control, command, step and sample."""

    def __init__(self, plant: Plant, o: DriveOptions) -> None:
        self.plant, self.o = plant, o
        dt = plant.cfg.timestep
        self.n_ctrl = max(1, int(round(1.0 / (o.control_hz * dt))))
        n_samp = max(1, int(round(1.0 / (o.sample_hz * dt))))
        if self.n_ctrl % n_samp:
            n_samp = self.n_ctrl // max(1, round(self.n_ctrl / n_samp))
        self.n_samp = n_samp
        self.per_cycle = self.n_ctrl // n_samp
        self.ctrl = Controller(plant.geom, o.controller_params())
        self.records: list[dict] = []
        self.driving: list[bool] = []
        self.buf = _Buffer(4096)
        self.last = plant.read()  # the latest raw row (the state the next cycle senses)

    def cycle(self, step: DriveStep | None, psi: np.ndarray | None = None):
        """One control cycle; ``psi`` overrides the steering targets (steering phase)."""
        p, o = self.plant, self.o
        s = p.sensors(self.last)  # the latest sample is the current state
        nan2 = (math.nan, math.nan)
        out = self.ctrl.step(
            ControllerSample(
                time=s.t, omega=tuple(s.omega), roll=s.roll, pitch=s.pitch, yaw=s.yaw, beta=s.beta,
                rho=tuple(s.rho), beta_dot=s.beta_dot if o.measured_rates else math.nan,
                rho_dot=tuple(s.rho_dot) if o.measured_rates else nan2, steer=tuple(s.psi),
                current=tuple(s.drive_current), step=step,
            )
        )  # fmt: skip
        k = len(self.records)
        self.records.append(out.telemetry)
        self.driving.append(bool(out.driving))
        p.command(out.theta_dot, out.steer_cmd if psi is None else psi)
        for _ in range(self.per_cycle):
            p.step(self.n_samp)
            self.last = p.read(self.buf.row(k))
        return out

    def pose(self) -> tuple[np.ndarray, float]:
        """True position (world, trctl axes) and yaw of the latest sample."""
        pos, yaw = heading_from_qroot(self.last[RAW.qroot])
        if self.plant.geom.reversed:  # the internal model faces the user's rear (conventions §9)
            yaw = _wrap(float(frames.attitude_out(self.plant.geom, 0.0, 0.0, yaw)[2]))
        return pos, yaw


def run_drive(
    plant: Plant,
    plan: Sequence[Primitive],
    options: DriveOptions | None = None,
    *,
    progress: Callable[[float], None] | None = None,
) -> DriveResult:
    """Execute ``plan`` on ``plant`` (already placed and settled) through ``trctl.Controller`` and record
    it (module docstring). ``progress``, if given, is called with the distance driven (m) after each
    control cycle."""
    o = options or DriveOptions()
    g = plant.geom
    L = _Loop(plant, o)
    steps: list[dict] = []
    queue: list[Primitive] = list(plan)
    step_id = 0
    wp_steps = 0
    while queue:
        prim = queue[0]
        pos, yaw = L.pose()
        if isinstance(prim, Waypoint):
            nxt = _plan_waypoint(pos, yaw, prim) if wp_steps < prim.max_steps else None
            if nxt is None:
                steps.append({"kind": "waypoint", "goal": [prim.x, prim.y],
                              "reached": wp_steps < prim.max_steps,
                              "error": float(math.hypot(prim.x - pos[0], prim.y - pos[1])),
                              "n_arcs": wp_steps})  # fmt: skip
                queue.pop(0)
                wp_steps = 0
                continue
            wp_steps += 1
            prim_now: Arc | TurnInPlace = nxt
        else:
            queue.pop(0)
            prim_now = prim
        ds = _drive_step(prim_now, step_id)
        pr = planar_rates(g, ds.command())
        # steering phase: the controller idle (zero rates), corners servoed to the step's angles
        t_end = plant.time + 20.0
        while plant.time < t_end:
            L.cycle(None, pr.psi)
            if np.max(np.abs(frames.wheels_in(g, L.last[RAW.psi], odd=False) - pr.psi)) < o.steer_tolerance:
                break
        # driving phase: the controller drives the step until it reports it done or timed out
        t0 = plant.time
        pos0, yaw0 = L.pose()
        xy_prev, yaw_prev = pos0[:2].copy(), yaw0
        turned = travelled = 0.0
        if ds.is_turn_in_place:
            nominal = abs(ds.delta_heading) / max(abs(pr.omega_z), 1e-9)
        else:
            nominal = abs(ds.length) / max(abs(pr.xdot), 1e-9)
        t_limit = t0 + o.timeout_factor * nominal + 10.0
        guard = fault = False
        rejected = ""
        odo0 = L.ctrl.odometry
        while True:
            out = L.cycle(ds)
            pos, yaw = L.pose()
            d = float(np.linalg.norm(pos[:2] - xy_prev))
            xy_prev = pos[:2].copy()
            travelled += d
            turned += _wrap(yaw - yaw_prev)
            yaw_prev = yaw
            if progress is not None:
                progress(d)
            if out.step_done:
                break
            if out.fault_timeout:
                fault = True
                break
            if not out.driving:  # refused by the controller's command acceptance, or an internal error
                rejected = out.fault
                break
            if plant.time >= t_limit:
                guard = True
                break
        duration = plant.time - t0
        # stop: wheels held for two cycles
        for _ in range(2):
            L.cycle(None)
        kind = "turn_in_place" if ds.is_turn_in_place else "arc"
        steps.append({
            "kind": kind,
            "length": prim_now.length if isinstance(prim_now, Arc) else 0.0,
            "delta_heading": prim_now.delta_heading,
            "radius": ds.radius,
            "travelled": travelled,
            "turned": turned,
            "heading_error": turned - prim_now.delta_heading,
            "duration": duration,
            "nominal_duration": nominal,
            "timeout": fault or guard,
            "controller_timeout": fault,
            "rejected": rejected,
            "controller_timeout_s": L.ctrl.timeout,
            "commanded_odometry": L.ctrl.odometry - odo0,
            "trctl": bool(o.trctl and not _planar_reason(g, ds, L.ctrl.params)),
            "yaw_start": yaw0,
        })  # fmt: skip
        step_id += 1
    return _result(L, steps, o)


def _planar_reason(g, ds: DriveStep, params: ControllerParams) -> str:
    from ..control.controller import planar_reason

    return planar_reason(g, ds, params)


def _result(L: _Loop, steps: list[dict], o: DriveOptions) -> DriveResult:
    """Decode the buffer and attach the held per-cycle values to every sample (vectorised)."""
    p = L.plant
    raw = L.buf.raw[: L.buf.n]
    s = p.decode(raw)
    cyc = L.buf.cycle[: L.buf.n]
    cols = tl.records_to_columns(L.records) if L.records else tl.empty_columns(0)
    driving_c = np.asarray(L.driving, dtype=bool)
    if raw.shape[0]:
        xy = s["position"][:, :2]
        s["odometry"] = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
        drv = driving_c[cyc]
        s["driving"] = drv
        s["step"] = cols["step_id"][cyc]
        s["rate_cmd"] = tl.stack_wheels(cols, "f_theta_dot_cmd")[cyc]
        s["eta"] = np.where(drv[:, None], tl.stack_wheels(cols, "f_contact_angle")[cyc], np.nan)
        s["wheelie"] = np.stack([cols[f"f_wheelie_{w}"][cyc] for w in ("lm", "lr", "rm", "rr")], axis=1)
    else:
        s["odometry"] = np.zeros(0)
        s["driving"] = np.zeros(0, dtype=bool)
        s["step"] = np.zeros(0, dtype=np.int64)
        s["rate_cmd"] = s["eta"] = np.zeros((0, 6))
        s["wheelie"] = np.zeros((0, 4), dtype=bool)
    s["cycle"] = cyc.copy()
    return DriveResult(s, steps, o, p.cfg.name, p.geom.name, telemetry=cols, raw=raw.copy())


def telemetry_table(result: DriveResult) -> dict[str, np.ndarray]:
    """The controller's 8 Hz telemetry (paper Table 1 field names) with the plant's ground truth at
    each cycle appended as extra columns, for ``trctl.logs.write_table``: ``sim_time``, ``sim_x``,
    ``sim_y``, ``sim_z`` (world, m), ``driving``, and per wheel (Table 1 suffixes) ``load_*``
    (resultant ground force, N), ``hub_*`` (hub load cell, N), ``normal_*`` (N), ``drive_torque_*`` (N m),
    ``wheel_rate_*``
    (measured, rad/s). The ground truth is the last sample before the cycle's sensor read."""
    cols = dict(result.telemetry)
    s = result.samples
    n = len(next(iter(cols.values()))) if cols else 0
    cyc = s["cycle"]
    # the state a cycle sensed is the last sample of the previous cycle (the first: settle state)
    idx = np.full(n, -1, dtype=np.int64)
    if cyc.size:
        last_of = np.full(n, -1, dtype=np.int64)
        last_of[cyc] = np.arange(cyc.size)  # later samples overwrite: the last sample of each cycle
        idx[1:] = last_of[:-1]
    ok = idx >= 0
    j = np.where(ok, idx, 0)

    def pick(a: np.ndarray) -> np.ndarray:
        v = np.asarray(a, dtype=float)[j] if cyc.size else np.full((n, *np.shape(a)[1:]), np.nan)
        v[~ok] = np.nan
        return v

    cols["sim_time"] = pick(s["t"])
    pos = pick(s["position"]) if cyc.size else np.full((n, 3), np.nan)
    cols["sim_x"], cols["sim_y"], cols["sim_z"] = pos[:, 0], pos[:, 1], pos[:, 2]
    cols["driving"] = np.zeros(n, dtype=bool)
    if n and cyc.size:
        drv = np.zeros(n, dtype=bool)
        drv[cyc] = s["driving"]
        cols["driving"] = drv
    for key, prefix in (("resultant", "load"), ("hub", "hub"), ("normal", "normal"),
                        ("torque", "drive_torque"), ("wheel_rate", "wheel_rate")):  # fmt: skip
        v = pick(s[key]) if cyc.size else np.full((n, 6), np.nan)
        cols.update(tl.split_wheels(prefix, v))
    return cols
