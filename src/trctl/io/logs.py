"""Log files of column tables (telemetry runs): Parquet, CSV and MCAP, chosen by extension.

A table is ``dict[str, np.ndarray]`` of equal-length 1-D float64, int64 or bool columns (the
telemetry of ``trctl.telemetry``, or any other). Every format round-trips it exactly — values
(NaN, +-inf and -0.0 included), dtypes and column order — together with a ``dict[str, str]`` of
metadata and a topic name:

- ``.parquet`` (the default choice): pyarrow, zstd; metadata and topic in the schema's key-value
  metadata (keys ``trctl.metadata``, ``trctl.topic``, JSON).
- ``.csv``: five comment lines, then the column header, then one line per row::

      # trctl-csv 1
      # topic: "telemetry"
      # rows: 2
      # dtypes: float64,int64,bool
      # metadata: {"rover": "curiosity"}
      time,step_id,f_trctl_active
      0.0,0,1
      0.125,0,0

  Floats are written at repr precision (``nan``, ``inf``, ``-inf`` as Python spells them), bools as
  0/1; the ``dtypes`` line says which columns are bools and ints. Generic readers skip the six
  header lines (``numpy.loadtxt(p, delimiter=",", skiprows=6)``). The ``rows`` line lets a truncated
  file be told from a short one. Files saved by other tools with Windows line ends (CRLF) or a UTF-8
  byte-order mark read the same. A CSV file *without* these header lines (a log written elsewhere)
  is read as plain CSV: one header row of column names, true/false columns as bool, every other
  column float64 (an empty cell is NaN); a ragged or non-numeric row is an error.
- ``.mcap``: one message per row on one channel (``topic``), zstd chunks. The messages are ROS 2
  CDR (message encoding ``cdr``) with a ``ros2msg`` schema ``trctl_msgs/msg/Row`` of ``float64``,
  ``int64`` and ``bool`` fields, one per column, each commented with its unit and description: the
  binary encoding that Foxglove and PlotJuggler both decode natively, exact for every float64
  (NaN and +-inf included, which JSON cannot carry) and about ten times faster to write than JSON
  text. ``log_time`` is the ``time`` column in ns (8 Hz from 0 without one; a non-finite or
  negative time repeats the previous log time — the exact value stays in the message). A column
  name that is not a ROS 2 field name (lower-case letters, digits, ``_``) is renamed in the schema
  (``a,b`` -> ``a_b``); the MCAP metadata record ``trctl.format`` keeps the true names and dtypes,
  and ``trctl`` holds the table's metadata. Files of earlier trctl versions (one JSON message per
  row with a JSON Schema) are still read.

Writes go to a temporary file in the destination's folder, renamed over the destination only when
complete (``trctl.io.files.atomic_write``), so a crash never leaves a half file. Reading a truncated
or malformed file, or a file of unknown extension, raises ``LogError`` (a ``ValueError``) with a
one-line message naming the file and the problem.

Long runs stream their telemetry with ``TelemetryWriter``: rows go to a *journal*, the MCAP file
``DEST.partial.mcap`` beside the destination, closed as an MCAP chunk, flushed and fsynced once a
second of wall-clock time (never per row), so a kill (SIGKILL, power loss) loses at most the last
second. MCAP is the journal because its chunks are self-contained and CRC-checked: a file cut
anywhere reads back up to its last complete chunk. On ``close()`` the destination is written
atomically (an ``.mcap`` destination *is* the finished journal, renamed) and the journal removed;
after a crash the journal stays, and ``read_table`` (``trctl info``) reads it, marking the table
``recovered``. Any other MCAP file without its summary section is an error unless
``read_table(..., recover=True)`` (``trctl info --recover``).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import operator
import os
import re
import time
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..core.config import one_line
from .files import OutputError, atomic_write, check_destination, commit_temp, temp_path
from .telemetry import TelemetryRecord, records_to_columns

__all__ = [
    "FORMATS",
    "LogError",
    "Table",
    "TelemetryWriter",
    "compressed_size",
    "is_trctl_mcap",
    "journal_path",
    "read_table",
    "write_table",
]

FORMATS = (".parquet", ".csv", ".mcap")

_DTYPES = {"float64": np.dtype(np.float64), "int64": np.dtype(np.int64), "bool": np.dtype(np.bool_)}
_DTYPE_NAME = {v: k for k, v in _DTYPES.items()}
_CSV_MAGIC = "# trctl-csv 1"
_META_KEY, _TOPIC_KEY = b"trctl.metadata", b"trctl.topic"
_MCAP_META, _MCAP_FORMAT = "trctl", "trctl.format"
_NONFINITE_IN = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}
_DEFAULT_DT_NS = 125_000_000  # 8 Hz, for tables without a time column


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
def _check_columns(columns: Mapping[str, Any]) -> dict[str, np.ndarray]:
    if not isinstance(columns, Mapping):
        raise ValueError(f"columns: expected a dict of name -> array, got {type(columns).__name__}")
    out: dict[str, np.ndarray] = {}
    n = None
    for name, v in columns.items():
        if not isinstance(name, str) or not name or any(ch in name for ch in "\r\n\0"):
            raise ValueError(f"column name {name!r}: must be a non-empty string without line breaks")
        a = np.asarray(v)
        if a.dtype not in _DTYPE_NAME:
            raise ValueError(f"column {name}: dtype {a.dtype} is not float64, int64 or bool")
        if a.ndim != 1:
            raise ValueError(f"column {name}: expected a 1-D array, got shape {a.shape}")
        if n is not None and a.shape[0] != n:
            raise ValueError(f"column {name}: {a.shape[0]} rows, the others have {n}")
        n = a.shape[0]
        out[name] = a
    return out


def _check_metadata(metadata: Mapping[str, str] | None) -> dict[str, str]:
    if metadata is not None and not isinstance(metadata, Mapping):
        raise ValueError(f"metadata: expected an object of strings, got {type(metadata).__name__}")
    md = dict(metadata or {})
    for k, v in md.items():
        if not isinstance(k, str) or not isinstance(v, str):
            raise ValueError(f"metadata: keys and values must be strings, got {k!r}: {v!r}")
    return md


def _format_of(path: Path) -> str:
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise LogError(f"{path}: unknown log format {ext or '(no extension)'!r}; use {', '.join(FORMATS)}")
    return ext


# ---------------------------------------------------------------------------------------- parquet
def _arrow_table(cols: dict[str, np.ndarray], metadata: dict[str, str], topic: str):
    import pyarrow as pa

    schema_md = {_META_KEY: json.dumps(metadata).encode(), _TOPIC_KEY: json.dumps(topic).encode()}
    arrays = [pa.array(_encode_arrow(name, a)) for name, a in cols.items()]
    return pa.Table.from_arrays(arrays, names=list(cols), metadata=schema_md)


def _encode_arrow(name: str, a: np.ndarray) -> np.ndarray:
    """Hook point per column (tests make it fail midway to check atomic writes)."""
    return a


def _parquet_bytes(cols: dict[str, np.ndarray], metadata: dict[str, str], topic: str, out: Any) -> None:
    import pyarrow.parquet as pq

    pq.write_table(_arrow_table(cols, metadata, topic), out, compression="zstd")


def _write_parquet(f: IO[bytes], cols: dict[str, np.ndarray], metadata: dict[str, str], topic: str) -> None:
    _parquet_bytes(cols, metadata, topic, f)


def _read_parquet(path: Path, columns: Collection[str] | None = None) -> Table:
    try:
        return _read_parquet_table(path, columns)
    except UnicodeDecodeError as e:  # pyarrow decodes names and metadata as UTF-8 lazily
        raise LogError(f"{path}: a column name or metadata is not UTF-8 text ({_one_line(e)})") from None


def _read_parquet_table(path: Path, columns: Collection[str] | None = None) -> Table:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        if columns is None:
            t = pq.read_table(path)
        else:
            want = set(columns)
            with pq.ParquetFile(path) as pf:
                t = pf.read(columns=[n for n in pf.schema_arrow.names if n in want])
    except (pa.ArrowException, OSError, ValueError) as e:
        raise LogError(f"{path}: not a readable Parquet file ({_one_line(e)})") from None
    md_raw = t.schema.metadata or {}
    try:
        metadata = json.loads(md_raw[_META_KEY]) if _META_KEY in md_raw else {}
        topic = json.loads(md_raw[_TOPIC_KEY]) if _TOPIC_KEY in md_raw else "telemetry"
        metadata = _check_metadata(metadata)
        if not isinstance(topic, str):
            raise ValueError("topic is not a string")
    except (ValueError, RecursionError) as e:
        raise LogError(f"{path}: bad trctl metadata ({_one_line(e) or type(e).__name__})") from None
    names = t.column_names
    if len(set(names)) != len(names):
        raise LogError(f"{path}: duplicate column names")
    cols: dict[str, np.ndarray] = {}
    for name, col in zip(names, t.columns, strict=True):
        ty = col.type
        if pa.types.is_boolean(ty):
            target, dt = pa.bool_(), _DTYPES["bool"]
        elif pa.types.is_integer(ty):
            target, dt = pa.int64(), _DTYPES["int64"]
        elif pa.types.is_floating(ty):
            target, dt = pa.float64(), _DTYPES["float64"]
        else:
            raise LogError(f"{path}: column {name} has type {ty}, not a float, integer or boolean")
        if col.null_count and dt.kind != "f":
            raise LogError(f"{path}: column {name} has {col.null_count} null value(s)")
        try:
            col = col.cast(target)  # safe cast: a uint64 beyond int64 raises rather than wraps
        except pa.ArrowException as e:
            raise LogError(f"{path}: column {name}: {_one_line(e)}") from None
        if col.null_count:
            col = col.fill_null(math.nan)
        cols[name] = np.ascontiguousarray(col.to_numpy(zero_copy_only=False), dtype=dt)
    return Table(cols, metadata, topic)


def compressed_size(columns: Mapping[str, Any]) -> int:
    """Bytes of ``columns`` encoded as zstd Parquet (no metadata): the telemetry volume, for the paper's
    Table 2 "average compressed data product size" per metre driven."""
    import pyarrow as pa

    buf = pa.BufferOutputStream()
    _parquet_bytes(_check_columns(columns), {}, "telemetry", buf)
    return int(buf.getvalue().size)


# ---------------------------------------------------------------------------------------- CSV
def _csv_strings(name: str, a: np.ndarray) -> list[str]:
    """One column as text: repr-precision floats (exact round trip), 0/1 bools."""
    if a.dtype.kind == "b":
        return ["1" if v else "0" for v in a.tolist()]
    return list(map(repr, a.tolist()))


def _write_csv(f: IO[bytes], cols: dict[str, np.ndarray], metadata: dict[str, str], topic: str) -> None:
    n = len(next(iter(cols.values()))) if cols else 0
    head = io.StringIO()
    head.write(f"{_CSV_MAGIC}\n# topic: {json.dumps(topic)}\n# rows: {n}\n")
    head.write(f"# dtypes: {','.join(_DTYPE_NAME[a.dtype] for a in cols.values())}\n")
    head.write(f"# metadata: {json.dumps(metadata)}\n")
    csv.writer(head, lineterminator="\n").writerow(list(cols))
    f.write(head.getvalue().encode())
    text = [_csv_strings(k, a) for k, a in cols.items()]
    chunk = 4096  # rows per write: bounded memory for long runs
    for s in range(0, n, chunk):
        lines = map(",".join, zip(*(t[s : s + chunk] for t in text), strict=True))
        f.write(("\n".join(lines) + "\n").encode())


@contextlib.contextmanager
def _csv_field_limit(n: int) -> Iterator[None]:
    """Let the csv module read fields as long as the file (its default stops at 131,072 characters)."""
    old = csv.field_size_limit()
    csv.field_size_limit(max(old, n + 1))
    try:
        yield
    finally:
        csv.field_size_limit(old)


def _read_csv(path: Path) -> Table:
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise LogError(f"{path}: not a text CSV file ({_one_line(e)})") from None
    text = text.removeprefix("\ufeff")  # a byte-order mark, as spreadsheet programs write
    first = text.split("\n", 1)[0]
    if first.endswith("\r"):  # Windows line ends: trctl's own text has no other carriage return
        text = text.replace("\r\n", "\n")
        first = first[:-1]
    try:
        with _csv_field_limit(len(text)):
            if first == _CSV_MAGIC:
                return _read_trctl_csv(path, text)
            if first.startswith("# trctl-csv"):
                raise LogError(f"{path}: unsupported trctl CSV version {first[2:]!r} (this reads version 1)")
            return _read_plain_csv(path, text)
    except csv.Error as e:
        raise LogError(f"{path}: malformed CSV ({_one_line(e)})") from None


def _read_trctl_csv(path: Path, text: str) -> Table:
    lines = text.split("\n")
    if len(lines) < 7 or lines[-1] != "":
        raise LogError(f"{path}: truncated CSV (the file does not end with a complete line)")
    keys = ("topic", "rows", "dtypes", "metadata")
    head: dict[str, str] = {}
    for key, line in zip(keys, lines[1:5], strict=True):
        prefix = f"# {key}: "
        if not line.startswith(prefix) and line != prefix.rstrip():
            raise LogError(
                f"{path}: malformed CSV header, expected '{prefix.strip()}' line, got {line[:40]!r}"
            )
        head[key] = line[len(prefix) :]
    try:
        topic = json.loads(head["topic"])
        n = int(head["rows"])
        dtypes = [_DTYPES[d] for d in head["dtypes"].split(",")] if head["dtypes"] else []
        metadata = _check_metadata(json.loads(head["metadata"]))
        if not isinstance(topic, str) or n < 0:
            raise ValueError("bad topic or row count")
    except (ValueError, KeyError, RecursionError) as e:
        raise LogError(f"{path}: malformed CSV header ({_one_line(e)})") from None
    names = next(csv.reader([lines[5]])) if lines[5] else []
    if len(names) != len(dtypes):
        raise LogError(f"{path}: {len(names)} column names but {len(dtypes)} dtypes")
    if len(set(names)) != len(names):
        raise LogError(f"{path}: duplicate column names")
    body = lines[6:-1]
    if len(body) != n:
        raise LogError(f"{path}: truncated CSV, {len(body)} of {n} rows")
    if not names:
        if any(body):
            raise LogError(f"{path}: data rows without columns")
        return Table({}, metadata, topic)
    cells = [row.split(",") for row in body]
    for i, row in enumerate(cells):
        if len(row) != len(names):
            raise LogError(f"{path}: line {i + 7}: {len(row)} fields, expected {len(names)}")
    cols: dict[str, np.ndarray] = {}
    by_col = list(zip(*cells, strict=True)) if cells else [() for _ in names]
    for name, dt, vals in zip(names, dtypes, by_col, strict=True):
        try:
            if dt.kind == "b":
                bad = set(vals) - {"0", "1"}
                if bad:
                    raise ValueError(f"{sorted(bad)[0]!r} is not 0 or 1")
                a = np.array([v == "1" for v in vals], dtype=np.bool_)
            else:  # Python's parsers: exact for repr-precision floats, no int64 wrap-around
                a = np.fromiter(map(float if dt.kind == "f" else int, vals), dtype=dt, count=len(vals))
        except (ValueError, OverflowError) as e:
            raise LogError(f"{path}: column {name}: bad {_DTYPE_NAME[dt]} value ({_one_line(e)})") from None
        cols[name] = a
    return Table(cols, metadata, topic)


def _read_plain_csv(path: Path, text: str) -> Table:
    """A CSV file from elsewhere (a rover's own sensor log): a header row of column names, then rows;
    a column of true/false is bool, any other is float64 (an empty cell is NaN). No metadata; the
    row count cannot be checked, but a ragged or non-numeric row is an error."""
    rows = list(csv.reader(io.StringIO(text)))
    while rows and not rows[-1]:
        rows.pop()
    if not rows or not any(c.strip() for c in rows[0]):
        raise LogError(f"{path}: empty CSV file (no header row)")
    names = [c.strip() for c in rows[0]]
    if len(set(names)) != len(names) or not all(names):
        raise LogError(f"{path}: CSV header has empty or duplicate column names")
    body = rows[1:]
    for i, row in enumerate(body):
        if len(row) != len(names):
            raise LogError(f"{path}: line {i + 2}: {len(row)} fields, expected {len(names)} (truncated?)")
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(names):
        vals = [row[j].strip() for row in body]
        low = {v.lower() for v in vals}
        if vals and low <= {"true", "false"}:
            cols[name] = np.array([v.lower() == "true" for v in vals], dtype=np.bool_)
            continue
        try:
            cols[name] = np.array([float(v) if v else math.nan for v in vals], dtype=np.float64)
        except ValueError as e:
            raise LogError(f"{path}: column {name}: not a number ({_one_line(e)})") from None
    return Table(cols, {}, "telemetry")


# ---------------------------------------------------------------------------------------- MCAP
_ROS_NAME = re.compile(r"(?!.*__)(?!.*_$)[a-z][a-z0-9_]*")
_CDR_HEADER = b"\x00\x01\x00\x00"  # ROS 2 CDR, little-endian (encapsulation kind 1)
_CDR_FORMAT = "cdr-flat-1"
_ROS_TYPE = {"f": "float64", "i": "int64", "b": "bool"}
_NP_CDR = {"f": "<f8", "i": "<i8", "b": "?"}  # numpy's bool is one byte, 0 or 1: CDR's boolean
_SCHEMA_NAME = "trctl_msgs/msg/Row"
_JOURNAL_SUFFIX = ".partial.mcap"


def _ros_names(names: list[str]) -> list[str]:
    """ROS 2 field names for the columns: kept where valid, else lower-cased with other characters as
    ``_`` (and a suffix where two would collide)."""
    out: list[str] = []
    seen: set[str] = set()
    for n in names:
        r = n
        if not _ROS_NAME.fullmatch(r):
            r = re.sub(r"_+", "_", re.sub(r"[^a-z0-9_]", "_", n.lower())).strip("_")
            if not r or not r[0].isalpha():
                r = "c_" + r if r else "c"
        base, k = r, 1
        while r in seen:
            k += 1
            r = f"{base}_{k}"
        seen.add(r)
        out.append(r)
    return out


@dataclass(frozen=True)
class _CdrLayout:
    """The fixed CDR layout of one row: names, ROS 2 names, dtypes and a structured numpy dtype."""

    names: list[str]
    ros: list[str]
    dtypes: list[np.dtype]
    record: np.dtype

    @classmethod
    def of(cls, names: list[str], dtypes: list[np.dtype]) -> _CdrLayout:
        ros = _ros_names(names)
        offsets, formats, off = [], [], 0
        for dt in dtypes:
            size = 1 if dt.kind == "b" else 8
            off = -(-off // size) * size  # CDR alignment, counted after the 4-byte header
            offsets.append(4 + off)
            formats.append(_NP_CDR[dt.kind])
            off += size
        record = np.dtype(
            {"names": ["_cdr", *ros], "formats": ["V4", *formats], "offsets": [0, *offsets],
             "itemsize": 4 + off}
        )  # fmt: skip
        return cls(list(names), ros, list(dtypes), record)

    def schema_text(self) -> str:
        from .telemetry import FIELD_BY_NAME

        lines = ["# trctl column table, one message per row (trctl.io.logs)"]
        for name, ros, dt in zip(self.names, self.ros, self.dtypes, strict=True):
            line = f"{_ROS_TYPE[dt.kind]} {ros}"
            spec = FIELD_BY_NAME.get(name)
            note = (spec.description + (f" [{spec.unit}]" if spec.unit else "")) if spec else ""
            if ros != name:
                note = f"column {json.dumps(name)}" + (f": {note}" if note else "")
            lines.append(line + (f"  # {' '.join(note.split())}" if note else ""))
        return "\n".join(lines) + "\n"

    def format_record(self, rows: int | None) -> dict[str, str]:
        d = {"encoding": _CDR_FORMAT, "names": json.dumps(self.names),
             "dtypes": ",".join(_DTYPE_NAME[d] for d in self.dtypes)}  # fmt: skip
        if rows is not None:
            d["rows"] = str(rows)
        return d

    @property
    def data(self) -> np.dtype:
        """The record dtype without the encapsulation header: the fields at their CDR offsets."""
        fields = self.record.fields
        assert fields is not None
        spec: Any = {
            "names": self.ros,
            "formats": [fields[r][0] for r in self.ros],
            "offsets": [fields[r][1] for r in self.ros],
            "itemsize": self.record.itemsize,
        }
        return np.dtype(spec)

    def _with_header(self, rec: np.ndarray) -> np.ndarray:
        out = rec.view(self.record)
        out["_cdr"] = np.frombuffer(_CDR_HEADER, dtype="V4")[0]
        return out

    def encode(self, cols: Mapping[str, np.ndarray], n: int) -> np.ndarray:
        """Columns as ``n`` CDR messages: a record array whose bytes are the messages back to back."""
        rec = np.zeros(n, dtype=self.data)
        for name, ros in zip(self.names, self.ros, strict=True):
            rec[ros] = _encode_cdr(name, cols[name])
        return self._with_header(rec)

    def row_dtype(self, order: Sequence[str]) -> np.dtype:
        """The data dtype with its fields listed in ``order`` (column names, every one once): a tuple of
        values in that order assigns straight to the CDR positions."""
        fields = self.record.fields
        assert fields is not None
        ros = dict(zip(self.names, self.ros, strict=True))
        spec: Any = {
            "names": [ros[n] for n in order],
            "formats": [fields[ros[n]][0] for n in order],
            "offsets": [fields[ros[n]][1] for n in order],
            "itemsize": self.record.itemsize,
        }
        return np.dtype(spec)

    def encode_rows(self, rows: list[Any], row_dtype: np.dtype) -> np.ndarray:
        """Tuples of values in ``row_dtype``'s field order as CDR messages (one C-level conversion for
        the whole block)."""
        rec = np.zeros(len(rows), dtype=row_dtype)
        rec[:] = rows
        return self._with_header(rec)

    def columns(self, rec: np.ndarray) -> dict[str, np.ndarray]:
        """Record arrays back to contiguous columns."""
        return {name: np.ascontiguousarray(rec[ros], dtype=dt)
                for name, ros, dt in zip(self.names, self.ros, self.dtypes, strict=True)}  # fmt: skip

    def decode(self, data: bytes, path: Path) -> dict[str, np.ndarray]:
        rec = np.frombuffer(data, dtype=self.record)
        if rec.size and not (rec["_cdr"] == np.frombuffer(_CDR_HEADER, dtype="V4")[0]).all():
            raise LogError(f"{path}: a message is not little-endian ROS 2 CDR")
        for name, ros, dt in zip(self.names, self.ros, self.dtypes, strict=True):
            if dt.kind == "b" and (rec[ros].view(np.uint8) > 1).any():
                raise LogError(f"{path}: field {name}: a boolean byte other than 0 or 1")
        return self.columns(rec)


def _encode_cdr(name: str, a: np.ndarray) -> np.ndarray:
    """Hook point per column (tests make it fail midway to check atomic writes)."""
    return a


def _log_times(cols: Mapping[str, np.ndarray], n: int, start: int = 0, prev: int = 0) -> np.ndarray:
    """Message log times in ns: the ``time`` column where finite and >= 0, else the previous one
    (``prev`` before the first of this block); 8 Hz from row ``start`` without a time column."""
    if "time" not in cols or cols["time"].dtype.kind == "b":
        return (np.arange(n, dtype=np.int64) + start) * _DEFAULT_DT_NS
    t = cols["time"].astype(np.float64) * 1e9
    ok = np.isfinite(t) & (t >= 0) & (t < 2.0**63)
    idx = np.where(ok, np.arange(n), -1)
    last = np.maximum.accumulate(idx) if n else idx  # previous valid sample, -1 before the first
    tt = np.where(last >= 0, t[np.maximum(last, 0)], float(prev))
    return np.round(tt).astype(np.int64)


class _McapStream:
    """An MCAP writer of one CDR channel on an open binary file: ``add`` blocks of rows, ``sync`` (close
    the chunk, flush, fsync), ``finish`` (the summary section)."""

    def __init__(
        self, f: IO[bytes], layout: _CdrLayout, metadata: dict[str, str], topic: str, rows: int | None
    ) -> None:
        from mcap.writer import CompressionType, Writer

        from ..core.version import VERSION

        self.f, self.layout, self.n = f, layout, 0
        self._prev_time = 0
        self.w = Writer(f, compression=CompressionType.LZ4, chunk_size=4 * 1024 * 1024)
        self.w.start(profile="", library=f"trctl {VERSION}")
        sid = self.w.register_schema(_SCHEMA_NAME, "ros2msg", layout.schema_text().encode())
        self.cid = self.w.register_channel(topic, "cdr", sid)
        self.w.add_metadata(_MCAP_META, metadata)
        self.w.add_metadata(_MCAP_FORMAT, layout.format_record(rows))

    def add(self, rec: np.ndarray) -> None:
        """Append a record array (``_CdrLayout.encode``): one message per row."""
        n = len(rec)
        if n == 0:
            return
        buf = rec.tobytes()
        size = self.layout.record.itemsize
        t = (
            {"time": rec[self.layout.ros[self.layout.names.index("time")]]}
            if "time" in self.layout.names
            else {}
        )
        times = _log_times(t, n, self.n, self._prev_time).tolist()
        add, cid, seq = self.w.add_message, self.cid, self.n
        for i in range(n):
            ti = times[i]
            add(cid, log_time=ti, data=buf[i * size : (i + 1) * size], publish_time=ti, sequence=seq + i)
        self.n += n
        self._prev_time = times[-1]

    def sync(self) -> None:
        self.w.flush()
        os.fsync(self.f.fileno())

    def finish(self) -> None:
        self.w.finish()
        self.f.flush()
        os.fsync(self.f.fileno())


def _write_mcap(f: IO[bytes], cols: dict[str, np.ndarray], metadata: dict[str, str], topic: str) -> None:
    n = len(next(iter(cols.values()))) if cols else 0
    layout = _CdrLayout.of(list(cols), [a.dtype for a in cols.values()])
    m = _McapStream(f, layout, metadata, topic, rows=n)
    m.add(layout.encode(cols, n))
    m.finish()


def _decode_float(vals: list[Any]) -> np.ndarray:
    types = set(map(type, vals))
    if types <= {float, int}:
        return np.array(vals, dtype=np.float64)
    if types - {float, int, str}:
        raise ValueError(f"unexpected JSON value types {sorted(t.__name__ for t in types)}")
    return np.array([_NONFINITE_IN[v] if isinstance(v, str) else v for v in vals], dtype=np.float64)


@dataclass
class _McapContent:
    """What one pass over an MCAP file found (records up to the first damage when recovering)."""

    schemas: dict[int, Any] = field(default_factory=dict)
    channels: dict[int, Any] = field(default_factory=dict)
    messages: dict[int, list[bytes]] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    counts: dict[int, int] | None = None  # from the Statistics record (the summary)
    complete: bool = False  # the footer was read
    damage: str = ""


def _scan_mcap(path: Path, recover: bool) -> _McapContent:
    from mcap.records import Channel, Footer, Message, Metadata, Schema, Statistics
    from mcap.stream_reader import StreamReader

    c = _McapContent()
    size = path.stat().st_size
    with path.open("rb") as fh:
        reader = StreamReader(fh, validate_crcs=True, record_size_limit=max(size, 1))
        try:
            for rec in reader.records:
                if isinstance(rec, Message):
                    c.messages.setdefault(rec.channel_id, []).append(rec.data)
                elif isinstance(rec, Schema):
                    c.schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    c.channels[rec.id] = rec
                elif isinstance(rec, Metadata):
                    c.metadata.setdefault(rec.name, dict(rec.metadata))
                elif isinstance(rec, Statistics):
                    c.counts = dict(rec.channel_message_counts)
                elif isinstance(rec, Footer):
                    c.complete = True
        except Exception as e:  # the mcap reader raises struct.error, EndOfFile, CRC errors, ...
            c.damage = f"{type(e).__name__}: {_one_line(e)}" if str(e) else type(e).__name__
            if not recover:
                if not c.channels and not c.messages:
                    raise LogError(f"{path}: not a readable MCAP file ({c.damage})") from None
                raise LogError(
                    f"{path}: truncated or damaged MCAP ({c.damage}); trctl info --recover (or "
                    f"read_table(..., recover=True)) reads the complete chunks"
                ) from None
    if not recover and (not c.complete or c.counts is None):
        raise LogError(f"{path}: MCAP file has no summary (truncated?); trctl info --recover reads it")
    return c


def _read_mcap(path: Path, want_topic: str | None, recover: bool) -> Table:
    c = _scan_mcap(path, recover)
    topics = {ch.topic: ch for ch in c.channels.values()}
    fmt0 = c.metadata.get(_MCAP_FORMAT, {})
    if not topics and recover and fmt0.get("encoding") == _CDR_FORMAT and not c.complete:
        # killed before its first chunk: the columns are known from trctl.format, no row was kept
        try:
            names = [str(n) for n in json.loads(fmt0["names"])]
            dts = [_DTYPES[d] for d in fmt0["dtypes"].split(",")] if fmt0["dtypes"] else []
            empty = {k: np.zeros(0, dtype=d) for k, d in zip(names, dts, strict=True)}
            md = _check_metadata(c.metadata.get(_MCAP_META, {}))
        except (ValueError, KeyError, TypeError) as e:
            raise LogError(f"{path}: not a readable trctl MCAP log ({_one_line(e)})") from None
        return Table(empty, md, want_topic or "telemetry", "recovered 0 rows of an interrupted write")
    if not topics:
        raise LogError(f"{path}: MCAP file has no channel{' (nothing recoverable)' if recover else ''}")
    if want_topic is not None:
        if want_topic not in topics:
            raise LogError(f"{path}: no topic {want_topic!r} (topics: {', '.join(sorted(topics))})")
        ch = topics[want_topic]
    elif len(topics) == 1:
        ch = next(iter(topics.values()))
    elif "telemetry" in topics:
        ch = topics["telemetry"]
    else:
        raise LogError(f"{path}: several topics ({', '.join(sorted(topics))}); choose one")
    sch = c.schemas.get(ch.schema_id)
    msgs = c.messages.get(ch.id, [])
    if not recover and c.counts is not None and c.counts.get(ch.id, 0) != len(msgs):
        raise LogError(f"{path}: truncated MCAP, {len(msgs)} of {c.counts.get(ch.id, 0)} messages")
    fmt = c.metadata.get(_MCAP_FORMAT, {})
    metadata = c.metadata.get(_MCAP_META, {})
    try:
        if sch is not None and sch.encoding == "ros2msg" and ch.message_encoding == "cdr":
            if fmt.get("encoding") != _CDR_FORMAT:
                raise LogError(f"{path}: a ROS 2 MCAP not written by trctl (read ROS bags with trctl.io)")
            names = json.loads(fmt["names"])
            dts = [_DTYPES[d] for d in fmt["dtypes"].split(",")] if fmt["dtypes"] else []
            if not isinstance(names, list) or len(names) != len(dts) or len(set(names)) != len(names):
                raise ValueError("trctl.format names do not match its dtypes")
            layout = _CdrLayout.of([str(n) for n in names], dts)
            size = layout.record.itemsize
            bad = [len(m) for m in msgs if len(m) != size]
            if bad:
                raise LogError(f"{path}: a message of {bad[0]} bytes, the schema's row has {size}")
            cols = layout.decode(b"".join(msgs), path)
        elif sch is not None and sch.encoding == "jsonschema" and ch.message_encoding == "json":
            cols = _json_columns(path, json.loads(sch.data), msgs)
        else:
            raise LogError(f"{path}: topic {ch.topic!r} is neither trctl's CDR nor JSON with a JSON Schema")
        rows_md = fmt.get("rows")
        n = len(msgs)
        if not recover and rows_md is not None and rows_md != str(n):
            raise LogError(f"{path}: truncated MCAP, {n} of {rows_md} messages")
        metadata = _check_metadata(metadata)
    except LogError:
        raise
    except (ValueError, KeyError, TypeError, AttributeError) as e:
        raise LogError(
            f"{path}: not a readable trctl MCAP log ({type(e).__name__}: {_one_line(e)})"
        ) from None
    note = ""
    if recover and not c.complete:
        note = f"recovered {len(msgs)} rows of an interrupted write" + (f" ({c.damage})" if c.damage else "")
    return Table(cols, metadata, ch.topic, note)


def _json_columns(path: Path, schema: Any, msgs: list[bytes]) -> dict[str, np.ndarray]:
    """Columns of an MCAP written by earlier trctl versions: one JSON object per row."""
    names = list(schema["properties"])
    dts = [_DTYPES[d] for d in schema["x-trctl-dtypes"]]
    if len(dts) != len(names):
        raise ValueError("schema dtypes do not match its properties")
    rows = json.loads(b"[" + b",".join(msgs) + b"]") if msgs else []
    if not all(isinstance(row, dict) for row in rows):
        raise ValueError("a message is not a JSON object")
    cols: dict[str, np.ndarray] = {}
    for name, dt in zip(names, dts, strict=True):
        try:
            vals = [row[name] for row in rows]
            types = set(map(type, vals))
            if dt.kind == "b":
                if types - {bool}:
                    raise ValueError("expected booleans")
                a = np.array(vals, dtype=np.bool_)
            elif dt.kind == "i":
                if types - {int}:
                    raise ValueError("expected integers")
                a = np.array(vals, dtype=np.int64)
            else:
                a = _decode_float(vals)
        except (KeyError, TypeError) as e:
            raise LogError(f"{path}: a message lacks field {name} ({_one_line(e)})") from None
        except (ValueError, OverflowError) as e:
            raise LogError(f"{path}: field {name}: {_one_line(e)}") from None
        cols[name] = a.reshape(len(rows))
    return cols


# ---------------------------------------------------------------------------------------- public API
_WRITERS: dict[str, Callable[[IO[bytes], dict[str, np.ndarray], dict[str, str], str], None]] = {
    ".parquet": _write_parquet,
    ".csv": _write_csv,
    ".mcap": _write_mcap,
}


def _one_line(e: BaseException | str) -> str:
    return one_line(e)


def write_table(
    path: str | os.PathLike[str],
    columns: Mapping[str, Any],
    *,
    metadata: Mapping[str, str] | None = None,
    topic: str = "telemetry",
) -> Path:
    """Write ``columns`` (equal-length float64/int64/bool arrays) to ``path``; the extension picks the
    format (``.parquet``, ``.csv``, ``.mcap``; see the module docstring). ``metadata`` is stored as
    strings; ``topic`` names the MCAP channel (kept in the other formats too).

    Atomic: the data go to a temporary file beside ``path``, renamed over it once complete; on any
    error the temporary file is removed and an existing ``path`` is left untouched
    (``trctl.io.files.atomic_write``). Bad columns or metadata raise ``ValueError`` before anything is
    written; an unknown extension ``LogError``. Returns the path written.
    """
    p = Path(path)
    ext = _format_of(p)
    cols = _check_columns(columns)
    md = _check_metadata(metadata)
    if not isinstance(topic, str) or not topic:
        raise ValueError(f"topic: must be a non-empty string, got {topic!r}")
    with atomic_write(p) as f:
        _WRITERS[ext](f, cols, md, topic)
    return p


def is_trctl_mcap(path: str | os.PathLike[str]) -> bool:
    """True if ``path`` is an MCAP file written by trctl (``write_table`` or ``TelemetryWriter``): its
    ``trctl.format`` metadata record, written before any message, is there. A ROS 2 bag in MCAP uses
    the same ``ros2msg``/``cdr`` encodings, so this tells the two apart cheaply (the first records only)."""
    from mcap.records import Chunk, Message, Metadata
    from mcap.stream_reader import StreamReader

    p = Path(path)
    if p.suffix.lower() != ".mcap" or not p.is_file():
        return False
    try:
        with p.open("rb") as fh:
            for i, rec in enumerate(StreamReader(fh, emit_chunks=True, record_size_limit=2**26).records):
                if isinstance(rec, Metadata) and rec.name == _MCAP_FORMAT:
                    return True
                if isinstance(rec, (Chunk, Message)) or i > 16:
                    return False
    except Exception:  # a damaged file: read_table reports it
        return False
    return False


def journal_path(path: str | os.PathLike[str]) -> Path:
    """The journal ``TelemetryWriter`` streams to for the destination ``path``: ``PATH.partial.mcap``."""
    p = Path(path)
    return p.with_name(p.name + _JOURNAL_SUFFIX)


def read_table(
    path: str | os.PathLike[str],
    *,
    topic: str | None = None,
    recover: bool | None = None,
    columns: Collection[str] | None = None,
) -> Table:
    """Read a table written by ``write_table`` or ``TelemetryWriter`` (format by extension).

    ``topic`` selects the MCAP channel (default: the only one, else "telemetry"); for Parquet and CSV
    it must match the stored topic if given. ``recover`` (MCAP only): read an MCAP file without its
    summary section (an interrupted write) up to its last complete chunk; the default does so for
    journals (``*.partial.mcap``) only. A recovered table says so in ``Table.note``. ``columns``:
    return only those of these names the file holds, in file order (Parquet then reads no other
    column, which is much faster for a wide table). Raises ``LogError`` for a missing, truncated or
    malformed file or an unknown extension."""
    p = Path(path)
    ext = _format_of(p)
    if not p.is_file():
        raise LogError(f"{p}: no such file" + (" (a folder)" if p.is_dir() else ""))
    try:
        if ext == ".mcap":
            rec = p.name.endswith(_JOURNAL_SUFFIX) if recover is None else recover
            t = _read_mcap(p, topic, rec)
        else:
            t = _read_parquet(p, columns) if ext == ".parquet" else _read_csv(p)
    except OSError as e:
        raise LogError(f"{p}: cannot read ({_one_line(e)})") from None
    except MemoryError:
        raise LogError(f"{p}: too large to read into memory") from None
    if topic is not None and topic != t.topic:
        raise LogError(f"{p}: holds topic {t.topic!r}, not {topic!r}")
    if columns is not None and ext != ".parquet":
        want = set(columns)
        t = Table({k: v for k, v in t.columns.items() if k in want}, t.metadata, t.topic, t.note)
    return t


_SCALARS = (bool, int, float, np.generic)


class TelemetryWriter:
    """Stream a column table to ``path`` so that a crash loses at most ``sync_interval`` seconds.

    ``with TelemetryWriter("run.parquet", metadata=md) as w: w.write(record)`` — ``write`` takes one
    record (a mapping of column name to scalar) or a block of rows (a mapping of name to 1-D arrays);
    the columns and their dtypes are fixed by the first write (``dtypes`` overrides; telemetry fields
    take their schema dtype, other values bool, int64 or float64 by type). Rows go to the journal
    ``journal_path(path)`` (module docstring), flushed and fsynced when ``sync_interval`` seconds of
    wall-clock time (``time.monotonic``) have passed since the last sync — checked on each write, never
    a sync per row. ``close()`` (the end of the ``with`` block) writes ``path`` atomically in its format
    and removes the journal; after an exception inside the block the journal is finished (summary
    included) and kept, ``path`` untouched. ``rows`` counts the rows written.

    Raises ``OutputError`` at construction if a journal of an interrupted run is in the way (it is
    data: read it with ``trctl info``, then move or delete it) or the destination is unusable.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        metadata: Mapping[str, str] | None = None,
        topic: str = "telemetry",
        sync_interval: float = 1.0,
        dtypes: Mapping[str, str] | None = None,
    ) -> None:
        self.path = check_destination(path)
        self._ext = _format_of(self.path)
        self.metadata = _check_metadata(metadata)
        if not isinstance(topic, str) or not topic:
            raise ValueError(f"topic: must be a non-empty string, got {topic!r}")
        if not sync_interval > 0:
            raise ValueError(f"sync_interval: must be > 0 s, got {sync_interval!r}")
        self.topic, self.sync_interval = topic, float(sync_interval)
        self._dtype_override = {k: _DTYPES[v] for k, v in (dtypes or {}).items()}
        self.journal = journal_path(self.path)
        if self.journal.exists():
            raise OutputError(
                f"{self.journal}: the journal of an interrupted run is in the way (read it with "
                f"trctl info); move or delete it"
            )
        self._f: IO[bytes] | None = None  # the journal, made at the first write
        self._stream: _McapStream | None = None
        self._layout: _CdrLayout | None = None
        self._records: list[Any] = []  # rows not yet in the journal, tuples in column order
        self._row: Callable[[Mapping[str, Any]], Any] = tuple
        self._row_dtype: np.dtype = np.dtype([])
        self._fast = False  # the first record was a TelemetryRecord: keep such records as they are
        self._blocks: list[np.ndarray] = []  # CDR record arrays not yet in the journal
        self._keep: list[np.ndarray] = []  # everything, for a non-MCAP destination
        self._last_sync = time.monotonic()
        self.rows = 0
        self.closed = False

    # -------------------------------------------------------------- writing
    def _start(self, first: Mapping[str, Any]) -> None:
        from .telemetry import FIELD_BY_NAME

        names = list(first)
        dts: list[np.dtype] = []
        for k in names:
            if k in self._dtype_override:
                dts.append(self._dtype_override[k])
            elif k in FIELD_BY_NAME:
                dts.append(_DTYPES[FIELD_BY_NAME[k].dtype])
            else:
                v = np.asarray(first[k])
                kind = v.dtype.kind
                dts.append(_DTYPES["bool" if kind == "b" else "int64" if kind in "iu" else "float64"])
        _check_columns({k: np.zeros(0, dtype=d) for k, d in zip(names, dts, strict=True)})
        self._layout = _CdrLayout.of(names, dts)
        # Records of the controller (TelemetryRecord) are kept as they are and converted a block at a
        # time by telemetry.records_to_columns, which knows their layout: no per-record look-ups.
        self._fast = isinstance(first, TelemetryRecord) and not self._dtype_override
        self._row_dtype = self._layout.row_dtype(names)
        self._row = operator.itemgetter(*names) if len(names) > 1 else (lambda d: tuple(d[k] for k in names))
        # The journal is born complete (header, schema of the columns, metadata, fsynced) under a
        # temporary name and linked into place, so a journal that exists always says what it holds.
        fd, tmp = temp_path(self.journal)
        self._f = os.fdopen(fd, "wb")
        try:
            self._stream = _McapStream(self._f, self._layout, self.metadata, self.topic, rows=None)
            self._stream.sync()
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
            os.link(tmp, self.journal)  # unlike a rename, refuses to replace a journal made meanwhile
        except FileExistsError:
            self._f.close()
            self._stream = None
            raise OutputError(f"{self.journal}: another run made this journal meanwhile") from None
        finally:
            os.unlink(tmp)

    def write(self, data: Mapping[str, Any]) -> None:
        """Append one record (name -> scalar) or a block of rows (name -> equal-length 1-D arrays)."""
        if self.closed:
            raise ValueError(f"{self.path}: write after close")
        if self._layout is None:
            self._start(data)
        layout = self._layout
        assert layout is not None
        try:
            if len(data) != len(layout.names):
                raise KeyError
            if self._fast and type(data) is TelemetryRecord:
                self._records.append(data)
            elif not layout.names or isinstance(data[layout.names[0]], _SCALARS):
                if self._fast:  # the block so far holds records: keep the order of the rows
                    self._flush_records()
                    self._fast = False
                self._records.append(self._row(data))  # a tuple in row order: cheap to keep
            else:
                self._flush_records()
                block = {
                    k: np.asarray(data[k], dtype=dt)
                    for k, dt in zip(layout.names, layout.dtypes, strict=True)
                }
                n = len(_check_columns(block)[layout.names[0]])
                self._blocks.append(layout.encode(block, n))
        except KeyError:
            missing = sorted(set(layout.names) - set(data))
            extra = sorted(set(data) - set(layout.names))
            raise ValueError(
                f"{self.path}: columns differ from the first write (missing {missing}, extra {extra})"
            ) from None
        if time.monotonic() - self._last_sync >= self.sync_interval:
            self.sync()

    def _flush_records(self) -> None:
        if not self._records or self._layout is None:
            return
        recs, self._records = self._records, []
        if not self._layout.names:
            return
        try:
            if self._fast:
                cols = records_to_columns(recs)
                self._blocks.append(self._layout.encode(cols, len(recs)))
            else:
                self._blocks.append(self._layout.encode_rows(recs, self._row_dtype))
        except (TypeError, ValueError, OverflowError) as e:
            raise ValueError(
                f"{self.path}: a record value does not fit its column ({_one_line(e)})"
            ) from None

    def sync(self) -> None:
        """Write the rows so far to the journal as one chunk, flush and fsync it."""
        self._flush_records()
        assert self._stream is not None or not self._blocks
        for b in self._blocks:
            if self._stream is not None:
                self._stream.add(b)
            self.rows += len(b)
            if self._ext != ".mcap":
                self._keep.append(b)
        self._blocks = []
        if self._stream is not None:
            self._stream.sync()
        self._last_sync = time.monotonic()

    # -------------------------------------------------------------- closing
    def columns(self) -> dict[str, np.ndarray]:
        """All rows written so far as columns (a non-MCAP destination keeps them for ``close``)."""
        self._flush_records()
        if self._layout is None:
            return {}
        parts = self._keep + self._blocks
        rec = np.concatenate(parts) if parts else np.zeros(0, dtype=self._layout.record)
        return self._layout.columns(rec)

    def close(self) -> Path:
        """Finish: ``path`` written atomically, the journal removed. Returns ``path``."""
        if self.closed:
            return self.path
        self.sync()
        if self._stream is None:  # nothing was written: an empty table
            self._start({})
        assert self._stream is not None and self._f is not None
        self._stream.finish()
        self._f.close()
        self.closed = True
        if self._ext == ".mcap":
            commit_temp(self.journal, self.path)
        else:
            write_table(self.path, self.columns(), metadata=self.metadata, topic=self.topic)
            os.unlink(self.journal)
        return self.path

    def abort(self) -> None:
        """Stop after an error: the journal is finished and kept (readable), ``path`` untouched."""
        if self.closed:
            return
        self.closed = True
        try:
            self.sync()
            if self._stream is not None:
                self._stream.finish()
        finally:
            if self._f is not None:
                self._f.close()

    def __enter__(self) -> TelemetryWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
