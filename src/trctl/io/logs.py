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
  file be told from a short one. A CSV file *without* these header lines (a log written elsewhere)
  is read as plain CSV: one header row of column names, true/false columns as bool, every other
  column float64 (an empty cell is NaN); a ragged or non-numeric row is an error.
- ``.mcap``: one JSON message per row on one channel (``topic``) with a JSON Schema (``jsonschema``
  encoding) naming each field's type ("boolean", "integer" or "number", one name each, as Foxglove
  requires; float fields say in ``x-nonfinite`` that non-finite values are strings),
  unit and description; ``log_time`` is the ``time`` column in ns (8 Hz from 0 without one; a
  non-finite or negative time repeats the previous log time — the exact value stays in the message).
  JSON has no NaN or infinity, so those floats are the strings ``"NaN"``, ``"Infinity"`` and
  ``"-Infinity"`` (JavaScript's names); integers beyond 2**53 lose precision in JavaScript viewers
  (not in ``read_table``). Foxglove and PlotJuggler open the file. Metadata is an MCAP
  metadata record named ``trctl``.

Writes go to a temporary file in the destination's folder, renamed over the destination only when
complete (``os.replace``), so a crash never leaves a half file. Reading a truncated or malformed file,
or a file of unknown extension, raises ``LogError`` (a ``ValueError``) with a one-line message naming
the file and the problem.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = ["FORMATS", "LogError", "Table", "compressed_size", "read_table", "write_table"]

FORMATS = (".parquet", ".csv", ".mcap")

_DTYPES = {"float64": np.dtype(np.float64), "int64": np.dtype(np.int64), "bool": np.dtype(np.bool_)}
_DTYPE_NAME = {v: k for k, v in _DTYPES.items()}
_CSV_MAGIC = "# trctl-csv 1"
_META_KEY, _TOPIC_KEY = b"trctl.metadata", b"trctl.topic"
_MCAP_META, _MCAP_FORMAT = "trctl", "trctl.format"
_NONFINITE_TEXT = {"nan": '"NaN"', "inf": '"Infinity"', "-inf": '"-Infinity"'}
_NONFINITE_IN = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}
_DEFAULT_DT_NS = 125_000_000  # 8 Hz, for tables without a time column


class LogError(ValueError):
    """A log file that cannot be read (truncated, malformed, unknown format)."""


@dataclass(frozen=True)
class Table:
    """A table read from a log: ``columns`` in file order, the file's ``metadata`` and ``topic``."""

    columns: dict[str, np.ndarray]
    metadata: dict[str, str] = field(default_factory=dict)
    topic: str = "telemetry"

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
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        if columns is None:
            t = pq.read_table(path)
        else:
            want = set(columns)
            with pq.ParquetFile(path) as pf:
                t = pf.read(columns=[n for n in pf.schema_arrow.names if n in want])
    except (pa.ArrowException, OSError) as e:
        raise LogError(f"{path}: not a readable Parquet file ({_one_line(e)})") from None
    md_raw = t.schema.metadata or {}
    try:
        metadata = json.loads(md_raw[_META_KEY]) if _META_KEY in md_raw else {}
        topic = json.loads(md_raw[_TOPIC_KEY]) if _TOPIC_KEY in md_raw else "telemetry"
        metadata = _check_metadata(metadata)
        if not isinstance(topic, str):
            raise ValueError("topic is not a string")
    except ValueError as e:
        raise LogError(f"{path}: bad trctl metadata ({_one_line(e)})") from None
    cols: dict[str, np.ndarray] = {}
    for name, col in zip(t.column_names, t.columns, strict=True):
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


def _read_csv(path: Path) -> Table:
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise LogError(f"{path}: not a text CSV file ({_one_line(e)})") from None
    lines = text.split("\n")
    if not lines or lines[0] != _CSV_MAGIC:
        return _read_plain_csv(path, text)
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
    except (ValueError, KeyError) as e:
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
def _json_type(dt: np.dtype) -> str:
    # one type name per field: Foxglove's JSON Schema reader rejects a list of types ("number" or
    # "string"), so the non-finite strings are stated in "x-nonfinite" instead
    return {"b": "boolean", "i": "integer", "f": "number"}[dt.kind]


