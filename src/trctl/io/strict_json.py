"""Strict JSON (RFC 8259) for everything trctl writes: no ``NaN`` or ``Infinity`` tokens, which strict
readers (browsers' ``JSON.parse``, ``jq``, Go, Rust's serde) reject. A non-finite number becomes
``null``; numpy scalars and arrays become plain numbers and lists."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["dumps", "jsonable"]


def jsonable(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by ``None`` and numpy values, tuples and sets turned
    into plain Python numbers and lists (mappings keep their keys, as strings)."""
    if isinstance(obj, bool | str) or obj is None:
        return obj
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set | frozenset):
        return [jsonable(v) for v in obj]
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def dumps(obj: Any, **kw: Any) -> str:
    """``json.dumps`` of ``jsonable(obj)`` with ``allow_nan=False`` (``kw`` as for ``json.dumps``)."""
    return json.dumps(jsonable(obj), allow_nan=False, **kw)
