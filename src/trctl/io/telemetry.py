"""Telemetry schema of the 8 Hz controller: one record per control cycle (paper Sec. 4.3, Table 1).

A run is a column table ``dict[str, np.ndarray]`` whose columns are float64, int64 or bool. ``FIELDS``
lists every field in a fixed order: the paper's Table 1 first, in its order and with its names and
units, then trctl's extra fields. Per-wheel fields carry the suffixes of Table 1 in its order
(``lf, lm, lr, rf, rm, rr``); ``wheel_field`` maps trctl's wheel index (LF, RF, LM, RM, LR, RR,
conventions §2) to them, ``stack_wheels`` / ``split_wheels`` convert between six columns and one
``(N, 6)`` array in trctl's wheel order.

Units are SI except the two cm/s fields of Table 1 (conventions §1): ``f_wheel_rate_cmd_*`` and
``f_wheel_rate_ack_*``; ``rate_to_cm_s`` / ``cm_s_to_rate`` convert. Signs follow conventions §4
(suspension), §6 (command), §8 (wheel rates) and §10 (attitude).

Long runs collect their records with ``RecordColumns``, which turns every ``RECORD_BLOCK`` of them
into columns as they come (the streaming writer converts the controller's records in blocks of the
same size).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from itertools import chain
from typing import Any

import numpy as np

from ..core.geometry import WHEEL_NAMES

__all__ = [
    "ALGORITHM_ADAPTIVE",
    "ALGORITHM_PLANAR",
    "CONTROL_MODE_POS",
    "CONTROL_MODE_RATE",
    "FIELDS",
    "FIELD_BY_NAME",
    "FIELD_NAMES",
    "FieldSpec",
    "RecordLayout",
    "SUFFIXES",
    "TELEM_MODE_ROVER",
    "TELEM_MODE_WORLD",
    "TABLE1_SPEED_RATIO_RANGE",
    "RECORD_BLOCK",
    "RecordColumns",
    "TelemetryRecord",
    "clip_speed_ratio",
    "cm_s_to_m_s",
    "cm_s_to_rate",
    "empty_columns",
    "empty_record",
    "m_s_to_cm_s",
    "mean_speed_ratio",
    "rate_to_cm_s",
    "records_to_columns",
    "speed_ratio",
    "speed_ratio_samples",
    "split_wheels",
    "stack_wheels",
    "wheel_field",
    "wheel_fields",
]

#: Enumerations of Table 1.
ALGORITHM_ADAPTIVE, ALGORITHM_PLANAR = 0, 1
CONTROL_MODE_RATE, CONTROL_MODE_POS = 0, 1
TELEM_MODE_WORLD, TELEM_MODE_ROVER = 0, 1

#: Per-wheel suffixes in Table 1's order (which is *not* trctl's wheel order).
SUFFIXES: tuple[str, ...] = ("lf", "lm", "lr", "rf", "rm", "rr")

TABLE1_SPEED_RATIO_RANGE = (0.0, 1.0)

_DTYPES = {"float64": np.dtype(np.float64), "int64": np.dtype(np.int64), "bool": np.dtype(np.bool_)}


@dataclass(frozen=True)
class FieldSpec:
    """One telemetry field: ``name``, ``unit`` ("" when dimensionless or an enumeration), ``dtype``
    ("float64", "int64" or "bool"), ``description``, ``table1`` (True for the paper's Table 1 fields),
    and ``default``, the value of a record that the controller has not filled (NaN for floats, False
    for flags, a per-field choice for integers)."""

    name: str
    unit: str
    dtype: str
    description: str
    table1: bool
    default: float | int | bool | None = None

    def __post_init__(self) -> None:
        if self.dtype not in _DTYPES:
            raise ValueError(f"{self.name}: dtype must be one of {sorted(_DTYPES)}, got {self.dtype!r}")
        if self.default is None:
            d = {"float64": math.nan, "int64": 0, "bool": False}[self.dtype]
            object.__setattr__(self, "default", d)

    @property
    def value(self) -> float | int | bool:
        """``default``, never ``None`` (``__post_init__`` filled it)."""
        d = self.default
        assert d is not None
        return d

    @property
    def np_dtype(self) -> np.dtype:
        return _DTYPES[self.dtype]


def wheel_field(prefix: str, wheel_index: int) -> str:
    """The column of wheel ``wheel_index`` (trctl order LF, RF, LM, RM, LR, RR; ``trctl.Wheel``) for a
    per-wheel ``prefix`` such as ``"f_contact_angle"`` -> ``"f_contact_angle_lf"``."""
    i = int(wheel_index)
    if not 0 <= i < 6 or i != wheel_index:
        raise ValueError(f"wheel_index: expected 0..5 (LF, RF, LM, RM, LR, RR), got {wheel_index!r}")
    return f"{prefix.rstrip('_')}_{WHEEL_NAMES[i].lower()}"


def wheel_fields(prefix: str) -> tuple[str, ...]:
    """The six columns of ``prefix`` in trctl's wheel order (LF, RF, LM, RM, LR, RR)."""
    return tuple(wheel_field(prefix, i) for i in range(6))


def _per_wheel(prefix: str, unit: str, dtype: str, what: str, table1: bool) -> list[FieldSpec]:
    p = prefix.rstrip("_")
    return [FieldSpec(f"{p}_{s}", unit, dtype, f"{what}, {s.upper()}", table1) for s in SUFFIXES]


def _build_fields() -> tuple[FieldSpec, ...]:
    F = FieldSpec
    t1: list[FieldSpec] = [
        F("f_trctl_active", "", "bool", "TRCTL active", True),
        F("f_trctl_algorithm", "", "int64", "algorithm: 0 ADAPTIVE, 1 PLANAR", True, ALGORITHM_PLANAR),
        F("f_trctl_control_mode", "", "int64", "control mode: 0 RATE, 1 POS", True, CONTROL_MODE_RATE),
        F("f_trctl_telem_mode", "", "int64", "orientation telemetry mode: 0 WORLD, 1 ROVER", True),
        F(
            "f_trctl_speed_ratio",
            "",
            "float64",
            "ratio of commanded to Ackermann reference speed (Sec. 4.3), clipped to [0, 1]",
            True,
        ),
        F("f_differential_rate", "rad/s", "float64", "differential (rocker) angular velocity", True),
        F("f_bogie_l_rate", "rad/s", "float64", "left bogie angular velocity", True),
        F("f_bogie_r_rate", "rad/s", "float64", "right bogie angular velocity", True),
        F("f_wheelie_lm", "", "bool", "left middle (LM) wheelie correction active", True),
        F("f_wheelie_lr", "", "bool", "left rear (LR) wheelie correction active", True),
        F("f_wheelie_rm", "", "bool", "right middle (RM) wheelie correction active", True),
        F("f_wheelie_rr", "", "bool", "right rear (RR) wheelie correction active", True),
    ]
    for frame, what, mode in (("world", "local level frame", "WORLD"), ("rover", "rover frame", "ROVER")):
        for ax in "xyz":
            t1.append(
                F(f"f_{frame}_{ax}_rate", "rad/s", "float64", f"{what} {ax} rate (NaN unless {mode})", True)
            )
    t1 += _per_wheel("f_contact_angle", "rad", "float64", "wheel contact angle (conventions §7)", True)
    t1 += _per_wheel("f_theta_dot_cmd", "rad/s", "float64", "wheel commanded rotational speed (§8)", True)
    t1 += _per_wheel("f_wheel_rate_cmd", "cm/s", "float64", "wheel commanded linear speed", True)
    t1 += _per_wheel("f_wheel_rate_ack", "cm/s", "float64", "Ackermann wheel reference linear speed", True)
    t1 += _per_wheel("f_contact_fail", "", "bool", "wheel contact angle computation failed", True)
    t1 += _per_wheel("f_rate_fail", "", "bool", "wheel rate computation failed", True)
    ex: list[FieldSpec] = [
        F("time", "s", "float64", "sample time", False),
        F("step_id", "", "int64", "drive step index", False),
        F("step_length", "m", "float64", "commanded step length L, signed (§6; NaN with no step)", False),
        F("step_delta_heading", "rad", "float64", "commanded step heading change (§6; > 0 right)", False),
        F("step_elapsed", "s", "float64", "step clock: max(sample time, cycles x period) since start", False),
        F("theta_dot_cap", "rad/s", "float64", "wheel-rate cap in force (the step's or the rover's)", False),
        F("cmd_radius", "m", "float64", "signed turn radius (inf straight, 0 in place; §6)", False),
        F("cmd_direction", "", "int64", "commanded direction, +1 / -1 (§6)", False, 1),
        F("xdot_cmd", "m/s", "float64", "commanded body forward speed of O", False),
        F("zdot_cmd", "m/s", "float64", "commanded body vertical speed of O (z down)", False),
        F("omega_z_cmd", "rad/s", "float64", "commanded yaw rate (> 0 turns right)", False),
        F("odometry", "m", "float64", "cumulative path length of O from the commanded body speed", False),
        F("limiting_wheel", "", "int64", "wheel at the cap, 0..5 (LF,RF,LM,RM,LR,RR), -1 none", False, -1),
        F("f_fault_timeout", "", "bool", "drive-step timeout fault", False),
        F("f_input_fault", "", "bool", "invalid sensor input this cycle", False),
        F("rate_change_limited", "", "bool", "commands slowed by the max_wheel_accel bound", False),
        F("wheel_lifted_lm", "", "bool", "LM suspected lifted (bogie angle, low current; §4)", False),
        F("wheel_lifted_lr", "", "bool", "LR suspected lifted (reversed: the bogie's outer wheel)", False),
        F("wheel_lifted_rm", "", "bool", "RM suspected lifted (bogie angle, low current; §4)", False),
        F("wheel_lifted_rr", "", "bool", "RR suspected lifted (reversed: the bogie's outer wheel)", False),
        F("roll", "rad", "float64", "roll (§10; > 0 lowers the right side)", False),
        F("pitch", "rad", "float64", "pitch (§10; > 0 nose up)", False),
        F("yaw", "rad", "float64", "yaw (§10; > 0 turned right)", False),
        F("differential", "rad", "float64", "differential angle beta (§4; > 0 raises LF)", False),
        F("bogie_l", "rad", "float64", "left bogie angle rho1 (§4; > 0 raises LM)", False),
        F("bogie_r", "rad", "float64", "right bogie angle rho2 (§4; > 0 raises RM)", False),
        F("f_trctl_variant", "", "int64", "rate law: 0 TRCTL, 1 torque feedback (Sec. 7.1)", False),
        F("f_velocity_source", "", "int64", "contact-angle velocity: 0 flat ground, 1 measured", False),
        F("f_torque_feedback_fail", "", "bool", "torque feedback off this cycle: a current unusable", False),
    ]  # fmt: skip
    ex += _per_wheel("steer", "rad", "float64", "measured steering angle (§4)", False)
    ex += _per_wheel("steer_cmd", "rad", "float64", "steering target", False)
    ex += _per_wheel("current", "A", "float64", "drive motor current", False)
    ex += _per_wheel(
        "wheel_pos_cmd", "rad", "float64", "drive position target (POS mode; NaN in RATE)", False
    )
    ex += _per_wheel("f_torque_desired", "N m", "float64", "torque feedback: desired drive torque", False)
    ex += _per_wheel("f_torque_measured", "N m", "float64", "torque feedback: torque from current", False)
    ex += _per_wheel("f_torque_correction", "rad/s", "float64", "torque feedback: rate correction", False)
    ex += _per_wheel(
        "wheel_stalled", "", "bool", "drive wheel stalled (measured rate far below command)", False
    )
    return (*t1, *ex)


#: Every telemetry field, Table 1 first in the paper's order.
FIELDS: tuple[FieldSpec, ...] = _build_fields()
FIELD_BY_NAME: dict[str, FieldSpec] = {f.name: f for f in FIELDS}


def empty_record() -> dict[str, float | int | bool]:
    """A record with every field at its default (NaN floats, False flags; ``limiting_wheel`` -1,
    ``f_trctl_algorithm`` PLANAR, ``cmd_direction`` +1, other integers 0), in ``FIELDS`` order."""
    return {f.name: f.value for f in FIELDS}


FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in FIELDS)


