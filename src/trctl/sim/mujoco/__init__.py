"""The MuJoCo physics testbed (conventions §10): plant parameters (``config``), terrain to ground
(``ground``), the model built with ``mujoco.MjSpec`` (``model``), the axis change (``frames``), the raw
sample layout (``raw``) and the simulated rover (``plant``).

Importing this package does not import MuJoCo; building a ``Plant`` does.
"""

from __future__ import annotations

from .config import PlantConfig
from .frames import C_MJ, from_mujoco, rotation_from_mujoco, to_mujoco
from .ground import SurfacePatch, TerrainLike, patches_from_terrain
from .model import WHEEL_KEYS, build_spec, compile_model
from .plant import Plant
from .raw import RAW, RAW_WIDTH, RawLayout, Sensors, decode_raw

__all__ = [
    "C_MJ",
    "PlantConfig",
    "Plant",
    "RAW",
    "RAW_WIDTH",
    "RawLayout",
    "Sensors",
    "SurfacePatch",
    "TerrainLike",
    "WHEEL_KEYS",
    "build_spec",
    "compile_model",
    "decode_raw",
    "from_mujoco",
    "patches_from_terrain",
    "rotation_from_mujoco",
    "to_mujoco",
]
