"""``PlantConfig``: the one schema of the physics testbed's plant parameters, and its presets.

Every physical parameter of the simulated rover lives here (SI units): masses, servo, contact, motor and
noise. Geometry files' ``[plant]`` tables and campaign grids set its fields through ``PlantConfig.from_dict``,
which names any unknown or bad field; ``validate`` is the one check.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

__all__ = ["PlantConfig"]


@dataclass(frozen=True)
class PlantConfig:
    """Physical parameters of the testbed rover (SI units).

    Masses: ``mass`` is the whole rover; wheels, steering housings, rockers and bogies take their
    share and the chassis the rest. Drive actuators are velocity servos ``tau = kv (cmd - rate)``
    clamped to ``drive_torque_limit`` (the real motor controllers track rate stiffly; ``kv`` is chosen
    so that the limit torque costs ``drive_rate_error`` of the rate cap). The estimated drive current
    is ``|tau| / (motor_kt * gear_ratio * gear_efficiency) + no_load_current`` (A).

    Contact: ``solref`` (time constant, damping ratio) and ``solimp`` of the rover-ground contacts;
    friction per surface comes from the terrain (``SurfacePatch``), ``friction`` is the default.
    Rolling resistance (module docstring): ``rolling_resistance`` and ``sand_rolling_resistance``
    (dimensionless ``c_rr``), refreshed every ``resistance_period`` s.
    Noise: Gaussian white noise on the gyro (rad/s), on suspension/steering angles (rad), a constant
    gyro bias (rad/s, body axes); all seeded by ``Plant(seed=...)``.
    """

    name: str = "scarecrow"
    mass: float = 318.0
    gravity: float = 9.81
    wheel_mass: float = 6.0
    wheel_width: float = 0.40
    steer_mass: float = 3.0
    rocker_mass: float = 10.0
    bogie_mass: float = 8.0
    chassis_size: tuple[float, float, float] = (1.6, 1.0, 0.45)  # box, m (x, y, z)
    chassis_bottom: float = 0.55  # m above ground on flat terrain
    timestep: float = 1.0 / 256.0  # 3.9 ms: 32 steps per 8 Hz control cycle, 16 per 16 Hz sample
    drive_torque_limit: float = 250.0  # N m at the wheel
    drive_rate_error: float = 0.1  # rate error at the torque limit, fraction of theta_dot_max
    wheel_armature: float = 40.0  # kg m^2, reflected motor inertia (see drive_kv)
    steer_kp: float = 20000.0  # N m / rad
    steer_torque_limit: float = 800.0
    suspension_damping: float = 5.0  # N m s / rad
    suspension_frictionloss: float = 1.0  # N m
    friction: float = 0.8
    solref: tuple[float, float] = (0.01, 1.0)
    solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    impratio: float = 10.0
    motor_kt: float = 0.025  # N m / A at the motor
    gear_ratio: float = 1500.0
    gear_efficiency: float = 0.5
    no_load_current: float = 0.05  # A
    rolling_resistance: float = 0.05  # c_rr on hard ground (moment c_rr R_w N opposing the spin)
    sand_rolling_resistance: float = 0.15  # c_rr on soft (sand) patches
    resistance_period: float = 1.0 / 32.0  # s, the rolling-resistance moments are refreshed this often
    gyro_noise: float = 0.0
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angle_noise: float = 0.0

    def validate(self) -> PlantConfig:
        positive = ("mass", "gravity", "wheel_mass", "wheel_width", "steer_mass", "rocker_mass",
                    "bogie_mass", "timestep", "drive_torque_limit", "drive_rate_error", "steer_kp",
                    "steer_torque_limit", "friction", "impratio", "motor_kt", "gear_ratio",
                    "gear_efficiency", "chassis_bottom")  # fmt: skip
        for n in positive:
            v = getattr(self, n)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"PlantConfig.{n}: must be a finite number > 0, got {v!r}")
        for n in ("wheel_armature", "suspension_damping", "suspension_frictionloss", "no_load_current",
                  "gyro_noise", "angle_noise", "rolling_resistance", "sand_rolling_resistance"):  # fmt: skip
            v = getattr(self, n)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"PlantConfig.{n}: must be a finite number >= 0, got {v!r}")
        links = 6 * (self.wheel_mass + self.steer_mass * 4 / 6) + 2 * (self.rocker_mass + self.bogie_mass)
        if links >= 0.8 * self.mass:
            raise ValueError(f"PlantConfig.mass: {self.mass} kg leaves too little for the chassis")
        if self.timestep > 0.01:
            raise ValueError(f"PlantConfig.timestep: {self.timestep} s is too coarse (<= 0.01 s)")
        rp = self.resistance_period
        if not (isinstance(rp, (int, float)) and math.isfinite(rp) and self.timestep <= rp <= 0.2):
            raise ValueError(f"PlantConfig.resistance_period: must lie in [timestep, 0.2] s, got {rp!r}")
        if self.rolling_resistance > 0.5 or self.sand_rolling_resistance > 0.5:
            raise ValueError("PlantConfig.rolling_resistance: c_rr above 0.5 is not a rolling wheel")
        if not np.all(np.isfinite(self.gyro_bias)) or len(self.gyro_bias) != 3:
            raise ValueError("PlantConfig.gyro_bias: three finite numbers, rad/s")
        return self

    @classmethod
    def preset(cls, name: str) -> PlantConfig:
        """``"scarecrow"`` (318 kg, Earth gravity, paper Sec. 3) or ``"curiosity"`` (899 kg, Mars
        gravity 3.71 m/s^2). Both weigh about the same, which is why Scarecrow was built."""
        key = name.strip().lower()
        if key == "scarecrow":
            return cls()
        if key == "curiosity":
            return cls(name="curiosity", mass=899.0, gravity=3.71, wheel_mass=15.0, steer_mass=8.0,
                       rocker_mass=25.0, bogie_mass=20.0)  # fmt: skip
        raise ValueError(f"PlantConfig.preset: unknown {name!r}; choose 'scarecrow' or 'curiosity'")

    def with_(self, **changes: Any) -> PlantConfig:
        """A validated copy with ``changes`` (field name -> value) applied.

        Parameters: ``changes`` — new field values, checked by ``validate``.
        """
        return replace(self, **changes).validate()

    @classmethod
    def from_dict(cls, table: Mapping[str, Any], *, base: PlantConfig | str | None = None) -> PlantConfig:
        """A validated config from a ``[plant]`` table (TOML/JSON-shaped: numbers, strings, lists).

        Parameters: ``table`` — field name -> value; a ``"preset"`` key names the preset the other
        fields change; ``base`` — the config (or preset name) to start from when the table names none
        (default ``"scarecrow"``). Unknown fields, wrong types and out-of-range values raise
        ``ValueError`` naming the field.
        """
        if not isinstance(table, Mapping):
            raise ValueError(f"[plant]: expected a table of fields, got {type(table).__name__}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        data = dict(table)
        preset = data.pop("preset", None)
        if preset is not None and not isinstance(preset, str):
            raise ValueError(f"[plant].preset: expected a preset name, got {preset!r}")
        start = base if isinstance(base, PlantConfig) else cls.preset(preset or base or "scarecrow")
        unknown = sorted(k for k in data if k not in fields)
        if unknown:
            raise ValueError(f"[plant]: unknown field(s) {', '.join(unknown)}; known: {', '.join(fields)}")
        changes: dict[str, Any] = {}
        for k, v in data.items():
            default = getattr(start, k)
            if isinstance(default, str):
                if not isinstance(v, str):
                    raise ValueError(f"[plant].{k}: expected a string, got {v!r}")
                changes[k] = v
            elif isinstance(default, bool):
                if not isinstance(v, bool):
                    raise ValueError(f"[plant].{k}: expected true or false, got {v!r}")
                changes[k] = v
            elif isinstance(default, tuple):
                ok = isinstance(v, (list, tuple)) and len(v) == len(default)
                if not ok or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                    raise ValueError(f"[plant].{k}: expected {len(default)} numbers, got {v!r}")
                changes[k] = tuple(float(x) for x in v)
            else:
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise ValueError(f"[plant].{k}: expected a number, got {v!r}")
                changes[k] = int(v) if isinstance(default, int) else float(v)
        try:
            return replace(start, **changes).validate()
        except ValueError as e:
            raise ValueError(str(e).replace("PlantConfig.", "[plant].", 1)) from None

    def drive_kv(self, theta_dot_max: float) -> float:
        """Velocity-servo gain, N m s / rad: the torque limit costs ``drive_rate_error`` of the cap.

        The servo is integrated implicitly only while it is below its torque limit; at the limit its
        force no longer depends on the rate and the step is explicit, so a lifted wheel (no ground to
        damp it) falls into a +/- limit torque cycle unless ``kv * timestep / I < 2``, with ``I`` the
        wheel's inertia about its axle plus ``wheel_armature``. ``build_mjcf`` refuses such a plant. The
        default armature, 40 kg m^2 (a ~1.8e-5 kg m^2 rotor through the 1500:1 gear ratio of the current
        model), satisfies it at the 3.9 ms step with Curiosity's 0.16 rad/s cap."""
        return self.drive_torque_limit / (self.drive_rate_error * theta_dot_max)

    def current(self, torque: np.ndarray) -> np.ndarray:
        """Estimated drive-motor current (A) from the wheel torque (N m): documented motor model."""
        return (
            np.abs(torque) / (self.motor_kt * self.gear_ratio * self.gear_efficiency) + self.no_load_current
        )