class RecordLayout:
    """How a producer lays out the values of its records: ``slots``, each a field name (the slot holds
    that field's value) or a tuple of field names (the slot holds one sequence of their values, in
    that order); together every field of ``FIELDS`` exactly once, in the producer's own order (the
    cheapest for it to build)."""

    __slots__ = ("slots", "index")

    def __init__(self, slots: Sequence[str | tuple[str, ...]]) -> None:
        self.slots = tuple(slots)
        self.index: dict[str, tuple[int, int]] = {}  # field -> (slot, position in it; -1: the slot itself)
        names: list[str] = []
        for j, sl in enumerate(self.slots):
            if isinstance(sl, str):
                self.index[sl] = (j, -1)
                names.append(sl)
            else:
                self.index.update((n, (j, i)) for i, n in enumerate(sl))
                names.extend(sl)
        missing = sorted(set(FIELD_NAMES) - set(names))
        unknown = sorted(set(names) - set(FIELD_NAMES))
        if missing or unknown or len(set(names)) != len(names):
            raise ValueError(f"record layout: missing {missing}, unknown {unknown} or repeated fields")

    def record(self, values: Mapping[str, Any]) -> TelemetryRecord:
        """A ``TelemetryRecord`` of a mapping of ``values`` by field name (a missing one: its default)."""

        def get(n: str) -> Any:
            return values.get(n, FIELD_BY_NAME[n].value)

        return TelemetryRecord(
            tuple(get(sl) if isinstance(sl, str) else tuple(map(get, sl)) for sl in self.slots), self
        )


