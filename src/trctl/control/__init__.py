"""The controller layer: the 8 Hz TRCTL controller, its parameters and drive sequences.

Public names used by the layers above (``trctl.analysis``, ``trctl.sim``) are re-exported here.
"""

from .controller import Controller, ControllerOutput, ControllerSample
from .params import ControllerParams
from .step import DriveStep, planar_reason, step_timeout

__all__ = [
    "Controller",
    "ControllerOutput",
    "ControllerParams",
    "ControllerSample",
    "DriveStep",
    "planar_reason",
    "step_timeout",
]
