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
    """Physical parameters of the testbed rover (SI units), each with its source or stated assumption.

    Masses: ``mass`` is the whole rover (Scarecrow 318 kg, built to weigh on Earth what Curiosity weighs
    on Mars, paper Sec. 3); wheels, steering housings, rockers and bogies take their share
    (``wheel_mass`` 6, ``steer_mass`` 3, ``rocker_mass`` 10, ``bogie_mass`` 8 kg: assumptions, no
    published breakdown) and the chassis the rest (234 kg, 74 %), a uniform box ``chassis_size`` whose
    centre of mass sits ``chassis_com_x`` ahead of O (0: above the middle wheels — an assumption; the
    middle-wheel load change of Fig. 12 moves with it, see docs/validation.md).

    Drive servo (inside MuJoCo, no Python in the physics step): a velocity servo with integral action,
    ``tau = kv (cmd - rate) + ki * integral(cmd - rate)``, the sum clamped to ``drive_torque_limit``
    (250 N m at the wheel, assumption). ``kv`` is chosen so that the limit torque costs
    ``drive_rate_error`` of the rate cap (``drive_kv``); ``ki = kv / drive_integral_time`` (0.25 s:
    the rate error of a steady load decays with that time constant; 0 gives the proportional-only
    servo). The integral part is an integrator actuator (its activation is the integrated rate command,
    a wheel-angle target), as motor controllers that track a position profile do.

    Current (``current``): signed like the torque, ``|tau| / (motor_kt gear_ratio gear_efficiency) +
    no_load_current`` in magnitude (0.025 N m/A, 1500:1, 0.5, 0.05 A: assumptions of a small brushless
    motor through a high-ratio gearhead; with them a wheel rolling on flat ground draws ~0.4 A, the
    flight mean being 0.35 A, paper Table 3, and a lifted wheel the no-load current).

    Contact: ``friction``, ``solref`` (time constant, damping ratio) and ``solimp`` are the rover side of
    every contact and the hard ground's softness; friction and soil softness per surface come from the
    terrain (``ground.SurfacePatch``), and the ground's geoms have the higher MuJoCo ``priority``, so a
    contact uses the ground's values (``ground.GROUND_PRIORITY``). ``grousers`` (default 0: smooth
    cylinders) adds that many thin boxes across each tread.
    Rolling resistance (``plant`` module docstring): ``rolling_resistance`` and ``sand_rolling_resistance``
    (dimensionless ``c_rr``, on hard and soft ground), refreshed every ``resistance_period`` s.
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
    chassis_com_x: float = 0.0  # m, body x of the chassis centre of mass (forward +), see docstring
    chassis_bottom: float = 0.55  # m above ground on flat terrain
    timestep: float = 1.0 / 256.0  # 3.9 ms: 32 steps per 8 Hz control cycle, 16 per 16 Hz sample
    drive_torque_limit: float = 250.0  # N m at the wheel
    drive_rate_error: float = 0.1  # rate error at the torque limit, fraction of theta_dot_max
    drive_integral_time: float = 0.25  # s, the servo's integral time kv / ki; 0: proportional only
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
    grousers: int = 0  # per wheel, thin boxes across the tread; 0: smooth cylinders
    grouser_height: float = 0.0075  # m
    grouser_thickness: float = 0.005  # m
    size_scale: float = 1.0  # lengths relative to Scarecrow's: scales the fixed link inertias (x^5)
    gyro_noise: float = 0.0
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angle_noise: float = 0.0

    def validate(self) -> PlantConfig:
        positive = ("mass", "gravity", "wheel_mass", "wheel_width", "steer_mass", "rocker_mass",
                    "bogie_mass", "timestep", "drive_torque_limit", "size_scale", "drive_rate_error",
                    "steer_kp",
                    "steer_torque_limit", "friction", "impratio", "motor_kt", "gear_ratio",
                    "gear_efficiency", "chassis_bottom")  # fmt: skip
        for n in positive:
            v = getattr(self, n)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"PlantConfig.{n}: must be a finite number > 0, got {v!r}")
        for n in ("wheel_armature", "suspension_damping", "suspension_frictionloss", "no_load_current",
                  "gyro_noise", "angle_noise", "rolling_resistance", "sand_rolling_resistance",
                  "drive_integral_time"):  # fmt: skip
            v = getattr(self, n)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"PlantConfig.{n}: must be a finite number >= 0, got {v!r}")
        if not (
            isinstance(self.grousers, int)
            and not isinstance(self.grousers, bool)
            and 0 <= self.grousers <= 72
        ):
            raise ValueError(f"PlantConfig.grousers: an integer 0..72 per wheel, got {self.grousers!r}")
        for n in ("grouser_height", "grouser_thickness"):
            v = getattr(self, n)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= 0.05):
                raise ValueError(f"PlantConfig.{n}: must lie in (0, 0.05] m, got {v!r}")
        v = self.chassis_com_x
        if not (isinstance(v, (int, float)) and math.isfinite(v) and abs(v) <= 0.5 * self.chassis_size[0]):
            raise ValueError(f"PlantConfig.chassis_com_x: must lie within the chassis box, got {v!r}")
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

    @classmethod
    def for_geometry(
        cls, geom: Any, base: PlantConfig | str = "scarecrow", table: Mapping[str, Any] | None = None
    ) -> PlantConfig:
        """The plant of rover ``geom``: ``base`` scaled to its size, then a ``[plant]`` ``table`` applied.

        Parameters: ``geom`` — a ``RoverGeometry``; ``base`` — a config or preset name (Scarecrow,
        sized for Curiosity's geometry, wheel radius 0.25 m); ``table`` — fields to set
        (``from_dict``), e.g. the geometry file's ``[plant]`` table. Scaling (a stated default, not a
        measurement): with ``s = R_w / 0.25 m``, lengths x s, masses x s^3, torques and suspension
        losses x s^4 (weight x lever), the reflected motor inertia x s^5; a rover within 10 % of
        Curiosity's size keeps ``base`` unscaled.
        """
        cfg = base if isinstance(base, PlantConfig) else cls.preset(base)
        s = float(geom.R_w) / 0.25
        if abs(s - 1.0) > 0.1:
            cfg = replace(
                cfg, name=f"{cfg.name}-scaled-{s:.2f}", size_scale=cfg.size_scale * s,
                mass=cfg.mass * s**3, wheel_mass=cfg.wheel_mass * s**3, steer_mass=cfg.steer_mass * s**3,
                rocker_mass=cfg.rocker_mass * s**3, bogie_mass=cfg.bogie_mass * s**3,
                wheel_width=cfg.wheel_width * s, chassis_bottom=cfg.chassis_bottom * s,
                chassis_size=tuple(v * s for v in cfg.chassis_size),  # type: ignore[arg-type]
                chassis_com_x=cfg.chassis_com_x * s,
                drive_torque_limit=cfg.drive_torque_limit * s**4, steer_kp=cfg.steer_kp * s**4,
                steer_torque_limit=cfg.steer_torque_limit * s**4,
                suspension_damping=cfg.suspension_damping * s**4,
                suspension_frictionloss=cfg.suspension_frictionloss * s**4,
                wheel_armature=cfg.wheel_armature * s**5, motor_kt=cfg.motor_kt * s**4,
                grouser_height=cfg.grouser_height * s, grouser_thickness=cfg.grouser_thickness * s,
            ).validate()  # fmt: skip
        return cls.from_dict(table, base=cfg) if table else cfg

    @classmethod
    def for_geometry_file(
        cls, geom: Any, path: str | None, base: PlantConfig | str = "scarecrow"
    ) -> PlantConfig:
        """``for_geometry`` with the ``[plant]`` table of geometry file ``path``, if it has one.

        Parameters: ``geom`` — the rover loaded from ``path`` (or a preset when ``path`` is None);
        ``path`` — the geometry TOML file or None; ``base`` — config or preset name to scale.
        Errors name the file and the field.
        """
        table = None
        if path:
            import tomllib
            from pathlib import Path

            try:
                data = tomllib.loads(Path(path).read_text())
            except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
                raise ValueError(f"{path}: cannot read its [plant] table ({e})") from None
            table = data.get("plant")
        try:
            return cls.for_geometry(geom, base, table)
        except ValueError as e:
            raise ValueError(f"{path}: {e}" if path else str(e)) from None

    def drive_kv(self, theta_dot_max: float) -> float:
        """Velocity-servo gain, N m s / rad: the torque limit costs ``drive_rate_error`` of the cap.

        The servo is integrated implicitly only while it is below its torque limit; at the limit its
        force no longer depends on the rate and the step is explicit, so a lifted wheel (no ground to
        damp it) falls into a +/- limit torque cycle unless ``kv * timestep / I < 2``, with ``I`` the
        wheel's inertia about its axle plus ``wheel_armature``. ``build_mjcf`` refuses such a plant. The
        default armature, 40 kg m^2 (a ~1.8e-5 kg m^2 rotor through the 1500:1 gear ratio of the current
        model), satisfies it at the 3.9 ms step with Curiosity's 0.16 rad/s cap."""
        return self.drive_torque_limit / (self.drive_rate_error * theta_dot_max)

    def drive_ki(self, theta_dot_max: float) -> float:
        """Integral gain of the drive servo, N m / rad: ``kv / drive_integral_time`` (0 when the time is 0).

        Parameters: ``theta_dot_max`` — the rover's wheel-rate cap (rad/s), which sets ``kv``.
        """
        if self.drive_integral_time <= 0:
            return 0.0
        return self.drive_kv(theta_dot_max) / self.drive_integral_time

    def current(self, torque: np.ndarray) -> np.ndarray:
        """Estimated drive-motor current (A), signed like the wheel torque (N m), as motor controllers
        report it: ``sign(tau) (|tau| / (motor_kt gear_ratio gear_efficiency) + no_load_current)``.

        Parameters: ``torque`` — wheel torques, N m (any shape); a zero torque draws no current.
        """
        t = np.asarray(torque, dtype=float)
        return np.sign(t) * (
            np.abs(t) / (self.motor_kt * self.gear_ratio * self.gear_efficiency) + self.no_load_current
        )