class TelemetryRecord(Mapping[str, Any]):
    """One control cycle's record: a read-only mapping of every field of ``FIELDS`` (iterated in
    ``FIELDS`` order) to its value, held as one tuple of slot values in ``layout`` order (a per-wheel
    group is one sequence, kept by reference: the producer never changes it afterwards). Building it
    costs one short tuple, not a 100-key dict, at 8 Hz; ``records_to_columns`` transposes such records
    directly. ``to_dict()`` gives a plain dict (e.g. for JSON)."""

    __slots__ = ("values_", "layout")

    def __init__(self, values: tuple[Any, ...], layout: RecordLayout) -> None:
        self.values_ = values
        self.layout = layout

    def __getitem__(self, name: str) -> Any:
        j, i = self.layout.index[name]
        v = self.values_[j]
        return v if i < 0 else v[i]

    def get(self, name: str, default: Any = None) -> Any:
        return self[name] if name in self.layout.index else default

    def __contains__(self, name: object) -> bool:
        return name in self.layout.index

    def __iter__(self) -> Iterator[str]:
        return iter(FIELD_NAMES)

    def __len__(self) -> int:
        return len(FIELD_NAMES)

    def to_dict(self) -> dict[str, Any]:
        """The record as a plain dict in ``FIELDS`` order."""
        return {n: self[n] for n in FIELD_NAMES}

    def __repr__(self) -> str:
        return f"TelemetryRecord({self.to_dict()!r})"


