"""Terrain descriptions as files: ``to_dict()`` tables back into terrains, TOML/JSON loading.

A file holds either a ``[terrain]`` table or its keys at top level; ``{"make": NAME, ...}`` builds a
named terrain of ``trctl.terrain.catalogue``.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

from .catalogue import make
from .shapes import Composite, Feature, Flat, Plane, Profile, Strip, Terrain

__all__ = ["from_dict", "load"]

_CLASSES: dict[str, type[Terrain]] = {c.kind: c for c in (Flat, Plane, Strip, Profile, Composite)}


def from_dict(data: dict[str, Any], source: str = "terrain") -> Terrain:
    """Build a terrain from ``to_dict()`` output (a ``kind`` key plus that class's fields); unknown
    kinds and keys, and bad values, raise ``ValueError`` naming ``source``."""
    if not isinstance(data, dict) or "kind" not in data:
        raise ValueError(f"{source}: expected a table with a 'kind' key")
    kind = data["kind"]
    if kind not in _CLASSES:
        raise ValueError(f"{source}: unknown terrain kind {kind!r}; choose one of {sorted(_CLASSES)}")
    cls = _CLASSES[kind]
    names = {f.name for f in fields(cls)}
    kw = {k: v for k, v in data.items() if k != "kind"}
    unknown = sorted(set(kw) - names)
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {unknown} for kind {kind!r}; known: {sorted(names)}")
    try:
        if "bounds" in kw:
            kw["bounds"] = tuple(kw["bounds"])
        if kind == "composite":
            kw["base"] = from_dict(kw.get("base", {"kind": "flat"}), f"{source}.base")
            items = kw.get("items", [])
            if not isinstance(items, list):
                raise ValueError("items: expected a list of features")
            kw["items"] = tuple(_feature(f) for f in items)
        if kind == "profile" and "points" in kw:
            kw["points"] = tuple(tuple(p) for p in kw["points"])
        if kind == "plane" and "origin" in kw:
            kw["origin"] = tuple(kw["origin"])
        return cls(**kw)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{source}: {e}") from None


def _feature(d: Any) -> Feature:
    if not isinstance(d, dict):
        raise ValueError(f"feature: expected a table, got {d!r}")
    known = {f.name for f in fields(Feature)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise ValueError(f"feature: unknown key(s) {unknown}; known: {sorted(known)}")
    kw = dict(d)
    for k in ("center", "size"):
        if k in kw:
            kw[k] = tuple(kw[k])
    return Feature(**kw)


def load(path: str | Path) -> Terrain:
    """Load a terrain from TOML (``.toml``) or JSON. The file holds either a ``[terrain]`` table or
    its keys at top level; a named terrain may be given as ``{"make": "dome", ...params}`` (params as
    for ``make``, with ``geometry`` a preset name). Any fault of the file or of a value in it is a
    ``ValueError`` of one line starting with the path (``trctl.core.config``)."""
    from ..core.config import load_config, reported

    p = Path(path)
    data = load_config(p, "terrain", "toml" if p.suffix.lower() == ".toml" else "json")
    with reported(p, "terrain"):
        return _build(data, str(p))
    raise AssertionError("unreachable")  # reported() re-raises; for type checkers


def _build(data: dict[str, Any], source: str) -> Terrain:
    if isinstance(data.get("terrain"), dict) and len(data) == 1:
        data = data["terrain"]
    if "make" in data:
        from ..core.geometry import RoverGeometry

        kw = dict(data)
        name, preset = kw.pop("make"), kw.pop("geometry", "curiosity")
        if not isinstance(name, str) or not isinstance(preset, str):
            raise ValueError("make and geometry must be names (strings)")
        return make(name, geom=RoverGeometry.preset(preset), **kw)
    return from_dict(data, source=source)
