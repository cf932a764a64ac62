"""MCAP log files: ROS 2 CDR rows Foxglove and PlotJuggler decode, streaming, recovery, journals.

The format itself is described in ``trctl.io.logs``; this module writes (``write_mcap``, the streaming
``McapStream`` over a ``CdrLayout``) and reads (``read_mcap``, also an interrupted file up to its last
complete chunk) it, tells trctl's own MCAP files from ROS 2 bags (``is_trctl_mcap``) and names the
journal a streamed write goes to (``journal_path``, ``JOURNAL_SUFFIX``).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..core.config import one_line
from .table import (
    DEFAULT_DT_NS,
    DTYPE_NAME,
    DTYPES,
    MCAP_FORMAT,
    MCAP_META,
    NONFINITE_IN,
    LogError,
    Table,
    check_metadata,
)

# ---------------------------------------------------------------------------------------- MCAP
_ROS_NAME = re.compile(r"(?!.*__)(?!.*_$)[a-z][a-z0-9_]*")
_CDR_HEADER = b"\x00\x01\x00\x00"  # ROS 2 CDR, little-endian (encapsulation kind 1)
_CDR_FORMAT = "cdr-flat-1"
_ROS_TYPE = {"f": "float64", "i": "int64", "b": "bool"}
_NP_CDR = {"f": "<f8", "i": "<i8", "b": "?"}  # numpy's bool is one byte, 0 or 1: CDR's boolean
_SCHEMA_NAME = "trctl_msgs/msg/Row"
JOURNAL_SUFFIX = ".partial.mcap"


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
class CdrLayout:
    """The fixed CDR layout of one row: names, ROS 2 names, dtypes and a structured numpy dtype."""

    names: list[str]
    ros: list[str]
    dtypes: list[np.dtype]
    record: np.dtype

    @classmethod
    def of(cls, names: list[str], dtypes: list[np.dtype]) -> CdrLayout:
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
             "dtypes": ",".join(DTYPE_NAME[d] for d in self.dtypes)}  # fmt: skip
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
        return (np.arange(n, dtype=np.int64) + start) * DEFAULT_DT_NS
    t = cols["time"].astype(np.float64) * 1e9
    ok = np.isfinite(t) & (t >= 0) & (t < 2.0**63)
    idx = np.where(ok, np.arange(n), -1)
    last = np.maximum.accumulate(idx) if n else idx  # previous valid sample, -1 before the first
    tt = np.where(last >= 0, t[np.maximum(last, 0)], float(prev))
    return np.round(tt).astype(np.int64)


class McapStream:
    """An MCAP writer of one CDR channel on an open binary file: ``add`` blocks of rows, ``sync`` (close
    the chunk, flush, fsync), ``finish`` (the summary section)."""

    def __init__(
        self, f: IO[bytes], layout: CdrLayout, metadata: dict[str, str], topic: str, rows: int | None
    ) -> None:
        from mcap.writer import CompressionType, Writer

        from ..core.version import VERSION

        self.f, self.layout, self.n = f, layout, 0
        self._prev_time = 0
        self.w = Writer(f, compression=CompressionType.LZ4, chunk_size=4 * 1024 * 1024)
        self.w.start(profile="", library=f"trctl {VERSION}")
        sid = self.w.register_schema(_SCHEMA_NAME, "ros2msg", layout.schema_text().encode())
        self.cid = self.w.register_channel(topic, "cdr", sid)
        self.w.add_metadata(MCAP_META, metadata)
        self.w.add_metadata(MCAP_FORMAT, layout.format_record(rows))

    def add(self, rec: np.ndarray) -> None:
        """Append a record array (``CdrLayout.encode``): one message per row."""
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


def write_mcap(f: IO[bytes], cols: dict[str, np.ndarray], metadata: dict[str, str], topic: str) -> None:
    n = len(next(iter(cols.values()))) if cols else 0
    layout = CdrLayout.of(list(cols), [a.dtype for a in cols.values()])
    m = McapStream(f, layout, metadata, topic, rows=n)
    m.add(layout.encode(cols, n))
    m.finish()


def _decode_float(vals: list[Any]) -> np.ndarray:
    types = set(map(type, vals))
    if types <= {float, int}:
        return np.array(vals, dtype=np.float64)
    if types - {float, int, str}:
        raise ValueError(f"unexpected JSON value types {sorted(t.__name__ for t in types)}")
    return np.array([NONFINITE_IN[v] if isinstance(v, str) else v for v in vals], dtype=np.float64)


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
            c.damage = f"{type(e).__name__}: {one_line(e)}" if str(e) else type(e).__name__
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


def read_mcap(path: Path, want_topic: str | None, recover: bool) -> Table:
    c = _scan_mcap(path, recover)
    topics = {ch.topic: ch for ch in c.channels.values()}
    fmt0 = c.metadata.get(MCAP_FORMAT, {})
    if not topics and recover and fmt0.get("encoding") == _CDR_FORMAT and not c.complete:
        # killed before its first chunk: the columns are known from trctl.format, no row was kept
        try:
            names = [str(n) for n in json.loads(fmt0["names"])]
            dts = [DTYPES[d] for d in fmt0["dtypes"].split(",")] if fmt0["dtypes"] else []
            empty = {k: np.zeros(0, dtype=d) for k, d in zip(names, dts, strict=True)}
            md = check_metadata(c.metadata.get(MCAP_META, {}))
        except (ValueError, KeyError, TypeError) as e:
            raise LogError(f"{path}: not a readable trctl MCAP log ({one_line(e)})") from None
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
    fmt = c.metadata.get(MCAP_FORMAT, {})
    metadata = c.metadata.get(MCAP_META, {})
    try:
        if sch is not None and sch.encoding == "ros2msg" and ch.message_encoding == "cdr":
            if fmt.get("encoding") != _CDR_FORMAT:
                raise LogError(f"{path}: a ROS 2 MCAP not written by trctl (read ROS bags with trctl.io)")
            names = json.loads(fmt["names"])
            dts = [DTYPES[d] for d in fmt["dtypes"].split(",")] if fmt["dtypes"] else []
            if not isinstance(names, list) or len(names) != len(dts) or len(set(names)) != len(names):
                raise ValueError("trctl.format names do not match its dtypes")
            layout = CdrLayout.of([str(n) for n in names], dts)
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
        metadata = check_metadata(metadata)
    except LogError:
        raise
    except (ValueError, KeyError, TypeError, AttributeError) as e:
        raise LogError(f"{path}: not a readable trctl MCAP log ({type(e).__name__}: {one_line(e)})") from None
    note = ""
    if recover and not c.complete:
        note = f"recovered {len(msgs)} rows of an interrupted write" + (f" ({c.damage})" if c.damage else "")
    return Table(cols, metadata, ch.topic, note)


def _json_columns(path: Path, schema: Any, msgs: list[bytes]) -> dict[str, np.ndarray]:
    """Columns of an MCAP written by earlier trctl versions: one JSON object per row."""
    names = list(schema["properties"])
    dts = [DTYPES[d] for d in schema["x-trctl-dtypes"]]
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
            raise LogError(f"{path}: a message lacks field {name} ({one_line(e)})") from None
        except (ValueError, OverflowError) as e:
            raise LogError(f"{path}: field {name}: {one_line(e)}") from None
        cols[name] = a.reshape(len(rows))
    return cols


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
                if isinstance(rec, Metadata) and rec.name == MCAP_FORMAT:
                    return True
                if isinstance(rec, (Chunk, Message)) or i > 16:
                    return False
    except Exception:  # a damaged file: read_table reports it
        return False
    return False


def journal_path(path: str | os.PathLike[str]) -> Path:
    """The journal ``TelemetryWriter`` streams to for the destination ``path``: ``PATH.partial.mcap``."""
    p = Path(path)
    return p.with_name(p.name + JOURNAL_SUFFIX)