def empty_columns(n: int) -> dict[str, np.ndarray]:
    """``n`` rows of default values (see ``empty_record``), one array per field, declared dtypes."""
    return {f.name: np.full(n, f.default, dtype=f.np_dtype) for f in FIELDS}


def _column(name: str, vals: Sequence[Any], dtype: np.dtype) -> np.ndarray:
    """Convert one field's values, refusing anything that would change a value silently (a NaN flag,
    a fractional integer, a string)."""
    try:
        a = np.asarray(vals)
    except (ValueError, TypeError) as e:
        raise ValueError(f"{name}: cannot make a column of its values ({e})") from None
    if a.ndim != 1:
        raise ValueError(f"{name}: every value must be a scalar, got shape {a.shape[1:]} per record")
    k = a.dtype.kind
    if dtype.kind == "f":
        if k not in "biuf":
            raise ValueError(f"{name}: expected numbers, got {a.dtype}")
        return a.astype(np.float64)
    if k == "b" or (k in "iu" and dtype.kind == "i"):
        out = a.astype(dtype)
    elif k in "iuf":
        with np.errstate(invalid="ignore"):
            out = a.astype(dtype)
            ok = out.astype(np.float64) == a
        if not ok.all():
            bad = a[np.flatnonzero(~ok)[0]].item()
            raise ValueError(f"{name}: {bad!r} is not a valid {dtype} value")
    else:
        raise ValueError(f"{name}: expected {dtype} values, got {a.dtype}")
    return out