def _mcap_schema(cols: dict[str, np.ndarray]) -> dict[str, Any]:
    from .telemetry import FIELD_BY_NAME

    props: dict[str, Any] = {}
    for name, a in cols.items():
        p: dict[str, Any] = {"type": _json_type(a.dtype)}
        spec = FIELD_BY_NAME.get(name)
        if spec is not None:
            p["description"] = spec.description + (f" [{spec.unit}]" if spec.unit else "")
        if a.dtype.kind == "f":
            p["x-nonfinite"] = "NaN, Infinity and -Infinity are the strings of those names"
        props[name] = p
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "trctl telemetry row",
        "type": "object",
        "properties": props,
        "required": list(cols),
        "x-trctl-dtypes": [_DTYPE_NAME[a.dtype] for a in cols.values()],
    }


def _json_values(name: str, a: np.ndarray) -> list[str]:
    """One column as JSON value texts (repr-precision floats; non-finite floats as strings)."""
    if a.dtype.kind == "b":
        return ["true" if v else "false" for v in a.tolist()]
    if a.dtype.kind == "i":
        return list(map(str, a.tolist()))
    return [repr(v) if math.isfinite(v) else _NONFINITE_TEXT[repr(v)] for v in a.tolist()]


def _log_times(cols: dict[str, np.ndarray], n: int) -> np.ndarray:
    if "time" not in cols or cols["time"].dtype.kind == "b":
        return np.arange(n, dtype=np.int64) * _DEFAULT_DT_NS
    t = cols["time"].astype(np.float64) * 1e9
    ok = np.isfinite(t) & (t >= 0) & (t < 2.0**63)
    idx = np.where(ok, np.arange(n), -1)
    last = np.maximum.accumulate(idx) if n else idx  # previous valid sample, -1 before the first
    tt = np.where(last >= 0, t[np.maximum(last, 0)], 0.0)
    return np.round(tt).astype(np.int64)


def _write_mcap(f: IO[bytes], cols: dict[str, np.ndarray], metadata: dict[str, str], topic: str) -> None:
    from mcap.writer import Writer

    from ..core.version import VERSION

    n = len(next(iter(cols.values()))) if cols else 0
    w = Writer(f)
    w.start(profile="", library=f"trctl {VERSION}")
    sid = w.register_schema("trctl.telemetry", "jsonschema", json.dumps(_mcap_schema(cols)).encode())
    cid = w.register_channel(topic, "json", sid)
    w.add_metadata(_MCAP_META, metadata)
    w.add_metadata(_MCAP_FORMAT, {"rows": str(n)})
    keys = [json.dumps(k) + ":" for k in cols]
    values = [_json_values(k, a) for k, a in cols.items()]
    times = _log_times(cols, n).tolist()
    # rows are assembled from per-column value texts: the same JSON as json.dumps, 3x faster
    for i, row in enumerate(zip(*values, strict=True) if values else ()):
        data = ("{" + ",".join(map(str.__add__, keys, row)) + "}").encode()
        w.add_message(cid, log_time=times[i], data=data, publish_time=times[i], sequence=i)
    w.finish()


def _decode_float(vals: list[Any]) -> np.ndarray:
    types = set(map(type, vals))
    if types <= {float, int}:
        return np.array(vals, dtype=np.float64)
    if types - {float, int, str}:
        raise ValueError(f"unexpected JSON value types {sorted(t.__name__ for t in types)}")
    return np.array([_NONFINITE_IN[v] if isinstance(v, str) else v for v in vals], dtype=np.float64)


