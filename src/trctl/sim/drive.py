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
``DriveResult.telemetry``, ready for ``trctl.io.logs.write_table``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .. import planar_rates
from ..control.controller import Controller, ControllerOutput, ControllerSample, DriveStep
from ..control.params import ControllerParams, Variant
from ..control.sequence import Arc, TurnInPlace, Waypoint, waypoint_leg
from ..core import frames
from ..io import telemetry as tl
from .faults import Fault, SensorFaults
from .mujoco import RAW, Plant
from .mujoco.frames import heading_from_qroot
from .mujoco.raw import decode_raw
from .vo import VOEmulation, VOSource

__all__ = [
    "Arc",
    "TurnInPlace",
    "Waypoint",
    "Modes",
    "DriveOptions",
    "DriveResult",
    "run_drive",
    "telemetry_table",
    "sensor_columns",
]


@dataclass(frozen=True)
class Modes:
    """A sequence command between steps: TRCTL (``trctl``) and wheelie suppression (``wheelie``) on or
    off from here on (``None``: unchanged). ``DriveOptions.trctl`` / ``wheelie`` false keep them off
    for the whole drive (a baseline run of the same sequence)."""

    trctl: bool | None = None
    wheelie: bool | None = None


Primitive = Arc | TurnInPlace | Waypoint | Modes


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
    set ``trctl_enabled`` and ``wheelie.enabled``); ``faults``: injected faults (``trctl.sim.faults``),
    timed from the start of the drive, their noise drawn from ``fault_seed``; a jammed wheel
    (``wheel_stall``) stays jammed to the end of the drive; ``vo``: emulated visual odometry
    (``trctl.sim.vo``) handed to the controller as velocity fixes (used with ``velocity_source =
    "measured"``). With ``variant = "torque_feedback"`` the controller's rover model (mass, gravity,
    motor constants) is the plant's own (``plant_torque_model``)."""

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
    faults: tuple[Fault, ...] = ()
    fault_seed: int = 0
    vo: VOEmulation | None = None

    def controller_params(self) -> ControllerParams:
        p = self.params or ControllerParams()
        w = replace(p.wheelie, enabled=self.wheelie)
        if self.wheelie_current_threshold is not None:
            w = replace(w, current_threshold=self.wheelie_current_threshold)
        icr = p.icr_middle_threshold if self.params is not None else self.icr_middle_threshold
        return replace(
            p,
            trctl_enabled=self.trctl,
            icr_middle_threshold=icr,
            wheelie=w,
            control_period=1.0 / self.control_hz,
        )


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
    ``telemetry``: column table of the controller's 8 Hz records (``trctl.io.telemetry`` fields).
    ``sensors``: the controller's inputs, one row per cycle, in ``trctl replay``'s sensor-log schema
    (``sensor_columns``): replaying them reproduces ``telemetry``'s commands.
    """

    samples: dict[str, np.ndarray]
    steps: list[dict]
    options: DriveOptions
    plant_name: str
    geometry_name: str
    telemetry: dict[str, np.ndarray] = field(default_factory=dict)
    raw: np.ndarray | None = field(default=None, repr=False)
    sensors: dict[str, np.ndarray] = field(default_factory=dict)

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
    return waypoint_leg(float(pos[0]), float(pos[1]), yaw, wp)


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
        self.ctrl = Controller(plant.geom, plant_torque_model(o.controller_params(), plant))
        self.records = tl.RecordColumns()
        self.inputs: list[ControllerSample] = []
        self.driving: list[bool] = []
        self.buf = _Buffer(4096)
        self.last = plant.read()  # the latest raw row (the state the next cycle senses)
        self.faults = SensorFaults(o.faults, t0=plant.time, seed=o.fault_seed) if o.faults else None
        self.out: ControllerOutput | None = None  # the command in force (held when a sample is lost)
        self.vo = VOSource(o.vo, plant.time) if o.vo is not None else None
        self.on_record: Callable[[Mapping[str, Any]], None] | None = None

    def cycle(self, step: DriveStep | None, psi: np.ndarray | None = None):
        """One control cycle; ``psi`` overrides the steering targets (steering phase)."""
        p, o = self.plant, self.o
        s = p.sensors(self.last)  # the latest sample is the current state
        nan2 = (math.nan, math.nan)
        sample = ControllerSample(
            time=s.t, omega=tuple(s.omega), roll=s.roll, pitch=s.pitch, yaw=s.yaw, beta=s.beta,
            rho=tuple(s.rho), beta_dot=s.beta_dot if o.measured_rates else math.nan,
            rho_dot=tuple(s.rho_dot) if o.measured_rates else nan2, steer=tuple(s.psi),
            current=tuple(s.drive_current), step=step, wheel_rate=tuple(s.wheel_rate),
        )  # fmt: skip
        if self.vo is not None:
            if self.vo.due(s.t):
                self.vo.capture(s.t, decode_raw(self.last[None, :], p.cfg)["velocity"][0])
            fix = self.vo.deliver(s.t)
            if fix is not None:
                sample = replace(sample, velocity_fix=fix)
        seen = [sample]
        if self.faults is not None:
            for w, jammed in enumerate(self.faults.wheel_stalled(s.t)):
                if jammed and w not in p.disabled:
                    p.disable_wheel(w, "locked")
            seen = self.faults.apply(sample)
            if not seen and self.out is None:  # nothing to hold yet: the first sample gets through
                seen = [sample]
        for x in seen:
            self.inputs.append(x)
            self.out = self.ctrl.step(x)
            self.records.append(self.out.telemetry)
            if self.on_record is not None:
                self.on_record(self.out.telemetry)
            self.driving.append(bool(self.out.driving))
        out = self.out
        assert out is not None
        if seen:  # a lost sample: the actuators hold the last command, as a motor controller would
            p.command(out.theta_dot, out.steer_cmd if psi is None else psi)
        k = len(self.records) - 1
        for _ in range(self.per_cycle):
            p.step(self.n_samp)
            self.last = p.read(self.buf.row(k))
        return out

    def set_options(self, o: DriveOptions) -> None:
        """New controller parameters between steps (a sequence's mode command): a fresh controller,
        the commanded odometry carried on."""
        odo = self.ctrl.odometry
        self.o = o
        self.ctrl = Controller(self.plant.geom, plant_torque_model(o.controller_params(), self.plant))
        self.ctrl.odometry = odo

    def pose(self) -> tuple[np.ndarray, float]:
        """True position (world, trctl axes) and yaw of the latest sample."""
        pos, yaw = heading_from_qroot(self.last[RAW.qroot])
        if self.plant.geom.reversed:  # the internal model faces the user's rear (conventions §9)
            yaw = _wrap(float(frames.attitude_out(self.plant.geom, 0.0, 0.0, yaw)[2]))
        return pos, yaw


def plant_torque_model(params: ControllerParams, plant: Plant) -> ControllerParams:
    """``params`` with the torque-feedback rover model (mass, gravity, motor constants) taken from
    ``plant``, as a rover team would set its own; unchanged unless the variant is torque feedback.

    Parameters: ``params`` — the controller's parameters; ``plant`` — the physics plant driven.
    """
    if params.variant != Variant.TORQUE_FEEDBACK:
        return params
    c = plant.cfg
    tf = replace(
        params.torque_feedback, mass=c.mass, gravity=c.gravity,
        torque_per_amp=c.motor_kt * c.gear_ratio * c.gear_efficiency, no_load_current=c.no_load_current,
    )  # fmt: skip
    return replace(params, torque_feedback=tf)


def run_drive(
    plant: Plant,
    plan: Sequence[Primitive],
    options: DriveOptions | None = None,
    *,
    progress: Callable[[float], None] | None = None,
    on_record: Callable[[Mapping[str, Any]], None] | None = None,
) -> DriveResult:
    """Execute ``plan`` on ``plant`` (already placed and settled) through ``trctl.Controller`` and record
    it (module docstring). ``progress``, if given, is called with the distance driven (m) after each
    control cycle; ``on_record`` with each telemetry record as the controller makes it (to stream it,
    ``trctl.io.logs.TelemetryWriter``)."""
    o = options or DriveOptions()
    g = plant.geom
    L = _Loop(plant, o)
    L.on_record = on_record
    steps: list[dict] = []
    queue: list[Primitive] = list(plan)
    step_id = 0
    wp_steps = 0
    o_now = o
    while queue:
        prim = queue[0]
        pos, yaw = L.pose()
        if isinstance(prim, Modes):
            queue.pop(0)
            o_now = replace(
                o_now,
                trctl=o.trctl and (o_now.trctl if prim.trctl is None else prim.trctl),
                wheelie=o.wheelie and (o_now.wheelie if prim.wheelie is None else prim.wheelie),
            )
            L.set_options(o_now)
            continue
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
        step_timeout_s = L.ctrl.timeout  # before the stop cycles, which leave the controller idle
        # stop: wheels held for two cycles
        for _ in range(2):
            L.cycle(None)
        kind = "turn_in_place" if ds.is_turn_in_place else "arc"
        steps.append({
            "kind": kind,
            "length": ds.length,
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
            "controller_timeout_s": step_timeout_s,
            "commanded_odometry": L.ctrl.odometry - odo0,
            "trctl": bool(o_now.trctl and not _planar_reason(g, ds, L.ctrl.params)),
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
    cols = L.records.columns()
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
    return DriveResult(s, steps, o, p.cfg.name, p.geom.name, telemetry=cols, raw=raw.copy(),
                       sensors=sensor_columns(L.inputs))  # fmt: skip


_SUFFIXES = ("lf", "rf", "lm", "rm", "lr", "rr")  # wheel order (conventions §2)


def sensor_columns(samples: Sequence[ControllerSample]) -> dict[str, np.ndarray]:
    """The controller inputs of a run as a sensor log in ``trctl replay``'s schema (the columns of
    ``trctl.analysis.replay.SENSOR_COLUMNS`` and the measured-rate columns): gyro, attitude,
    suspension, steering, currents and the step (``step_id`` -1, length and delta heading 0 while not
    driving), one row per control cycle, user frame."""
    n = len(samples)

    def stack(values: list, k: int) -> np.ndarray:  # (n, k): a sequence of the wrong length raises
        return np.array(values, dtype=float).reshape(n, k) if n else np.zeros((0, k))

    f = np.empty((n, 25))
    f[:, 0:3] = stack([x.omega for x in samples], 3)
    f[:, 3:6] = stack([(x.roll, x.pitch, x.yaw) for x in samples], 3)
    f[:, 6:7] = stack([x.beta for x in samples], 1)
    f[:, 7:9] = stack([x.rho for x in samples], 2)
    f[:, 9:10] = stack([x.beta_dot for x in samples], 1)
    f[:, 10:12] = stack([x.rho_dot for x in samples], 2)
    f[:, 12:18] = stack([x.steer for x in samples], 6)
    f[:, 18:24] = stack([x.current for x in samples], 6)
    f[:, 24:25] = stack([x.time for x in samples], 1)
    sid = np.array([x.step.step_id if x.step is not None else -1 for x in samples], dtype=np.int64)
    L = np.array([x.step.length if x.step is not None else 0.0 for x in samples])
    dh = np.array([x.step.delta_heading if x.step is not None else 0.0 for x in samples])
    cols: dict[str, np.ndarray] = {"time": f[:, 24].copy()}
    for j, k in enumerate(("omega_x", "omega_y", "omega_z", "roll", "pitch", "yaw")):
        cols[k] = f[:, j].copy()
    cols["differential"], cols["bogie_l"], cols["bogie_r"] = f[:, 6].copy(), f[:, 7].copy(), f[:, 8].copy()
    for j, w in enumerate(_SUFFIXES):
        cols[f"steer_{w}"] = f[:, 12 + j].copy()
    for j, w in enumerate(_SUFFIXES):
        cols[f"current_{w}"] = f[:, 18 + j].copy()
    cols["step_id"], cols["step_length"], cols["step_delta_heading"] = sid, L, dh
    cols["differential_rate"], cols["bogie_l_rate"] = f[:, 9].copy(), f[:, 10].copy()
    cols["bogie_r_rate"] = f[:, 11].copy()
    return cols


def telemetry_table(result: DriveResult) -> dict[str, np.ndarray]:
    """The controller's 8 Hz telemetry (paper Table 1 field names) with the plant's ground truth at
    each cycle appended as extra columns, for ``trctl.io.logs.write_table``: ``sim_time``, ``sim_x``,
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
