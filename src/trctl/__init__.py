"""trctl: terrain-adaptive wheel speed control (Curiosity's TRCTL) for six-wheel rocker-bogie rovers.

The numerical core (pure, vectorised over samples):

- ``RoverGeometry`` — the rover model (paper Table A1), presets and TOML I/O;
- ``RoverState``, ``DriveCommand`` — inputs;
- ``contact_angles`` / ``contact_angles_for_velocity`` — Sec. 2.6;
- ``wheel_rates`` / ``wheel_rates_for_velocity`` — Sec. 2.7;
- ``planar_rates`` — the double-Ackermann baseline.

Frames and signs: ``docs/conventions.md``.
"""

from .control.controller import Controller, ControllerOutput, ControllerSample
from .control.params import ControllerParams
from .control.step import DriveStep
from .core.ackermann import PlanarRates, planar_rates
from .core.contact import ContactAngles, contact_angles, contact_angles_for_velocity
from .core.geometry import WHEEL_NAMES, RoverGeometry, Wheel
from .core.rates import WheelRates, wheel_rates, wheel_rates_for_velocity
from .core.state import DriveCommand, RoverState
from .core.version import VERSION

__version__ = VERSION

__all__ = [
    "__version__",
    "ContactAngles",
    "Controller",
    "ControllerOutput",
    "ControllerParams",
    "ControllerSample",
    "DriveCommand",
    "DriveStep",
    "PlanarRates",
    "RoverGeometry",
    "RoverState",
    "WHEEL_NAMES",
    "Wheel",
    "WheelRates",
    "contact_angles",
    "contact_angles_for_velocity",
    "planar_rates",
    "wheel_rates",
    "wheel_rates_for_velocity",
]