def _read_mcap(path: Path, want_topic: str | None) -> Table:
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with path.open("rb") as fh:
            r = make_reader(fh, validate_crcs=True)
            summary = r.get_summary()
            if summary is None or summary.statistics is None:
                raise LogError(f"{path}: MCAP file has no summary (truncated?)")
            chans = summary.channels
            topics = {c.topic: c for c in chans.values()}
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
            sch = summary.schemas.get(ch.schema_id)
            if sch is None or sch.encoding != "jsonschema" or ch.message_encoding != "json":
                raise LogError(f"{path}: topic {ch.topic!r} is not JSON with a JSON Schema")
            schema = json.loads(sch.data)
            names = list(schema["properties"])
            dts = [_DTYPES[d] for d in schema["x-trctl-dtypes"]]
            if len(dts) != len(names):
                raise ValueError("schema dtypes do not match its properties")
            metadata: dict[str, str] = {}
            rows_md = None
            for m in r.iter_metadata():
                if m.name == _MCAP_META:
                    metadata = dict(m.metadata)
                elif m.name == _MCAP_FORMAT:
                    rows_md = m.metadata.get("rows")
            expected = summary.statistics.channel_message_counts.get(ch.id, 0)
            msgs = [m.data for _, _, m in r.iter_messages(topics=[ch.topic], log_time_order=False)]
            rows = json.loads(b"[" + b",".join(msgs) + b"]") if msgs else []
            if not all(isinstance(row, dict) for row in rows):
                raise ValueError("a message is not a JSON object")
    except LogError:
        raise
    except (McapError, OSError, ValueError, KeyError, TypeError, EOFError, AttributeError) as e:
        raise LogError(
            f"{path}: not a readable trctl MCAP log ({type(e).__name__}: {_one_line(e)})"
        ) from None
    except Exception as e:  # the mcap reader raises struct.error and others on damaged records
        raise LogError(f"{path}: damaged MCAP file ({type(e).__name__}: {_one_line(e)})") from None
    if len(rows) != expected or (rows_md is not None and rows_md != str(len(rows))):
        raise LogError(f"{path}: truncated MCAP, {len(rows)} of {rows_md or expected} messages")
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
    return Table(cols, metadata, ch.topic)


# ---------------------------------------------------------------------------------------- public API
_WRITERS: dict[str, Callable[[IO[bytes], dict[str, np.ndarray], dict[str, str], str], None]] = {
    ".parquet": _write_parquet,
    ".csv": _write_csv,
    ".mcap": _write_mcap,
}


def _one_line(e: BaseException) -> str:
    s = " ".join(str(e).split())
    return s[:200] + ("..." if len(s) > 200 else "")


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
    error the temporary file is removed and an existing ``path`` is left untouched. Bad columns or
    metadata raise ``ValueError`` before anything is written; an unknown extension ``LogError``.
    Returns the path written.
    """
    p = Path(path)
    ext = _format_of(p)
    cols = _check_columns(columns)
    md = _check_metadata(metadata)
    if not isinstance(topic, str) or not topic:
        raise ValueError(f"topic: must be a non-empty string, got {topic!r}")
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            _WRITERS[ext](f, cols, md, topic)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a log is an ordinary file
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return p


def read_table(
    path: str | os.PathLike[str], *, topic: str | None = None, columns: Collection[str] | None = None
) -> Table:
    """Read a table written by ``write_table`` (format by extension). ``topic`` selects the MCAP channel
    (default: the only one, else "telemetry"); for Parquet and CSV it must match the stored topic if
    given. ``columns``: return only those of these names the file holds, in file order (Parquet then
    reads no other column, which is much faster for a wide table). Raises ``LogError`` for a missing,
    truncated or malformed file or an unknown extension."""
    p = Path(path)
    ext = _format_of(p)
    if not p.is_file():
        raise LogError(f"{p}: no such file")
    try:
        if ext == ".mcap":
            t = _read_mcap(p, topic)
        else:
            t = _read_parquet(p, columns) if ext == ".parquet" else _read_csv(p)
    except OSError as e:
        raise LogError(f"{p}: cannot read ({_one_line(e)})") from None
    if topic is not None and topic != t.topic:
        raise LogError(f"{p}: holds topic {t.topic!r}, not {topic!r}")
    if columns is not None and ext != ".parquet":
        want = set(columns)
        t = Table({k: v for k, v in t.columns.items() if k in want}, t.metadata, t.topic)
    return t
