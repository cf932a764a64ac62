"""Terrains: elevation fields ``h(x, y)`` with analytic gradients, one description for every consumer.

- ``trctl.terrain.shapes``: the terrain classes (``Terrain``, ``Flat``, ``Plane``, ``Strip``,
  ``Profile``, ``Composite``) and primitive ``Feature`` s;
- ``trctl.terrain.catalogue``: ``make(name, geom, wheel, ...)``, the named terrains of the paper's tests;
- ``trctl.terrain.files``: ``from_dict`` / ``load`` for TOML and JSON descriptions.

World frame and signs: conventions §10.
"""

from .catalogue import TERRAIN_NAMES, make
from .files import from_dict, load
from .shapes import FEATURE_KINDS, STRIP_SHAPES, Composite, Feature, Flat, Plane, Profile, Strip, Terrain

__all__ = [
    "Terrain",
    "Feature",
    "FEATURE_KINDS",
    "Flat",
    "Plane",
    "Strip",
    "STRIP_SHAPES",
    "Profile",
    "Composite",
    "TERRAIN_NAMES",
    "make",
    "load",
    "from_dict",
]
