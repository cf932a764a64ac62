"""Rover geometry in the paper's parameters (Table A1, Fig. 2), validated, with presets and TOML I/O.

All lengths in metres and angles in radians (conventions §1). Link parameters follow conventions §5;
they are always stored in the paper's internal frame. A rover whose bogie is at the front (the JPL Open
Source Rover) sets ``reversed=True`` and is converted at the public API boundary (conventions §9).

``WHEEL_NAMES`` are the wheel labels in array order, ``("LF", "RF", "LM", "RM", "LR", "RR")``
(conventions §2); ``PRESETS`` the built-in rovers by name.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields, replace
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["BOUNDS", "RoverGeometry", "Wheel", "WHEEL_NAMES", "PRESETS"]


class Wheel(IntEnum):
    """Wheel index in every ``(..., 6)`` array (conventions §2): paper wheel i is index i - 1."""

    LF = 0
    RF = 1
    LM = 2
    RM = 3
    LR = 4
    RR = 5


WHEEL_NAMES: tuple[str, ...] = tuple(w.name for w in Wheel)

#: The wheel permutation between the user's and the paper's frame for a reversed rover (§9); it is its
#: own inverse.
REVERSED_WHEELS = np.array([5, 4, 3, 2, 1, 0])

_IDENTITY_TOL = 1e-6  # m; rounding link parameters to 4 decimals already breaks this (~1e-4 m)

_DEG = math.pi / 180.0
#: Physical plausibility bounds ``name -> (low, high, unit)`` (inclusive) on every numeric geometry
#: value. They admit rovers from a desk-top model with 2 cm wheels (the JPL Open Source Rover has
#: 7.5 cm ones) to machines twice Curiosity's size (25 cm wheels, 1.2 m half-track), and reject values
#: that no rocker-bogie rover has (a 1e-300 m link, a 1e300 rad/s motor cap): those are typing or unit
#: errors that would otherwise give absurd but finite commands. The kappas and the flat-ground identities
#: are checked besides. Stated in docs/user-guide.md.
BOUNDS: dict[str, tuple[float, float, str]] = {
    "l_fd": (0.01, 5.0, "m"),
    "l_db": (0.01, 5.0, "m"),
    "l_bm": (0.01, 5.0, "m"),
    "l_br": (0.01, 5.0, "m"),
    "R_w": (0.02, 1.5, "m"),
    "Y_of": (0.02, 5.0, "m"),
    "Y_om": (0.02, 5.0, "m"),
    "Y_or": (0.02, 5.0, "m"),
    "X_od": (-5.0, 5.0, "m"),
    "Z_od": (-10.0, -0.02, "m"),
    "kappa1": (-89.0 * _DEG, 89.0 * _DEG, "rad"),
    "kappa2": (-89.0 * _DEG, 89.0 * _DEG, "rad"),
    "kappa3": (-89.0 * _DEG, 89.0 * _DEG, "rad"),
    "kappa4": (-89.0 * _DEG, 89.0 * _DEG, "rad"),
    "theta_dot_max": (1e-3, 100.0, "rad/s"),
    "steer_limit": (1.0 * _DEG, 89.9 * _DEG, "rad"),
    "beta_limit": (1.0 * _DEG, 89.9 * _DEG, "rad"),
    "rho_limit": (1.0 * _DEG, 89.9 * _DEG, "rad"),
    "rate_limit": (1e-3, 100.0, "rad/s"),
}
#: The largest wheel rim speed ``R_w * theta_dot_max`` accepted, m/s (fast hobby rovers reach 2-3 m/s).
MAX_RIM_SPEED = 10.0


@dataclass(frozen=True)
class RoverGeometry:
    """Rigid-body model of a six-wheel rocker-bogie rover (paper Table A1).

    Parameters are the paper's, in its internal frame (conventions §5), metres and radians: ``l_fd``,
    ``kappa1`` (rocker pivot D to the front wheel's steering axis A1: length, angle); ``l_db``, ``kappa2``
    (D to the bogie pivot B); ``l_bm``, ``kappa3`` (B to the middle wheel A3); ``l_br``, ``kappa4`` (B to
    the rear wheel A5); ``R_w`` (wheel radius); ``Y_of``, ``Y_om``, ``Y_or`` (lateral offsets of the
    front, middle and rear wheels from the body x-z plane); ``X_od``, ``Z_od`` (O to D, ``Z_od < 0``).
    ``theta_dot_max`` is the drive-motor rate cap (rad/s); ``steer_limit`` the largest steering magnitude
    (rad) of a steerable wheel; ``beta_limit`` and ``rho_limit`` bound the rocker and bogie angles that
    the algorithm accepts as physical, ``rate_limit`` (rad/s) the attitude and suspension rates (inputs
    beyond them are flagged, not used); ``steerable`` says which wheels steer. ``reversed`` marks a rover
    whose bogie is at the front (conventions §9); ``name`` labels it in outputs.
    """

    l_fd: float
    kappa1: float
    l_db: float
    kappa2: float
    l_bm: float
    kappa3: float
    l_br: float
    kappa4: float
    R_w: float
    Y_of: float
    Y_om: float
    Y_or: float
    X_od: float
    Z_od: float
    theta_dot_max: float
    steer_limit: float = math.radians(85.0)
    beta_limit: float = math.radians(45.0)
    rho_limit: float = math.radians(45.0)
    rate_limit: float = 2.0
    steerable: tuple[bool, bool, bool, bool, bool, bool] = (True, True, False, False, True, True)
    reversed: bool = False
    name: str = "custom"

    def __hash__(self) -> int:
        # the core caches per-geometry constants; hashing 22 fields on every call costs microseconds
        h = self.__dict__.get("_hash")
        if h is None:
            h = hash(tuple(getattr(self, f.name) for f in fields(self)))
            object.__setattr__(self, "_hash", h)
        return h

    # ------------------------------------------------------------------ derived values
    @property
    def x_fm(self) -> float:
        """Longitudinal distance front to middle wheels on flat ground (Table A1)."""
        return self.X_od + self.l_fd * math.cos(self.kappa1)

    @property
    def x_mr(self) -> float:
        """Longitudinal distance middle to rear wheels on flat ground (Table A1)."""
        return self.l_bm * math.cos(self.kappa3) + self.l_br * math.cos(self.kappa4)

    @property
    def wheel_positions(self) -> np.ndarray:
        """Flat-ground wheel centres ``(6, 3)`` in the internal (paper) body frame (conventions §2)."""
        z = -self.R_w
        return np.array(
            [
                [self.x_fm, -self.Y_of, z],
                [self.x_fm, self.Y_of, z],
                [0.0, -self.Y_om, z],
                [0.0, self.Y_om, z],
                [-self.x_mr, -self.Y_or, z],
                [-self.x_mr, self.Y_or, z],
            ]
        )

    @property
    def user_wheel_positions(self) -> np.ndarray:
        """Flat-ground wheel centres ``(6, 3)`` in the user's frame (conventions §9)."""
        p = self.wheel_positions
        if not self.reversed:
            return p
        return p[REVERSED_WHEELS] * np.array([-1.0, -1.0, 1.0])

    @property
    def steerable_mask(self) -> np.ndarray:
        """Boolean ``(6,)`` of steerable wheels, internal order."""
        return np.array(self.steerable, dtype=bool)

    # ------------------------------------------------------------------ validation
    def validate(self) -> RoverGeometry:
        """Check physical sanity and the flat-ground identities (conventions §5).

        Raises ``ValueError`` naming the offending parameter; returns ``self`` so it can be chained.
        """
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("steerable", "reversed", "name"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{f.name}: must be a finite number, got {v!r}")
        for n, (lo, hi, unit) in BOUNDS.items():
            v = getattr(self, n)
            if not lo <= v <= hi:
                raise ValueError(
                    f"{n}: {v!r} {unit} is outside the plausible range [{lo:.6g}, {hi:.6g}] {unit}"
                )
        rim = self.R_w * self.theta_dot_max
        if rim > MAX_RIM_SPEED:
            raise ValueError(
                f"theta_dot_max: {self.theta_dot_max!r} rad/s on {self.R_w!r} m wheels is a rim speed of "
                f"{rim:.3g} m/s, beyond the plausible {MAX_RIM_SPEED} m/s"
            )
        if len(self.steerable) != 6 or not all(isinstance(s, bool) for s in self.steerable):
            raise ValueError(f"steerable: must be six booleans, got {self.steerable!r}")
        if self.steerable[Wheel.LM] or self.steerable[Wheel.RM]:
            raise ValueError("steerable: middle wheels do not steer in this model (psi3 = psi4 = 0)")
        if not isinstance(self.reversed, bool):
            raise ValueError(f"reversed: must be a boolean, got {self.reversed!r}")

        c, s = math.cos, math.sin
        checks = (
            ("X_od", self.X_od - (self.l_db * c(self.kappa2) - self.l_bm * c(self.kappa3)),
             "X_od = l_db cos kappa2 - l_bm cos kappa3 (middle wheels at x = 0)"),
            ("Z_od", self.Z_od + self.l_fd * s(self.kappa1) + self.R_w,
             "Z_od + l_fd sin kappa1 = -R_w (front wheel on the ground)"),
            ("kappa3", self.Z_od + self.l_db * s(self.kappa2) + self.l_bm * s(self.kappa3) + self.R_w,
             "Z_od + l_db sin kappa2 + l_bm sin kappa3 = -R_w (middle wheel on the ground)"),
            ("kappa4", self.Z_od + self.l_db * s(self.kappa2) + self.l_br * s(self.kappa4) + self.R_w,
             "Z_od + l_db sin kappa2 + l_br sin kappa4 = -R_w (rear wheel on the ground)"),
        )  # fmt: skip
        for name, err, what in checks:
            if abs(err) > _IDENTITY_TOL:
                raise ValueError(f"{name}: flat-ground identity {what} violated by {err:+.3e} m")
        if self.Z_od >= -self.R_w:
            raise ValueError(f"Z_od: the rocker pivot must lie above the wheel centres, got {self.Z_od}")
        if self.x_fm <= 0 or self.x_mr <= 0:
            raise ValueError("kappa1: front wheels must be ahead of and rear wheels behind the middle")
        return self

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_points(
        cls,
        D: tuple[float, float],
        B: tuple[float, float],
        front: tuple[float, float, float],
        middle: tuple[float, float, float],
        rear: tuple[float, float, float],
        **kw: Any,
    ) -> RoverGeometry:
        """Build from left-side flat-ground points (x, z) of D, B1 and (x, y, z) of A1, A3, A5.

        Points are in the paper body frame (x forward, y right so left is y < 0, z down, ground at 0).
        Deriving the links from points keeps the flat-ground identities exact.
        """
        (xd, zd), (xb, zb) = D, B
        (xf, yf, zf), (xm, ym, zm), (xr, yr, zr) = front, middle, rear
        if not (zf == zm == zr):
            raise ValueError("front/middle/rear: wheel centres must share one height on flat ground")
        return cls(
            l_fd=math.hypot(xf - xd, zf - zd),
            kappa1=math.atan2(zf - zd, xf - xd),
            l_db=math.hypot(xd - xb, zb - zd),
            kappa2=math.atan2(zb - zd, xd - xb),
            l_bm=math.hypot(xm - xb, zm - zb),
            kappa3=math.atan2(zm - zb, xm - xb),
            l_br=math.hypot(xb - xr, zr - zb),
            kappa4=math.atan2(zr - zb, xb - xr),
            R_w=-zf,
            Y_of=abs(yf),
            Y_om=abs(ym),
            Y_or=abs(yr),
            X_od=xd - xm,
            Z_od=zd,
            **kw,
        )

    @classmethod
    def preset(cls, name: str) -> RoverGeometry:
        """A public rover geometry: ``"curiosity"``, ``"perseverance"`` or ``"osr"``.

        Sources and uncertainties are in ``../shared/notes/rover-geometry.md`` (about +/-2-3 cm).
        """
        key = name.strip().lower()
        if key not in PRESETS:
            raise ValueError(f"preset: unknown rover {name!r}; choose one of {sorted(PRESETS)}")
        return PRESETS[key]

    def with_(self, **changes: Any) -> RoverGeometry:
        """A validated copy with some fields changed."""
        return replace(self, **changes).validate()

    # ------------------------------------------------------------------ TOML
    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["steerable"] = list(self.steerable)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "geometry") -> RoverGeometry:
        """Build and validate from a mapping; unknown, missing and ill-typed keys raise ``ValueError``."""
        names = {f.name: f for f in fields(cls)}
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ValueError(f"{source}: unknown key(s) {unknown}; known keys are {sorted(names)}")
        required = [n for n, f in names.items() if f.default is MISSING]
        missing = [n for n in required if n not in data]
        if missing:
            raise ValueError(f"{source}: missing key(s) {missing}")
        kw: dict[str, Any] = {}
        for k, v in data.items():
            if k == "steerable":
                if not isinstance(v, (list, tuple)) or len(v) != 6:
                    raise ValueError(f"{source}: steerable must be a list of six booleans")
                kw[k] = tuple(v)
            elif k == "name":
                if not isinstance(v, str):
                    raise ValueError(f"{source}: name must be a string")
                kw[k] = v
            elif k == "reversed":
                if not isinstance(v, bool):
                    raise ValueError(f"{source}: reversed must be true or false")
                kw[k] = v
            else:
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise ValueError(f"{source}: {k} must be a number, got {v!r}")
                try:
                    kw[k] = float(v)
                except OverflowError:
                    raise ValueError(
                        f"{source}: {k}: a {len(str(abs(v)))}-digit integer is beyond float range"
                    ) from None
        try:
            return cls(**kw).validate()
        except ValueError as e:
            raise ValueError(f"{source}: {e}") from None

    @classmethod
    def load(cls, path: str | Path) -> RoverGeometry:
        """Load from a TOML file (keys as the dataclass fields, SI units, optional ``[geometry]`` table;
        a ``[plant]`` table is left to ``trctl.sim.mujoco.PlantConfig.for_geometry_file``)."""
        from .config import load_config, reported

        p = Path(path)
        data = load_config(p, "geometry")
        # a [plant] table holds the physics testbed's parameters (trctl.sim.mujoco.PlantConfig), not geometry
        data = {k: v for k, v in data.items() if not (k == "plant" and isinstance(v, dict))}
        if "geometry" in data and isinstance(data["geometry"], dict) and len(data) == 1:
            data = data["geometry"]
        with reported(p, "geometry"):
            return cls.from_dict(data, source=str(p))
        raise AssertionError("unreachable")  # reported() re-raises; for type checkers

    def save(self, path: str | Path) -> None:
        """Write as TOML (full float precision, so the identities survive a round trip)."""
        import tomli_w

        Path(path).write_text(tomli_w.dumps(self.to_dict()))


def _curiosity() -> RoverGeometry:
    # Chrono's chassis-frame points shifted so O is under the middle wheels and the ground at z = 0.
    return RoverGeometry.from_points(
        D=(0.303, -0.8764),
        B=(-0.451, -0.6443),
        front=(1.184, -1.063, -0.25),
        middle=(0.0, -1.194, -0.25),
        rear=(-1.074, -1.063, -0.25),
        theta_dot_max=0.16,  # ~4 cm/s top speed; the flight value is not published
        name="curiosity",
    ).validate()


def _perseverance() -> RoverGeometry:
    return RoverGeometry(
        l_fd=1.0506515443285658,
        kappa1=0.6007813878868126,
        l_db=0.7782968972056872,
        kappa2=0.2515482499332982,
        l_bm=0.5919616448723685,
        kappa3=0.7423960090027912,
        l_br=0.7538375942469309,
        kappa4=0.5596410454101453,
        R_w=0.2625,
        Y_of=1.1452,
        Y_om=1.2672,
        Y_or=1.1452,
        X_od=0.31761507081970464,
        Z_od=-0.8564198782902124,
        theta_dot_max=0.161,
        name="perseverance",
    ).validate()


def _osr() -> RoverGeometry:
    # Stored in the paper frame (x toward the OSR's rear); reversed=True hides that from users (§9).
    return RoverGeometry(
        l_fd=0.3658217631647959,
        kappa1=0.5362022565839933,
        l_db=0.1351105900697647,
        kappa2=0.7550269124113957,
        l_bm=0.1340787732118698,
        kappa3=0.7800201749079627,
        l_br=0.199490599367489,
        kappa4=0.4923383028126372,
        R_w=0.075,
        Y_of=0.177,
        Y_om=0.253,
        Y_or=0.177,
        X_od=0.003078193453938911,
        Z_od=-0.2618891692353798,
        theta_dot_max=5.33,  # 0.4 m/s nominal; the motors' no-load 23.35 rad/s is not reachable loaded
        rate_limit=20.0,  # a 15 kg rover at 0.4 m/s over 0.13 m links: real suspension rates pass 2 rad/s
        reversed=True,
        name="osr",
    ).validate()


PRESETS: dict[str, RoverGeometry] = {
    "curiosity": _curiosity(),
    "perseverance": _perseverance(),
    "osr": _osr(),
}
