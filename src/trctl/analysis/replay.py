"""Replay a recorded sensor log through ``trctl.Controller`` and write its telemetry (``trctl replay``).

Sensor log schema: a column table (CSV, Parquet or MCAP read by ``trctl.io.logs.read_table``; MCAP topic
``sensors`` or the file's only topic), one row per 8 Hz sample, user frame (conventions §4, §6, §10):

| column | unit | required | meaning |
|---|---|---|---|
| ``time`` | s | yes | sample time |
| ``omega_x``, ``omega_y``, ``omega_z`` | rad/s | yes | body attitude rates |
| ``roll``, ``pitch``, ``yaw`` | rad | yes | attitude (Z-Y-X, §10) |
| ``differential``, ``bogie_l``, ``bogie_r`` | rad | yes | beta, rho (left, right) |
| ``differential_rate``, ``bogie_l_rate``, ``bogie_r_rate`` | rad/s | no | measured rates (1) |
| ``steer_lf`` ... ``steer_rr`` | rad | yes | measured steering angles (six suffixes lf, lm, lr, rf, rm, rr) |
| ``current_lf`` ... ``current_rr`` | A | yes | drive currents |
| ``step_id`` | | yes | drive step; < 0 (or non-finite) when not driving |
| ``step_length`` | m | yes | the step's signed length L |
| ``step_delta_heading`` | rad | yes | the step's delta heading (> 0 right); L = 0: turn in place |

(1) absent or NaN: computed from the angles (``trctl.control.controller``, "calculated rates").

A step starts when ``(step_id, step_length, step_delta_heading)`` changes. A row whose primitive
cannot be driven (both 0, non-finite, steering beyond limits) is rejected by the controller, flagged
(``f_input_fault``) and gets zero rates; bad sensor values are the controller's ordinary flagged
fallbacks. A file that cannot be read, lacks a column, or holds no rows is an error: one line on
stderr, exit status 1, no output file.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.controller import Controller, ControllerSample, DriveStep
from ..control.params import ControllerParams
from ..core.geometry import RoverGeometry

__all__ = [
    "OPTIONAL_COLUMNS",
    "ReplayResult",
    "SENSOR_COLUMNS",
    "replay",
    "summary",
    "synthetic_sensor_log",
]

_SUFFIXES = ("lf", "rf", "lm", "rm", "lr", "rr")  # trctl's wheel order (conventions §2)
#: Required sensor-log columns.
SENSOR_COLUMNS: tuple[str, ...] = (
    "time", "omega_x", "omega_y", "omega_z", "roll", "pitch", "yaw", "differential", "bogie_l", "bogie_r",
    *(f"steer_{s}" for s in _SUFFIXES), *(f"current_{s}" for s in _SUFFIXES),
    "step_id", "step_length", "step_delta_heading",
)  # fmt: skip
#: Optional columns (measured suspension rates).
OPTIONAL_COLUMNS: tuple[str, ...] = ("differential_rate", "bogie_l_rate", "bogie_r_rate")


_STEP_ID_MAX = 2.0**63  # the smallest float beyond int64


@dataclass(frozen=True)
class _RejectedStep:
    """A primitive from the log that is not a valid ``DriveStep``; the controller rejects it (flagged)."""

    step_id: int
    length: float
    delta_heading: float
    reason: str

    def __str__(self) -> str:
        return self.reason


@dataclass(frozen=True)
class ReplayResult:
    """Telemetry ``columns`` (``trctl.io.telemetry`` schema), the number of samples, the controller's
    internal-error count (0 unless a bug was caught by the never-raise guard) and ``seconds``, the wall
    time of the loop over the samples (the controller, and its records turned into columns as they
    come)."""

    columns: dict[str, np.ndarray]
    n_samples: int
    internal_errors: int
    seconds: float


def _col(columns: Mapping[str, np.ndarray], name: str, n: int) -> list[float]:
    a = np.asarray(columns[name])
    if a.dtype.kind not in "biuf":
        raise ValueError(f"column {name!r}: expected numbers, got {a.dtype}")
    return a.astype(np.float64).tolist()


def replay(
    columns: Mapping[str, np.ndarray],
    geom: RoverGeometry,
    params: ControllerParams | None = None,
    sink: Callable[[Mapping[str, Any]], None] | None = None,
    block_sink: Callable[[Mapping[str, np.ndarray]], None] | None = None,
) -> ReplayResult:
    """Run a fresh controller over every row of a sensor log (module docstring for the columns).

    ``columns`` is the sensor log, ``geom`` the rover, ``params`` the controller's parameters (defaults
    if None); ``sink``, if given, receives each telemetry record as it is made; ``block_sink``, if
    given, receives the telemetry as it is made in blocks of columns of a few hundred rows (in order,
    each row once: ``trctl.io.logs.TelemetryWriter.write`` takes either and streams them to disk; blocks
    cost it less). Raises ``ValueError`` naming the first missing or non-numeric column, or for an
    empty table; the per-sample controller itself never raises."""
    from ..io.telemetry import RecordColumns

    missing = [c for c in SENSOR_COLUMNS if c not in columns]
    if missing:
        raise ValueError(f"sensor log lacks column(s) {', '.join(missing)} (see trctl replay --help)")
    n = len(np.asarray(columns["time"]))
    if n == 0:
        raise ValueError("sensor log has no rows")
    L: dict[str, list[float]] = {c: _col(columns, c, n) for c in SENSOR_COLUMNS}
    nan = [math.nan] * n
    for c in OPTIONAL_COLUMNS:
        L[c] = _col(columns, c, n) if c in columns else nan
    steer = list(zip(*(L[f"steer_{s}"] for s in _SUFFIXES), strict=True))
    current = list(zip(*(L[f"current_{s}"] for s in _SUFFIXES), strict=True))
    omega = list(zip(L["omega_x"], L["omega_y"], L["omega_z"], strict=True))
    rho = list(zip(L["bogie_l"], L["bogie_r"], strict=True))
    rho_dot = list(zip(L["bogie_l_rate"], L["bogie_r_rate"], strict=True))

    ctl = Controller(geom, params)
    steps: dict[tuple[float, float, float], DriveStep | _RejectedStep | None] = {}
    records = RecordColumns(on_block=block_sink)
    t0 = time.perf_counter()
    for i in range(n):
        key = (L["step_id"][i], L["step_length"][i], L["step_delta_heading"][i])
        if key not in steps:
            steps[key] = _step_of(*key)
        rec = (
            ctl.step(
                ControllerSample(
                    time=L["time"][i], omega=omega[i], roll=L["roll"][i], pitch=L["pitch"][i],
                    yaw=L["yaw"][i], beta=L["differential"][i], rho=rho[i],
                    beta_dot=L["differential_rate"][i], rho_dot=rho_dot[i], steer=steer[i],
                    current=current[i], step=steps[key],  # type: ignore[arg-type]
                )
            ).telemetry
        )  # fmt: skip
        records.append(rec)
        if sink is not None:
            sink(rec)
    seconds = time.perf_counter() - t0
    return ReplayResult(records.columns(), n, ctl.internal_errors, seconds)


def _step_of(sid: float, length: float, dh: float) -> DriveStep | _RejectedStep | None:
    if not math.isfinite(sid) or sid < 0:
        return None
    if sid >= _STEP_ID_MAX:  # an int64 telemetry field cannot carry it: this row's step is rejected
        return _RejectedStep(-1, length, dh, f"step_id {sid!r} beyond the int64 range of telemetry")
    try:
        return DriveStep(length, dh, int(sid))
    except ValueError as e:
        return _RejectedStep(int(sid), length, dh, str(e))


def summary(res: ReplayResult) -> dict[str, Any]:
    """Machine-readable figures of a replay (``--json``)."""
    from ..control.wheelie import wheelie_events
    from ..io.telemetry import mean_speed_ratio

    cols = res.columns
    active = cols["f_trctl_active"]
    w = wheelie_events(
        cols["time"], cols["odometry"],
        np.column_stack([cols[k] for k in ("f_wheelie_lm", "f_wheelie_lr", "f_wheelie_rm", "f_wheelie_rr")]),
    )  # fmt: skip
    msr, used = mean_speed_ratio(cols, return_count=True)

    def num(x: float) -> float | None:
        return float(x) if math.isfinite(x) else None

    return {
        "samples": res.n_samples,
        "active_samples": int(active.sum()),
        "adaptive_samples": int((active & (cols["f_trctl_algorithm"] == 0)).sum()),
        "mean_speed_ratio": num(msr),
        "speed_ratio_samples": int(used),
        "odometry_m": num(float(cols["odometry"][-1])),
        "input_fault_samples": int(cols["f_input_fault"].sum()),
        "timeout_fault": bool(cols["f_fault_timeout"].any()),
        "wheelie_events": w.n_events,
        "mean_wheelie_duration_s": num(w.mean_duration),
        "mean_wheelie_distance_m": num(w.mean_distance),
        "internal_errors": res.internal_errors,
        "controller_seconds": res.seconds,
        "samples_per_s": res.n_samples / res.seconds if res.seconds > 0 else None,
    }


def synthetic_sensor_log(geom: RoverGeometry, n: int = 800, seed: int = 0) -> dict[str, np.ndarray]:
    """A sensor log for examples, tests and benchmarks (not a physical simulation; for that see
    ``trctl.sim``): 8 Hz, a 2 m arc, a turn in place and a straight 1 m step, with smooth suspension
    motion (the controller computes the rates from the angles) and sensor noise."""
    from ..core.ackermann import planar_rates

    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.125
    k = np.arange(n)
    third = n // 3
    sid = np.where(k < third, 0, np.where(k < 2 * third, 1, 2))
    length = np.select([sid == 0, sid == 1], [2.0, 0.0], 1.0)
    dh = np.select([sid == 0, sid == 1], [0.4, -0.3], 0.0)
    cols: dict[str, np.ndarray] = {"time": t}
    cmds = [DriveStep(2.0, 0.4).command(), DriveStep(0.0, -0.3).command(), DriveStep(1.0, 0.0).command()]
    ps = [planar_rates(geom, c) for c in cmds]
    wz = np.array([p.omega_z for p in ps])[sid]
    cols["omega_x"] = 0.01 * np.sin(0.3 * t) + rng.normal(0, 1e-3, n)
    cols["omega_y"] = 0.01 * np.cos(0.2 * t) + rng.normal(0, 1e-3, n)
    cols["omega_z"] = wz + rng.normal(0, 1e-3, n)
    cols["roll"] = 0.05 * np.sin(0.05 * t)
    cols["pitch"] = 0.08 * np.sin(0.04 * t)
    cols["yaw"] = np.cumsum(cols["omega_z"]) * 0.125
    cols["differential"] = 0.05 * np.sin(0.25 * t) + rng.normal(0, 2e-4, n)
    cols["bogie_l"] = 0.08 * np.sin(0.4 * t + 1.0) + rng.normal(0, 2e-4, n)
    cols["bogie_r"] = 0.06 * np.sin(0.35 * t + 2.0) + rng.normal(0, 2e-4, n)
    psi = np.array([p.psi for p in ps])[sid]
    for j, s in enumerate(_SUFFIXES):
        cols[f"steer_{s}"] = psi[:, j] + rng.normal(0, 1e-3, n)
    for s in _SUFFIXES:
        cols[f"current_{s}"] = 0.35 + rng.normal(0, 0.03, n)
    cols["step_id"] = sid.astype(np.int64)
    cols["step_length"] = length
    cols["step_delta_heading"] = dh
    return cols