def records_to_columns(records: Sequence[Mapping[str, Any]], *, strict: bool = True) -> dict[str, np.ndarray]:
    """Column table of per-cycle records, in ``FIELDS`` order with the declared dtypes.

    A key missing from a record takes the field's default (records normally start from
    ``empty_record()``). An unknown key raises ``ValueError`` (a misspelt field would otherwise vanish)
    unless ``strict=False``, which appends such keys after the declared fields with their inferred
    dtype (which must come out float64, int64 or bool). A value that does not fit its dtype (NaN in a
    flag or integer, 2.5 in an integer, a string) raises ``ValueError`` naming the field.
    """
    if records and all(type(r) is TelemetryRecord for r in records):
        return _columns_of_records(records)  # type: ignore[arg-type]
    known = FIELD_BY_NAME
    extra: dict[str, None] = {}
    for r in records:
        for k in r:
            if k not in known:
                extra[k] = None
    if extra and strict:
        raise ValueError(f"unknown telemetry field(s): {', '.join(sorted(extra))}")
    out = {f.name: _column(f.name, [r.get(f.name, f.default) for r in records], f.np_dtype) for f in FIELDS}
    for k in extra:
        vals = [r.get(k, math.nan) for r in records]
        a = np.asarray(vals)
        if a.dtype.kind == "i":
            a = a.astype(np.int64)
        if a.ndim != 1 or a.dtype not in _DTYPES.values():
            raise ValueError(f"{k}: extra field must hold float, int or bool scalars, got {a.dtype}")
        out[k] = a
    return out


def _columns_of_records(records: Sequence[TelemetryRecord]) -> dict[str, np.ndarray]:
    """``records_to_columns`` of ``TelemetryRecord``s: their slot values transposed (one layout), or
    read field by field (several)."""
    lay = records[0].layout
    if any(r.layout is not lay for r in records):
        return {f.name: _column(f.name, [r[f.name] for r in records], f.np_dtype) for f in FIELDS}
    by_slot: list[Any] = list(zip(*(r.values_ for r in records), strict=True))
    for j, sl in enumerate(lay.slots):
        if not isinstance(sl, str):  # a group: transpose its sequences into one column per field
            by_slot[j] = _group_columns(by_slot[j], len(sl))
    out = {}
    for f in FIELDS:
        j, i = lay.index[f.name]
        out[f.name] = _column(f.name, by_slot[j] if i < 0 else by_slot[j][i], f.np_dtype)
    return out


#: Records held as Python objects before they become one block of columns (``RecordColumns``).
RECORD_BLOCK = 256


class RecordColumns:
    """Telemetry records collected into a column table as they come (``append``), holding at most
    ``chunk`` records as objects: every ``chunk`` records become typed columns (``records_to_columns``,
    strict) and are let go, so a long log costs column memory (about 0.8 kB a record) rather than
    thousands of small Python objects per second of driving, which the garbage collector would scan
    again and again. ``columns()`` gives the table of everything appended (``empty_columns(0)`` for
    none); the records must all carry the schema's fields only. ``on_block``, if given, receives each
    block of columns as it is made (at most ``chunk`` rows; e.g. ``trctl.io.stream.TelemetryWriter.write``,
    which takes blocks): the rows reach it in order, each once, the last block at ``columns()``."""

    __slots__ = ("_chunk", "_records", "_parts", "_n", "_on_block")

    def __init__(
        self, chunk: int = RECORD_BLOCK, on_block: Callable[[dict[str, np.ndarray]], None] | None = None
    ) -> None:
        if not chunk >= 1:
            raise ValueError(f"chunk: must be >= 1, got {chunk!r}")
        self._chunk = int(chunk)
        self._on_block = on_block
        self._records: list[Mapping[str, Any]] = []
        self._parts: list[dict[str, np.ndarray]] = []
        self._n = 0

    def append(self, record: Mapping[str, Any]) -> None:
        """Add one ``record`` (a ``TelemetryRecord`` or a mapping of field names)."""
        recs = self._records
        recs.append(record)
        self._n += 1
        if len(recs) >= self._chunk:
            self._flush()

    def __len__(self) -> int:
        return self._n

    def _flush(self) -> None:
        if self._records:
            block = records_to_columns(self._records)
            self._records = []
            self._parts.append(block)
            if self._on_block is not None:
                self._on_block(block)

    def columns(self) -> dict[str, np.ndarray]:
        """The column table of every record appended so far, in ``FIELDS`` order, declared dtypes."""
        self._flush()
        parts = self._parts
        if not parts:
            return empty_columns(0)
        if len(parts) > 1:
            self._parts = parts = [{k: np.concatenate([p[k] for p in parts]) for k in parts[0]}]
        return dict(parts[0])


