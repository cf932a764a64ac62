"""The column table that trctl's log files hold, and the checks every format shares.

``Table`` (columns, metadata, topic, note) and ``LogError`` are what ``trctl.io.logs`` returns and
raises; ``check_columns`` / ``check_metadata`` validate what is written; ``format_of`` maps a file name
to its format. Constants: ``FORMATS`` (the extensions), ``DTYPES`` / ``DTYPE_NAME`` (the three column
types), ``CSV_MAGIC``, ``META_KEY``, ``TOPIC_KEY``, ``MCAP_META``, ``MCAP_FORMAT`` (where each format
keeps trctl's metadata), ``NONFINITE_IN`` (CSV spellings of non-finite numbers), ``DEFAULT_DT_NS``
(the 8 Hz period, for tables without a time column).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

FORMATS = (".parquet", ".csv", ".mcap")

DTYPES = {"float64": np.dtype(np.float64), "int64": np.dtype(np.int64), "bool": np.dtype(np.bool_)}
DTYPE_NAME = {v: k for k, v in DTYPES.items()}
CSV_MAGIC = "# trctl-csv 1"
META_KEY, TOPIC_KEY = b"trctl.metadata", b"trctl.topic"
MCAP_META, MCAP_FORMAT = "trctl", "trctl.format"
NONFINITE_IN = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}
DEFAULT_DT_NS = 125_000_000  # 8 Hz, for tables without a time column


class LogError(ValueError):
    """A log file that cannot be read (truncated, malformed, unknown format)."""


@dataclass(frozen=True)
class Table:
    """A table read from a log: ``columns`` in file order, the file's ``metadata`` and ``topic``;
    ``note`` is empty, or says that the table was recovered from an interrupted write."""

    columns: dict[str, np.ndarray]
    metadata: dict[str, str] = field(default_factory=dict)
    topic: str = "telemetry"
    note: str = ""

    @property
    def n_rows(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0


# ---------------------------------------------------------------------------------------- validation
def check_columns(columns: Mapping[str, Any]) -> dict[str, np.ndarray]:
    if not isinstance(columns, Mapping):
        raise ValueError(f"columns: expected a dict of name -> array, got {type(columns).__name__}")
    out: dict[str, np.ndarray] = {}
    n = None
    for name, v in columns.items():
        if not isinstance(name, str) or not name or any(ch in name for ch in "\r\n\0"):
            raise ValueError(f"column name {name!r}: must be a non-empty string without line breaks")
        a = np.asarray(v)
        if a.dtype not in DTYPE_NAME:
            raise ValueError(f"column {name}: dtype {a.dtype} is not float64, int64 or bool")
        if a.ndim != 1:
            raise ValueError(f"column {name}: expected a 1-D array, got shape {a.shape}")
        if n is not None and a.shape[0] != n:
            raise ValueError(f"column {name}: {a.shape[0]} rows, the others have {n}")
        n = a.shape[0]
        out[name] = a
    return out


def check_metadata(metadata: Mapping[str, str] | None) -> dict[str, str]:
    if metadata is not None and not isinstance(metadata, Mapping):
        raise ValueError(f"metadata: expected an object of strings, got {type(metadata).__name__}")
    md = dict(metadata or {})
    for k, v in md.items():
        if not isinstance(k, str) or not isinstance(v, str):
            raise ValueError(f"metadata: keys and values must be strings, got {k!r}: {v!r}")
    return md


def format_of(path: Path) -> str:
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise LogError(f"{path}: unknown log format {ext or '(no extension)'!r}; use {', '.join(FORMATS)}")
    return ext
