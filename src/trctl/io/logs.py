"""Log files of column tables (telemetry runs): Parquet, CSV and MCAP, chosen by extension.

A table is ``dict[str, np.ndarray]`` of equal-length 1-D float64, int64 or bool columns (the
telemetry of ``trctl.io.telemetry``, or any other). Every format round-trips it exactly — values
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
import os
from collections.abc import Callable, Collection, Iterator, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..core.config import one_line
from .files import atomic_write
from .mcap_io import JOURNAL_SUFFIX, is_trctl_mcap, journal_path, read_mcap, write_mcap
from .stream import TelemetryWriter
from .table import (
    CSV_MAGIC,
    DTYPE_NAME,
    DTYPES,
    FORMATS,
    META_KEY,
    TOPIC_KEY,
    LogError,
    Table,
    check_columns,
    check_metadata,
    format_of,
)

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


# ---------------------------------------------------------------------------------------- parquet
def _arrow_table(cols: dict[str, np.ndarray], metadata: dict[str, str], topic: str):
    import pyarrow as pa

    schema_md = {META_KEY: json.dumps(metadata).encode(), TOPIC_KEY: json.dumps(topic).encode()}
    arrays = [pa.array(_encode_arrow(name, a)) for name, a in cols.items()]
    return pa.Table.from_arrays(arrays, names=list(cols), metadata=schema_md)


def _encode_arrow(name: str, a: np.ndarray) -> np.ndarray:
    """Hook point per column (tests make it fail midway to check atomic writes)."""
    return a


def _parquet_bytes(cols: dict[str, np.ndarray], metadata: dict[str, str], topic: str, out: Any) -> None:
    import pyarrow.parquet as pq

    # Plain-encoded columns under zstd: telemetry's floats rarely repeat, so dictionary pages cost
    # time to build and come out larger (about 20 % on a controller log)
    pq.write_table(_arrow_table(cols, metadata, topic), out, compression="zstd", use_dictionary=False)


def _write_parquet(f: IO[bytes], cols: dict[str, np.ndarray], metadata: dict[str, str], topic: str) -> None:
    _parquet_bytes(cols, metadata, topic, f)


def _read_parquet(path: Path, columns: Collection[str] | None = None) -> Table:
    try:
        return _read_parquet_table(path, columns)
    except UnicodeDecodeError as e:  # pyarrow decodes names and metadata as UTF-8 lazily
        raise LogError(f"{path}: a column name or metadata is not UTF-8 text ({one_line(e)})") from None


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
        raise LogError(f"{path}: not a readable Parquet file ({one_line(e)})") from None
    md_raw = t.schema.metadata or {}
    try:
        metadata = json.loads(md_raw[META_KEY]) if META_KEY in md_raw else {}
        topic = json.loads(md_raw[TOPIC_KEY]) if TOPIC_KEY in md_raw else "telemetry"
        metadata = check_metadata(metadata)
        if not isinstance(topic, str):
            raise ValueError("topic is not a string")
    except (ValueError, RecursionError) as e:
        raise LogError(f"{path}: bad trctl metadata ({one_line(e) or type(e).__name__})") from None
    names = t.column_names
    if len(set(names)) != len(names):
        raise LogError(f"{path}: duplicate column names")
    cols: dict[str, np.ndarray] = {}
    for name, col in zip(names, t.columns, strict=True):
        ty = col.type
        if pa.types.is_boolean(ty):
            target, dt = pa.bool_(), DTYPES["bool"]
        elif pa.types.is_integer(ty):
            target, dt = pa.int64(), DTYPES["int64"]
        elif pa.types.is_floating(ty):
            target, dt = pa.float64(), DTYPES["float64"]
        else:
            raise LogError(f"{path}: column {name} has type {ty}, not a float, integer or boolean")
        if col.null_count and dt.kind != "f":
            raise LogError(f"{path}: column {name} has {col.null_count} null value(s)")
        try:
            col = col.cast(target)  # safe cast: a uint64 beyond int64 raises rather than wraps
        except pa.ArrowException as e:
            raise LogError(f"{path}: column {name}: {one_line(e)}") from None
        if col.null_count:
            col = col.fill_null(math.nan)
        cols[name] = np.ascontiguousarray(col.to_numpy(zero_copy_only=False), dtype=dt)
    return Table(cols, metadata, topic)


def compressed_size(columns: Mapping[str, Any]) -> int:
    """Bytes of ``columns`` encoded as zstd Parquet (no metadata): the telemetry volume, for the paper's
    Table 2 "average compressed data product size" per metre driven."""
    import pyarrow as pa

    buf = pa.BufferOutputStream()
    _parquet_bytes(check_columns(columns), {}, "telemetry", buf)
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
    head.write(f"{CSV_MAGIC}\n# topic: {json.dumps(topic)}\n# rows: {n}\n")
    head.write(f"# dtypes: {','.join(DTYPE_NAME[a.dtype] for a in cols.values())}\n")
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
        raise LogError(f"{path}: not a text CSV file ({one_line(e)})") from None
    text = text.removeprefix("\ufeff")  # a byte-order mark, as spreadsheet programs write
    first = text.split("\n", 1)[0]
    if first.endswith("\r"):  # Windows line ends: trctl's own text has no other carriage return
        text = text.replace("\r\n", "\n")
        first = first[:-1]
    try:
        with _csv_field_limit(len(text)):
            if first == CSV_MAGIC:
                return _read_trctl_csv(path, text)
            if first.startswith("# trctl-csv"):
                raise LogError(f"{path}: unsupported trctl CSV version {first[2:]!r} (this reads version 1)")
            return _read_plain_csv(path, text)
    except csv.Error as e:
        raise LogError(f"{path}: malformed CSV ({one_line(e)})") from None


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
        dtypes = [DTYPES[d] for d in head["dtypes"].split(",")] if head["dtypes"] else []
        metadata = check_metadata(json.loads(head["metadata"]))
        if not isinstance(topic, str) or n < 0:
            raise ValueError("bad topic or row count")
    except (ValueError, KeyError, RecursionError) as e:
        raise LogError(f"{path}: malformed CSV header ({one_line(e)})") from None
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
            raise LogError(f"{path}: column {name}: bad {DTYPE_NAME[dt]} value ({one_line(e)})") from None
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
            raise LogError(f"{path}: column {name}: not a number ({one_line(e)})") from None
    return Table(cols, {}, "telemetry")


# ---------------------------------------------------------------------------------------- public API
_WRITERS: dict[str, Callable[[IO[bytes], dict[str, np.ndarray], dict[str, str], str], None]] = {
    ".parquet": _write_parquet,
    ".csv": _write_csv,
    ".mcap": write_mcap,
}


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
    ext = format_of(p)
    cols = check_columns(columns)
    md = check_metadata(metadata)
    if not isinstance(topic, str) or not topic:
        raise ValueError(f"topic: must be a non-empty string, got {topic!r}")
    with atomic_write(p) as f:
        _WRITERS[ext](f, cols, md, topic)
    return p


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
    ext = format_of(p)
    if not p.is_file():
        raise LogError(f"{p}: no such file" + (" (a folder)" if p.is_dir() else ""))
    try:
        if ext == ".mcap":
            rec = p.name.endswith(JOURNAL_SUFFIX) if recover is None else recover
            t = read_mcap(p, topic, rec)
        else:
            t = _read_parquet(p, columns) if ext == ".parquet" else _read_csv(p)
    except OSError as e:
        raise LogError(f"{p}: cannot read ({one_line(e)})") from None
    except MemoryError:
        raise LogError(f"{p}: too large to read into memory") from None
    if topic is not None and topic != t.topic:
        raise LogError(f"{p}: holds topic {t.topic!r}, not {topic!r}")
    if columns is not None and ext != ".parquet":
        want = set(columns)
        t = Table({k: v for k, v in t.columns.items() if k in want}, t.metadata, t.topic, t.note)
    return t