def _group_columns(seqs: Sequence[Sequence[Any]], k: int) -> list[Any]:
    """The ``k`` columns of a group slot's per-record sequences ``seqs``: one sequence object in every
    record (the controller's per-step constants; a recorded sequence is never changed) converted
    once; sequences all of length ``k`` and numeric, one flat array made in a single pass (numpy
    walks a flat list of numbers far faster than nested ones) and cut into columns; anything else
    (ragged, non-numeric, beyond int64) transposed item by item, so that ``_column`` names the field
    at fault."""
    n = len(seqs)
    ids = list(map(id, seqs))
    if n and ids.count(ids[0]) == n:  # one sequence in every record (a step's constants): once
        try:
            a = np.array(seqs[0])
        except (ValueError, TypeError, OverflowError):
            a = None
        if a is not None and a.shape == (k,) and a.dtype.kind in "biuf":
            return [np.full(n, v, dtype=a.dtype) for v in a]
    try:
        same = set(map(len, seqs)) <= {k}
    except TypeError:
        same = False
    if same:
        try:
            a = np.array(list(chain.from_iterable(seqs)))
        except (ValueError, TypeError, OverflowError):
            a = None
        if a is not None and a.shape == (n * k,) and a.dtype.kind in "biuf":
            a = a.reshape(n, k)
            return [a[:, i] for i in range(k)]
    return list(zip(*seqs, strict=True))


def stack_wheels(columns: Mapping[str, np.ndarray], prefix: str) -> np.ndarray:
    """``(N, 6)`` array of the six ``prefix`` columns in trctl's wheel order (LF, RF, LM, RM, LR, RR)."""
    names = wheel_fields(prefix)
    missing = [n for n in names if n not in columns]
    if missing:
        raise KeyError(f"missing column(s): {', '.join(missing)}")
    return np.stack([np.asarray(columns[n]) for n in names], axis=-1)


def split_wheels(prefix: str, values: np.ndarray) -> dict[str, np.ndarray]:
    """The six ``prefix`` columns of an ``(N, 6)`` (or ``(6,)``) array in trctl's wheel order."""
    v = np.asarray(values)
    if v.shape[-1:] != (6,):
        raise ValueError(f"{prefix}: expected a last axis of 6 wheels, got shape {v.shape}")
    return {n: v[..., i] for i, n in enumerate(wheel_fields(prefix))}


# ---------------------------------------------------------------------------------------- units
def m_s_to_cm_s(v: np.ndarray | float) -> np.ndarray:
    """Linear speed, m/s -> cm/s (the unit of Table 1's wheel-rate fields)."""
    return np.multiply(v, 100.0)


def cm_s_to_m_s(v: np.ndarray | float) -> np.ndarray:
    """Linear speed, cm/s -> m/s."""
    return np.divide(v, 100.0)


def rate_to_cm_s(theta_dot: np.ndarray | float, R_w: float) -> np.ndarray:
    """Wheel rate (rad/s, conventions §8) -> signed linear rim speed ``R_w theta_dot`` in cm/s."""
    return np.multiply(theta_dot, 100.0 * R_w)


def cm_s_to_rate(v_cm_s: np.ndarray | float, R_w: float) -> np.ndarray:
    """Signed linear rim speed in cm/s -> wheel rate, rad/s."""
    if not R_w > 0:
        raise ValueError(f"R_w: must be > 0, got {R_w!r}")
    return np.divide(v_cm_s, 100.0 * R_w)


