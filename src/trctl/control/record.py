"""The controller's record of one cycle, by name (``docs/user-guide.md`` §3).

``CycleRecord`` is a slotted, mutable structure with a named attribute per quantity of a control
cycle; the steps of ``trctl.control.controller.Controller`` write it and ``record`` turns it into the
cycle's ``trctl.io.telemetry.TelemetryRecord``. ``RECORD_SCALARS`` and ``RECORD_WHEELS`` name the
telemetry field each attribute fills; ``RECORD_FIELDS`` lists them all in the order of the record's
values (every field of the schema exactly once, checked at import by ``RecordLayout``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import chain
from operator import attrgetter

from ..io.telemetry import FIELD_NAMES, RecordLayout, TelemetryRecord, wheel_fields
from .params import Algorithm

__all__ = ["RECORD_FIELDS", "RECORD_SCALARS", "RECORD_WHEELS", "TELEMETRY_FIELDS", "CycleRecord", "record"]

_NAN = math.nan
_NAN6 = (_NAN,) * 6
_ZERO6 = (0.0,) * 6
_FALSE6 = (False,) * 6


@dataclass(slots=True)
class CycleRecord:
    """Every quantity of one control cycle, by name: the steps of ``Controller._cycle`` write it and
    ``record`` turns it into the telemetry record (``RECORD_SCALARS`` and ``RECORD_WHEELS`` name the
    field each attribute fills). Per-wheel attributes hold six values in trctl's wheel order (LF, RF,
    LM, RM, LR, RR); ``wheelie`` and ``lifted`` four, ``[lm, lr, rm, rr]``. One instance per
    controller is rewritten every cycle (slotted and mutable: no allocation per cycle)."""

    time: float = _NAN
    step_id: int = -1
    step_length: float = _NAN
    step_delta_heading: float = _NAN
    step_elapsed: float = 0.0
    cap: float = _NAN
    active: bool = False
    algorithm: int = int(Algorithm.PLANAR)
    control_mode: int = 0
    telem_mode: int = 0
    speed_ratio: float = 0.0
    beta_dot: float = _NAN
    rho_dot_l: float = _NAN
    rho_dot_r: float = _NAN
    wheelie: Sequence[bool] = (False,) * 4
    lifted: Sequence[bool] = (False,) * 4
    world_rates: Sequence[float] = (_NAN,) * 3
    rover_rates: Sequence[float] = (_NAN,) * 3
    eta: Sequence[float] = _ZERO6
    theta_dot: Sequence[float] = _ZERO6
    rate_cm_s: Sequence[float] = _ZERO6
    ack_cm_s: Sequence[float] = _ZERO6
    contact_fail: Sequence[bool] = _FALSE6
    rate_fail: Sequence[bool] = _FALSE6
    radius: float = _NAN
    direction: int = 0
    xdot: float = 0.0
    zdot: float = 0.0
    omega_z: float = 0.0
    odometry: float = 0.0
    limiting_wheel: int = -1
    fault_timeout: bool = False
    input_fault: bool = False
    rate_change_limited: bool = False
    roll: float = _NAN
    pitch: float = _NAN
    yaw: float = _NAN
    beta: float = _NAN
    rho: Sequence[float] = (_NAN, _NAN)
    steer: Sequence[float] = _NAN6
    steer_cmd: Sequence[float] = _ZERO6
    current: Sequence[float] = _NAN6
    wheel_pos: Sequence[float] = _NAN6
    variant: int = 0
    velocity_source: int = 0
    tf_fail: bool = False
    torque_desired: Sequence[float] = _NAN6
    torque_measured: Sequence[float] = _NAN6
    torque_correction: Sequence[float] = _ZERO6
    stalled: Sequence[bool] = _FALSE6


#: Telemetry field -> the ``CycleRecord`` attribute (a scalar) that fills it.
RECORD_SCALARS: dict[str, str] = {
    "time": "time", "step_id": "step_id", "step_length": "step_length",
    "step_delta_heading": "step_delta_heading", "step_elapsed": "step_elapsed", "theta_dot_cap": "cap",
    "f_trctl_active": "active", "f_trctl_algorithm": "algorithm", "f_trctl_control_mode": "control_mode",
    "f_trctl_telem_mode": "telem_mode", "f_trctl_speed_ratio": "speed_ratio",
    "f_differential_rate": "beta_dot", "f_bogie_l_rate": "rho_dot_l", "f_bogie_r_rate": "rho_dot_r",
    "cmd_radius": "radius", "cmd_direction": "direction", "xdot_cmd": "xdot", "zdot_cmd": "zdot",
    "omega_z_cmd": "omega_z", "odometry": "odometry", "limiting_wheel": "limiting_wheel",
    "f_fault_timeout": "fault_timeout", "f_input_fault": "input_fault",
    "rate_change_limited": "rate_change_limited", "roll": "roll", "pitch": "pitch", "yaw": "yaw",
    "differential": "beta", "f_trctl_variant": "variant", "f_velocity_source": "velocity_source",
    "f_torque_feedback_fail": "tf_fail",
}  # fmt: skip

_GROUPS: dict[tuple[str, ...], str] = {
    ("f_wheelie_lm", "f_wheelie_lr", "f_wheelie_rm", "f_wheelie_rr"): "wheelie",
    ("wheel_lifted_lm", "wheel_lifted_lr", "wheel_lifted_rm", "wheel_lifted_rr"): "lifted",
    ("f_world_x_rate", "f_world_y_rate", "f_world_z_rate"): "world_rates",
    ("f_rover_x_rate", "f_rover_y_rate", "f_rover_z_rate"): "rover_rates",
    ("bogie_l", "bogie_r"): "rho",
}

#: Per-wheel telemetry prefix -> the ``CycleRecord`` attribute holding its six values (trctl order).
RECORD_WHEELS: dict[str, str] = {
    "f_contact_angle": "eta", "f_theta_dot_cmd": "theta_dot", "f_wheel_rate_cmd": "rate_cm_s",
    "f_wheel_rate_ack": "ack_cm_s", "f_contact_fail": "contact_fail", "f_rate_fail": "rate_fail",
    "steer": "steer", "steer_cmd": "steer_cmd", "current": "current", "wheel_pos_cmd": "wheel_pos",
    "f_torque_desired": "torque_desired", "f_torque_measured": "torque_measured",
    "f_torque_correction": "torque_correction", "wheel_stalled": "stalled",
}  # fmt: skip

_SCALAR_KEYS = tuple(RECORD_SCALARS)
_GROUP_KEYS = (*_GROUPS, *map(wheel_fields, RECORD_WHEELS))
_RECORD_GET = attrgetter(*RECORD_SCALARS.values(), *_GROUPS.values(), *RECORD_WHEELS.values())

#: Every key of a telemetry record, in order: the names of ``trctl.io.telemetry.FIELDS`` (the one schema).
TELEMETRY_FIELDS: tuple[str, ...] = FIELD_NAMES

#: The fields ``record`` fills, in the order of its values (all of the schema: ``RecordLayout`` checks).
RECORD_FIELDS: tuple[str, ...] = (*_SCALAR_KEYS, *chain.from_iterable(_GROUP_KEYS))
LAYOUT = RecordLayout((*_SCALAR_KEYS, *_GROUP_KEYS))


def record(cy: CycleRecord) -> TelemetryRecord:
    """The telemetry record of cycle ``cy``: each field from its named attribute (``RECORD_SCALARS``,
    ``RECORD_WHEELS``), the attributes' values in one tuple in ``LAYOUT`` order (cheaper at 8 Hz
    than a 100-key dict). The controller replaces, never changes, the sequences it records."""
    return TelemetryRecord(_RECORD_GET(cy), LAYOUT)
