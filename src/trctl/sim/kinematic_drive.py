"""A drive sequence on the kinematic testbed: ``trctl.Controller`` at 8 Hz driving a rover that is
settled on the terrain and moves exactly as commanded (no slip, no forces; paper Sec. 2.8, 6).

For each drive step of the sequence (``trctl.control.sequence.expand``: VO steps, waypoint arcs, the
TRCTL and wheelie commands) the path of O is settled ahead of time (``trctl.sim.kinematic.simulate``
from the step's start pose); then every control cycle the rover's state at its progress ``s`` along
that path is interpolated and handed to the controller as a ``ControllerSample`` — attitude, rocker
and bogie angles, steering, and the body rates of the settled path scaled from the planar speed it
was settled at to the speed the controller commanded in the previous cycle (no measured suspension
rates: the controller differentiates the angles, Sec. 5). The rover then advances by the body speed
the controller commands (``xdot_cmd``; for a turn in place ``omega_z_cmd`` times the farthest
wheel's distance from O), so a step lasts as long as TRCTL's commanded speed makes it last, and the
controller ends it (odometry, timeout) as on the rover. Steering is instantaneous and the testbed has
no drive currents: every wheel reports a nominal 0.35 A (Curiosity's flight average, Table 4), so
wheelie suppression never acts here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..control import Controller, ControllerParams, ControllerSample, planar_reason
from ..control.sequence import DriveSequence, Leg, expand
from ..core.ackermann import planar_rates
from ..core.geometry import RoverGeometry
from ..io import telemetry as tl
from ..terrain import Terrain
from .kinematic import simulate

__all__ = ["KinematicDrive", "drive_sequence", "NOMINAL_CURRENT"]

#: Drive current every wheel reports on the kinematic testbed, A (no forces there).
NOMINAL_CURRENT = 0.35


@dataclass(frozen=True)
class KinematicDrive:
    """A sequence driven on the kinematic testbed: the controller's 8 Hz ``telemetry`` (Table 1 field
    names, plus ``sim_x``, ``sim_y``, ``sim_z`` of O and ``sim_s`` the progress along the step's path),
    one dict per drive step (``steps``: number, kind, length, delta_heading, radius, duration s,
    nominal_duration s (planar), controller_timeout_s, timeout, rejected, trctl, speed_ratio), the
    rover and terrain names."""

    telemetry: dict[str, np.ndarray]
    steps: list[dict[str, Any]]
    geometry_name: str
    terrain_name: str
    metadata: dict[str, str] = field(default_factory=dict)

    def save(self, path: str | Path) -> Path:
        """Write the telemetry with ``trctl.io.logs.write_table`` (format by extension)."""
        from ..io.logs import write_table

        return write_table(path, self.telemetry, metadata=self.metadata)


def drive_sequence(
    seq: DriveSequence,
    terrain: Terrain,
    *,
    geom: RoverGeometry | None = None,
    params: ControllerParams | None = None,
    trctl: bool = True,
    wheelie: bool = True,
    spacing: float = 2e-3,
    control_hz: float = 8.0,
    timeout_factor: float = 2.5,
) -> KinematicDrive:
    """Drive ``seq`` over ``terrain`` on the kinematic testbed (module docstring). ``geom`` and
    ``params`` default to the sequence's own; ``trctl`` / ``wheelie`` false keep TRCTL / suppression
    off for the whole drive (a baseline run). ``spacing``: settling interval, m; the loop's own guard
    ends a step after ``timeout_factor`` times its planar duration plus 10 s."""
    g = geom or seq.geometry_model()
    base = params or seq.controller_params()
    dt = 1.0 / control_hz
    far = float(np.hypot(g.user_wheel_positions[:, 0], g.user_wheel_positions[:, 1]).max())
    records = tl.RecordColumns()
    extra: list[tuple[float, float, float, float]] = []  # sim_x, sim_y, sim_z, sim_s per record
    steps: list[dict[str, Any]] = []
    ctrl: Controller | None = None
    key: tuple[bool, bool] | None = None
    t = 0.0
    for leg in expand(seq):
        k = (trctl and leg.trctl, wheelie and leg.wheelie)
        if k != key:  # a mode command: a fresh controller, the commanded odometry carried on
            p = replace(base, trctl_enabled=k[0], wheelie=replace(base.wheelie, enabled=k[1]))
            odo = ctrl.odometry if ctrl is not None else 0.0
            ctrl = Controller(g, p)
            ctrl.odometry = odo
            key = k
        assert ctrl is not None
        st, t = _drive_leg(leg, g, terrain, ctrl, t, dt, far, spacing, timeout_factor, records, extra)
        steps.append(st)
    cols = records.columns()
    ex = np.array(extra, dtype=np.float64).reshape(-1, 4)
    cols.update(sim_x=ex[:, 0], sim_y=ex[:, 1], sim_z=ex[:, 2], sim_s=ex[:, 3])
    md = {
        "testbed": "kinematic",
        "sequence": seq.name,
        "rover": g.name,
        "terrain": terrain.name or terrain.kind,
    }
    return KinematicDrive(cols, steps, g.name, terrain.name or terrain.kind, md)


def _drive_leg(leg: Leg, g: RoverGeometry, terrain: Terrain, ctrl: Controller, t: float, dt: float,
               far: float, spacing: float, timeout_factor: float, records: tl.RecordColumns,
               extra: list) -> tuple[dict[str, Any], float]:  # fmt: skip
    ds = leg.step
    cmd = ds.command()
    cur = (NOMINAL_CURRENT,) * 6
    info: dict[str, Any] = {
        "step": leg.number, "kind": "turn_in_place" if ds.is_turn_in_place else "arc",
        "length": ds.length, "delta_heading": ds.delta_heading, "radius": ds.radius,
        "trctl": bool(ctrl.params.trctl_enabled and not planar_reason(g, ds, ctrl.params)),
    }  # fmt: skip
    try:
        pr = planar_rates(g, cmd)
    except ValueError as e:
        info.update(duration=0.0, nominal_duration=math.nan, controller_timeout_s=math.inf, timeout=False,
                    rejected=f"command rejected: {e}", speed_ratio=math.nan)  # fmt: skip
        return info, t
    over = 2.0 * g.R_w * g.theta_dot_max * dt + 4.0 * spacing  # one cycle past the end, and margin
    start = (leg.start.x, leg.start.y, leg.start.yaw)
    if ds.is_turn_in_place:
        v_run = far * abs(pr.omega_z)
        run = simulate(
            g, terrain, cmd, angle=abs(ds.delta_heading) + over / far, spacing=spacing, start=start
        )
        nominal = abs(ds.delta_heading) / abs(pr.omega_z)
    else:
        v_run = abs(pr.xdot)
        run = simulate(g, terrain, cmd, distance=abs(ds.length) + over, spacing=spacing, start=start)
        nominal = abs(ds.length) / v_run
    st = run.state
    cols = np.column_stack([run.roll, run.pitch, run.yaw, st.beta, st.rho, st.omega, st.psi, run.position])
    sgrid, smax = run.s, float(run.s[-1])

    def at(s: float) -> np.ndarray:
        s = min(max(s, 0.0), smax)
        i = int(np.searchsorted(sgrid, s, side="right")) - 1
        i = min(max(i, 0), sgrid.size - 2)
        w = (s - sgrid[i]) / (sgrid[i + 1] - sgrid[i])
        return cols[i] + w * (cols[i + 1] - cols[i])

    s = v = 0.0
    n = 0
    rejected = ""
    fault = guard = False
    limit = timeout_factor * nominal + 10.0
    ratios: list[float] = []
    while True:
        x = at(s)
        f = v / v_run
        out = ctrl.step(ControllerSample(
            time=t, omega=(x[6] * f, x[7] * f, x[8] * f), roll=x[0], pitch=x[1], yaw=x[2], beta=x[3],
            rho=(x[4], x[5]), steer=tuple(x[9:15]), current=cur, step=ds,
        ))  # fmt: skip
        rec = out.telemetry
        records.append(rec)
        extra.append((x[15], x[16], x[17], s))
        n += 1
        t += dt
        if out.step_done:
            break
        if out.fault_timeout:
            fault = True
            break
        if not out.driving:
            rejected = out.fault
            break
        if out.active:
            c6 = np.array([[rec[c] for c in _CMD]])
            ratios.append(float(tl.speed_ratio(c6, np.array([[rec[c] for c in _ACK]]))[0]))
        v = abs(float(rec["omega_z_cmd"])) * far if ds.is_turn_in_place else abs(float(rec["xdot_cmd"]))
        s += v * dt
        if n * dt > limit:
            guard = True
            break
    duration = n * dt
    timeout_s = float(ctrl.timeout)
    x = at(s)
    for _ in range(2):  # stop: wheels held for two cycles
        idle = ctrl.step(ControllerSample(time=t, roll=x[0], pitch=x[1], yaw=x[2], beta=x[3],
                                          rho=(x[4], x[5]), steer=tuple(x[9:15]), current=cur))  # fmt: skip
        records.append(idle.telemetry)
        extra.append((x[15], x[16], x[17], s))
        t += dt
    info.update(duration=duration, nominal_duration=nominal, controller_timeout_s=timeout_s,
                timeout=fault or guard, controller_timeout=fault, rejected=rejected,
                travelled=s if not ds.is_turn_in_place else 0.0,
                speed_ratio=float(np.mean(ratios)) if ratios else math.nan)  # fmt: skip
    return info, t


_CMD = tl.wheel_fields("f_wheel_rate_cmd")
_ACK = tl.wheel_fields("f_wheel_rate_ack")