# ---------------------------------------------------------------------------------------- speed ratio
def speed_ratio(theta_dot_cmd: np.ndarray, theta_dot_planar: np.ndarray) -> np.ndarray:
    """TRCTL speed ratio per sample (paper Sec. 4.3), ``(N,)`` from two ``(N, 6)`` arrays.

    Per wheel ``commanded / planar``, signed: a wheel commanded against its planar direction counts
    negative, never as progress; the slowest wheel (smallest ``|commanded|``) is dropped —
    it may sit at the centre of the turning circle, where the ratio is meaningless — and the median
    of the other five is returned. A wheel whose planar speed is exactly 0 counts as the slowest, so
    a single such wheel never produces NaN. Rates (rad/s) or linear speeds (any one unit) give the
    same ratio. The ratio is not clipped: it can exceed 1 on arcs and fall below 0 when wheels are
    commanded backwards; Table 1's ``f_trctl_speed_ratio`` is ``clip_speed_ratio`` of it.

    Degenerate rows never warn: a further zero-planar wheel beyond the dropped one counts as ratio 1
    when its command is also 0, +inf otherwise; NaN in a row's inputs gives NaN for that row.
    """
    c = np.asarray(theta_dot_cmd, dtype=np.float64)
    p = np.asarray(theta_dot_planar, dtype=np.float64)
    if c.shape != p.shape or c.shape[-1:] != (6,):
        raise ValueError(f"speed_ratio: expected two (N, 6) arrays, got {c.shape} and {p.shape}")
    c2, p2 = c.reshape(-1, 6), p.reshape(-1, 6)
    zero = p2 == 0.0
    with np.errstate(all="ignore"):  # over/underflow of extreme ratios is harmless: inf or 0
        r = np.where(zero, np.where(c2 == 0.0, 1.0, np.inf), c2 / np.where(zero, 1.0, p2))
    key = np.where(zero, -1.0, np.abs(c2))  # a zero-planar wheel sorts first, so it is the one dropped
    order = np.argsort(key, axis=1, kind="stable")
    rest = np.take_along_axis(r, order[:, 1:], axis=1)
    med = np.sort(rest, axis=1)[:, 2]  # the median of five is the third smallest
    bad = (np.isnan(c2) | np.isnan(p2)).any(axis=1)
    med = np.where(bad, np.nan, med)
    return med.reshape(c.shape[:-1])


def clip_speed_ratio(ratio: np.ndarray | float) -> np.ndarray:
    """Table 1's ``f_trctl_speed_ratio``: the speed ratio clipped to [0, 1] (NaN stays NaN)."""
    return np.clip(ratio, *TABLE1_SPEED_RATIO_RANGE)


def _active_moving(columns: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Unclipped per-sample ratios and the mask of samples that count toward the mean."""
    cmd = stack_wheels(columns, "f_wheel_rate_cmd")
    ack = stack_wheels(columns, "f_wheel_rate_ack")
    r = speed_ratio(cmd, ack)
    use = np.isfinite(r) & (np.abs(np.nan_to_num(ack)) > 0).any(axis=1)
    if "f_trctl_active" in columns:
        use &= np.asarray(columns["f_trctl_active"], dtype=bool)
    return r, use


def mean_speed_ratio(
    columns: Mapping[str, np.ndarray], *, clipped: bool = False, return_count: bool = False
) -> Any:
    """Average TRCTL speed ratio of a run (paper Sec. 4.3: 0.899 over sols 1646-1822).

    Recomputed unclipped from ``f_wheel_rate_cmd_*`` / ``f_wheel_rate_ack_*`` over the samples where
    TRCTL is active (``f_trctl_active``, when present), the Ackermann reference moves (a wheel with
    non-zero reference speed: stationary samples have no ratio) and the ratio is finite. Without the
    per-wheel columns, the mean of the finite ``f_trctl_speed_ratio`` values of active samples. NaN
    when no sample counts. ``clipped=True`` averages the per-sample ratios clipped to [0, 1] like
    Table 1's field (the like-for-like comparison with the paper's 0.899). ``return_count=True``
    returns ``(mean, samples used)``.
    """
    r, _ = speed_ratio_samples(columns)
    if clipped:  # a no-op on the logged f_trctl_speed_ratio, which Table 1 already clips
        r = clip_speed_ratio(r)
    n = int(r.size)
    m = float(r.mean()) if n else math.nan
    return (m, n) if return_count else m


def speed_ratio_samples(columns: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The per-sample speed ratios that ``mean_speed_ratio`` averages, unclipped, and the mask of the
    rows they come from (same selection: TRCTL active, Ackermann reference moving, ratio finite). With
    only ``f_trctl_speed_ratio`` logged, its finite values of active samples. Raises ``KeyError``
    without either set of columns."""
    if all(n in columns for n in (*wheel_fields("f_wheel_rate_cmd"), *wheel_fields("f_wheel_rate_ack"))):
        r, use = _active_moving(columns)
    elif "f_trctl_speed_ratio" in columns:
        r = np.asarray(columns["f_trctl_speed_ratio"], dtype=np.float64)
        use = np.isfinite(r)
        if "f_trctl_active" in columns:
            use &= np.asarray(columns["f_trctl_active"], dtype=bool)
    else:
        raise KeyError("speed ratio: needs f_wheel_rate_cmd_*/f_wheel_rate_ack_* or f_trctl_speed_ratio")
    return r[use], use
