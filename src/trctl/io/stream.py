"""Telemetry streamed so that a crash loses at most a second: ``TelemetryWriter``.

Rows go to an MCAP journal beside the destination (``trctl.io.mcap_io.journal_path``), flushed and
fsynced once a second of wall-clock time; a normal end writes the destination atomically in its own
format (``trctl.io.logs.write_table``) and removes the journal (user guide §3).
"""

from __future__ import annotations

import operator
import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..core.config import one_line
from .files import OutputError, check_destination, commit_temp, temp_path
from .mcap_io import CdrLayout, McapStream, journal_path
from .table import DTYPES, check_columns, check_metadata, format_of
from .telemetry import RECORD_BLOCK, TelemetryRecord, records_to_columns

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
        self._ext = format_of(self.path)
        self.metadata = check_metadata(metadata)
        if not isinstance(topic, str) or not topic:
            raise ValueError(f"topic: must be a non-empty string, got {topic!r}")
        if not sync_interval > 0:
            raise ValueError(f"sync_interval: must be > 0 s, got {sync_interval!r}")
        self.topic, self.sync_interval = topic, float(sync_interval)
        self._dtype_override = {k: DTYPES[v] for k, v in (dtypes or {}).items()}
        self.journal = journal_path(self.path)
        if self.journal.exists():
            raise OutputError(
                f"{self.journal}: the journal of an interrupted run is in the way (read it with "
                f"trctl info); move or delete it"
            )
        self._f: IO[bytes] | None = None  # the journal, made at the first write
        self._stream: McapStream | None = None
        self._layout: CdrLayout | None = None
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
                dts.append(DTYPES[FIELD_BY_NAME[k].dtype])
            else:
                v = np.asarray(first[k])
                kind = v.dtype.kind
                dts.append(DTYPES["bool" if kind == "b" else "int64" if kind in "iu" else "float64"])
        check_columns({k: np.zeros(0, dtype=d) for k, d in zip(names, dts, strict=True)})
        self._layout = CdrLayout.of(names, dts)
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
            self._stream = McapStream(self._f, self._layout, self.metadata, self.topic, rows=None)
            self._stream.sync()
            self._last_sync = time.monotonic()  # the journal's first sync: the interval counts from it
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
                if len(self._records) >= RECORD_BLOCK:  # few live records: a block of columns instead
                    self._flush_records()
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
                n = len(check_columns(block)[layout.names[0]])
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
            raise ValueError(f"{self.path}: a record value does not fit its column ({one_line(e)})") from None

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
        from .logs import write_table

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
