"""Drives as data for the trending tools: one telemetry file reduced to per-step values.

``load_drive`` reads one drive (``trctl.io.logs.read_table``) and ``step_values`` reduces its column
table to ``DriveData``: per drive step its kind, TRCTL share, currents, attitude, suspension, heading
error and slip, with the definitions stated in ``trctl.analysis.trend``'s module docstring;
``expand_inputs`` turns files, folders and globs into the files to read. Constants: ``KIND_FORWARD``,
``KIND_BACKWARD``, ``KIND_TIP``, ``KIND_UNKNOWN`` (step kinds), ``TABLE3_WHEELS``, ``SLIP_MIN_LENGTH_M``,
``POSITION_COLUMNS``, ``TREND_COLUMNS`` (every column the trending tools read).
"""

from __future__ import annotations

import glob
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.telemetry import SUFFIXES

__all__ = [
    "KIND_BACKWARD", "KIND_FORWARD", "KIND_TIP", "KIND_UNKNOWN", "POSITION_COLUMNS", "SLIP_MIN_LENGTH_M",
    "TABLE3_WHEELS", "TREND_COLUMNS", "DriveData", "NotADrive", "expand_inputs", "is_sensor_log",
    "load_drive", "step_values",
]  # fmt: skip

KIND_FORWARD, KIND_BACKWARD, KIND_TIP, KIND_UNKNOWN = 0, 1, 2, -1
#: Table 3's wheel order (the Table 1 suffix order).
TABLE3_WHEELS: tuple[str, ...] = tuple(s.upper() for s in SUFFIXES)
SLIP_MIN_LENGTH_M = 0.35
POSITION_COLUMNS = (("sim_x", "sim_y", "sim_z"), ("x", "y", "z"))
NOMINAL_DT = 1.0 / 8.0
#: Every column ``trend`` reads (a file's other columns are not read).
TREND_COLUMNS: tuple[str, ...] = (
    "time", "step_id", "cmd_radius", "cmd_direction", "odometry", "f_trctl_active", "f_trctl_speed_ratio",
    "roll", "pitch", "yaw", "bogie_l", "bogie_r", "differential", "step_length", "step_delta_heading",
    "f_theta_dot_cmd_lf", "f_theta_dot_cmd_rf", *(n for p in POSITION_COLUMNS for n in p),
    *(f"{p}_{s}" for p in ("current", "slip", "f_wheel_rate_cmd", "f_wheel_rate_ack") for s in SUFFIXES),
    *(f"f_wheelie_{w}" for w in ("lm", "lr", "rm", "rr")),
)  # fmt: skip


# ------------------------------------------------------------------------------------------ inputs
def expand_inputs(args: Iterable[str]) -> tuple[list[Path], list[dict[str, str]], int]:
    """Files named by ``args``: a file as given, a folder searched recursively for ``.parquet``,
    ``.csv`` and ``.mcap`` files, anything else a glob (``**`` recursive). Returns the files (sorted
    within each argument, each once), the errors (an argument matching nothing) as ``{"file",
    "error"}``, and the number of other files found in folders (sidecars, ignored)."""
    from ..io.logs import FORMATS

    out: list[Path] = []
    seen: set[Path] = set()
    errors: list[dict[str, str]] = []
    ignored = 0

    def add(p: Path) -> None:
        k = p.resolve()
        if k not in seen:
            seen.add(k)
            out.append(p)

    for a in args:
        p = Path(a)
        if p.is_dir():
            found = 0
            for q in sorted(p.rglob("*")):
                if q.is_file():
                    if q.suffix.lower() in FORMATS:
                        add(q)
                        found += 1
                    else:
                        ignored += 1
            if not found:
                errors.append({"file": a, "error": f"folder holds no {', '.join(FORMATS)} file"})
        elif p.is_file():
            add(p)
        elif glob.has_magic(a):
            hits = sorted(glob.glob(a, recursive=True))
            files = [Path(h) for h in hits if Path(h).is_file()]
            for d in (Path(h) for h in hits if Path(h).is_dir()):
                files += [q for q in sorted(d.rglob("*")) if q.is_file() and q.suffix.lower() in FORMATS]
            if not files:
                errors.append({"file": a, "error": "matches no file"})
            for q in files:
                add(q)
        else:
            errors.append({"file": a, "error": "no such file or folder"})
    return out, errors, ignored


# ------------------------------------------------------------------------------------- per drive
@dataclass
class DriveData:
    """One drive reduced to its steps. Per-step arrays have one entry per step (``S``), per-wheel ones
    a last axis of 6 in ``TABLE3_WHEELS`` order; NaN where a value is undefined or its columns are
    missing (``missing`` names them). Sample arrays (``s_*``) cover the rows of drive steps, with
    ``s_step`` the step index of each."""

    path: str
    rows: int
    file_bytes: int
    dt: float
    missing: dict[str, list[str]]
    step_id: np.ndarray
    kind: np.ndarray
    trctl: np.ndarray  # 1 TRCTL, 0 not, -1 unknown
    n: np.ndarray
    duration: np.ndarray
    distance: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    cur_mean: np.ndarray
    cur_sd: np.ndarray
    cur_max: np.ndarray
    cur_n: np.ndarray
    sums: dict[str, np.ndarray]  # "<name>" -> (S,) sum, "<name>_n" -> (S,) count (attitude/suspension)
    straight: np.ndarray
    head_mean: np.ndarray
    head_sd: np.ndarray
    yaw_change: np.ndarray
    delta_heading: np.ndarray
    step_length: np.ndarray
    tilt: np.ndarray
    slip: np.ndarray
    elevation: np.ndarray
    wheelie_step: np.ndarray  # (E,) step index of each detection (-1 outside steps)
    wheelie_duration: np.ndarray  # (E,) s
    wheelie_columns: int
    ratio: np.ndarray  # speed-ratio samples on step rows
    ratio_step: np.ndarray
    s_step: np.ndarray
    s_series: dict[str, np.ndarray]  # roll, pitch, bogie_l, bogie_r, differential (deg); x, y, elev (m)
    note: str = ""

    @property
    def steps(self) -> int:
        return int(self.step_id.size)


def _col(c: Mapping[str, np.ndarray], name: str) -> np.ndarray | None:
    if name not in c:
        return None
    try:
        return np.asarray(c[name], dtype=np.float64)
    except (TypeError, ValueError):
        return None


class _Seg:
    """Reductions over the step segments of a drive (``bincount`` on the segment index of each row)."""

    def __init__(self, step_id: np.ndarray) -> None:
        sid = np.asarray(step_id)
        n = sid.size
        brk = np.flatnonzero(sid[1:] != sid[:-1]) + 1
        starts = np.concatenate([[0], brk]).astype(np.int64) if n else np.zeros(0, np.int64)
        ends = np.concatenate([brk, [n]]).astype(np.int64) if n else np.zeros(0, np.int64)
        keep = sid[starts] >= 0 if n else np.zeros(0, bool)
        self.all_segments = starts.size
        seg_all = np.zeros(n, dtype=np.int64)
        if n:
            seg_all[brk] = 1
            seg_all = np.cumsum(seg_all)
        new = np.full(starts.size, -1, dtype=np.int64)
        new[keep] = np.arange(int(keep.sum()))
        self.seg = new[seg_all] if n else seg_all  # step index per row, -1 outside steps
        self.rows = self.seg >= 0
        self.S = int(keep.sum())
        self.starts, self.ends = starts[keep], ends[keep]
        self.step_id = sid[self.starts].astype(np.int64) if n else np.zeros(0, np.int64)
        self.n = (self.ends - self.starts).astype(np.int64)
        self._s = self.seg[self.rows]

    def sum_count(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = x[self.rows]
        f = np.isfinite(v)
        s = np.bincount(self._s, weights=np.where(f, v, 0.0), minlength=self.S)
        k = np.bincount(self._s, weights=f.astype(np.float64), minlength=self.S)
        return s, k

    def mean_sd_max(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Mean, sample SD (ddof=1, two-pass), max and count of the finite values of each step."""
        v = x[self.rows]
        f = np.isfinite(v)
        s, k = self.sum_count(x)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(k > 0, s / np.where(k > 0, k, 1.0), np.nan)
            dev = np.where(f, v - mean[self._s], 0.0)
            ss = np.bincount(self._s, weights=dev * dev, minlength=self.S)
            sd = np.where(k > 1, np.sqrt(ss / np.where(k > 1, k - 1.0, 1.0)), np.nan)
        mx = np.full(self.S, -np.inf)
        np.maximum.at(mx, self._s, np.where(f, v, -np.inf))
        mx[k == 0] = np.nan
        return mean, sd, mx, k

    def first_last(self, x: np.ndarray, *, allow_inf: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """First and last finite (or, with ``allow_inf``, non-NaN) value of each step (NaN when none)."""
        v = x[self.rows]
        f = ~np.isnan(v) if allow_inf else np.isfinite(v)
        idx = np.arange(v.size)
        lo = np.full(self.S, v.size, dtype=np.int64)
        hi = np.full(self.S, -1, dtype=np.int64)
        np.minimum.at(lo, self._s[f], idx[f])
        np.maximum.at(hi, self._s[f], idx[f])
        ok = hi >= 0
        vp = np.append(v, np.nan)
        first = np.where(ok, vp[np.where(ok, lo, v.size)], np.nan)
        last = np.where(ok, vp[np.where(ok, hi, v.size)], np.nan)
        return first, last

    def first(self, x: np.ndarray, *, allow_inf: bool = False) -> np.ndarray:
        return self.first_last(x, allow_inf=allow_inf)[0]


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _period_of(t: np.ndarray | None) -> float:
    if t is None:
        return NOMINAL_DT
    d = np.diff(t[np.isfinite(t)])
    d = d[d > 0]
    return float(np.median(d)) if d.size else NOMINAL_DT


class NotADrive(ValueError):
    """A log that is not a drive's telemetry (``trctl simulate``'s sensor log): ignored, counted."""


def is_sensor_log(path: Path) -> bool:
    """``trctl simulate`` names its sensor log ``<drive>.sensors.<ext>`` beside the telemetry."""
    return path.stem.endswith(".sensors")


def _sensor_log_of(path: Path) -> Path | None:
    q = path.with_name(f"{path.stem}.sensors{path.suffix}")
    return q if q.is_file() else None


def _steps_from_sensor_log(c: dict[str, np.ndarray], path: Path) -> str:
    """Fill ``step_length`` / ``step_delta_heading`` of a telemetry table that lacks them from the
    drive's sensor log (same ``step_id``), when ``trctl simulate`` wrote one beside it; returns a note."""
    from ..io.logs import LogError, read_table

    q = _sensor_log_of(path)
    if q is None or "step_id" not in c:
        return ""
    try:
        s = read_table(q, columns=("step_id", "step_length", "step_delta_heading")).columns
    except LogError:
        return ""
    if not all(k in s for k in ("step_id", "step_length", "step_delta_heading")):
        return ""
    sid = np.asarray(s["step_id"]).astype(np.int64)
    ok = sid >= 0
    ids, first = np.unique(sid[ok], return_index=True)
    rows = np.flatnonzero(ok)[first]
    tel = np.asarray(c["step_id"]).astype(np.int64)
    pos = np.clip(np.searchsorted(ids, tel), 0, max(ids.size - 1, 0))
    hit = (tel >= 0) & (ids.size > 0) & (ids[pos] == tel) if ids.size else np.zeros(tel.size, bool)
    for k in ("step_length", "step_delta_heading"):
        if k not in c:
            v = np.asarray(s[k], dtype=np.float64)[rows] if ids.size else np.zeros(0)
            c[k] = np.where(hit, v[pos] if ids.size else np.nan, np.nan)
    return f"step_length and step_delta_heading from {q.name}"


def load_drive(path: str | os.PathLike[str], *, table: Mapping[str, np.ndarray] | None = None) -> DriveData:
    """Read one drive file (``trctl.io.logs.read_table``) and reduce it to its steps; ``table`` gives
    the columns directly (``path`` then only names it). A telemetry file without ``step_length`` /
    ``step_delta_heading`` takes them from its ``trctl simulate`` sensor log when one lies beside it.
    Raises ``LogError`` for an unreadable file, ``NotADrive`` for a sensor log and ``ValueError`` for
    a table without a ``step_id`` column or with columns of unequal length."""
    from ..io.logs import read_table

    p = Path(path)
    if table is None:
        t = read_table(p, columns=TREND_COLUMNS)
        if t.topic == "sensors" or is_sensor_log(p):
            raise NotADrive(f"{p}: a sensor log (topic {t.topic!r}), not a drive's telemetry")
        c = dict(t.columns)
        note = _steps_from_sensor_log(c, p) if "step_delta_heading" not in c else ""
    else:
        c, note = dict(table), ""
    size = p.stat().st_size if table is None else 0
    d = step_values(c, path=str(p), file_bytes=size)
    d.note = note
    return d


def step_values(c: Mapping[str, np.ndarray], *, path: str = "", file_bytes: int = 0) -> DriveData:
    """``DriveData`` of a column table (see ``load_drive`` and the module docstring)."""
    from ..io.telemetry import speed_ratio_samples
    from .summary import wheelie_events

    if "step_id" not in c:
        raise ValueError("no step_id column: the drive steps cannot be found")
    lens = {len(np.asarray(v)) for v in c.values()}
    if len(lens) != 1:
        raise ValueError(f"columns of unequal length {sorted(lens)}")
    sid_raw = np.asarray(c["step_id"])
    try:
        sid_f = sid_raw.astype(np.float64)
    except (TypeError, ValueError):
        raise ValueError("step_id is not numeric") from None
    sid = np.where(np.isfinite(sid_f), sid_f, -1.0).astype(np.int64)
    rows = sid.size
    g = _Seg(sid)
    S = g.S
    missing: dict[str, list[str]] = {}

    def need(row: str, *names: str) -> bool:
        lack = [n for n in names if n not in c]
        if lack:
            missing.setdefault(row, []).extend(lack)
        return not lack

    nanS = np.full(S, np.nan)
    t = _col(c, "time")
    dt = _period_of(t)
    if t is None:
        need("time", "time")
        t = np.arange(rows) * NOMINAL_DT
    t0, t1 = g.first_last(t)
    duration = g.n * dt

    # kind: TIP from cmd_radius == 0, direction from cmd_direction; without them, the paper's rule on
    # the commanded rates of a left and a right wheel (same sign: that direction; opposite: TIP)
    rad = _col(c, "cmd_radius")
    dirn = _col(c, "cmd_direction")
    lft, rgt = _col(c, "f_theta_dot_cmd_lf"), _col(c, "f_theta_dot_cmd_rf")
    wheel_dir = np.zeros(S)
    wheel_tip = np.zeros(S, dtype=bool)
    if lft is not None and rgt is not None:
        ml, _ = g.sum_count(lft)
        mr, _ = g.sum_count(rgt)
        wheel_dir = np.where((ml > 0) & (mr > 0), 1.0, np.where((ml < 0) & (mr < 0), -1.0, 0.0))
        wheel_tip = ml * mr < 0
    if dirn is not None:
        direction = np.nan_to_num(g.first(np.where(dirn != 0, dirn, np.nan)))
    else:
        direction = wheel_dir
    if rad is not None:
        r0 = g.first(rad, allow_inf=True)
        tip = r0 == 0.0
        known = ~np.isnan(r0)
    else:
        tip, known = wheel_tip, wheel_tip | (wheel_dir != 0)
    if rad is None and (lft is None or rgt is None):
        need("step kind", "cmd_radius")
    if dirn is None and (lft is None or rgt is None):
        need("step kind", "cmd_direction")
    kind = np.where(tip, KIND_TIP, np.where(direction > 0, KIND_FORWARD,
                    np.where(direction < 0, KIND_BACKWARD, KIND_UNKNOWN)))  # fmt: skip
    kind = np.where(known, kind, KIND_UNKNOWN)
    kind = kind.astype(np.int64)

    act = _col(c, "f_trctl_active")
    if act is not None:
        s, k = g.sum_count(act)
        trctl = np.where(k > 0, (s > 0.5 * k).astype(np.int64), -1)
    else:
        need("TRCTL split", "f_trctl_active")
        trctl = np.full(S, -1, dtype=np.int64)

    od = _col(c, "odometry")
    if od is not None:
        # from the last value before the step (the odometry at its start) to its last value
        o_first, o_last = g.first_last(od)
        prev = np.where(g.starts > 0, od[np.maximum(g.starts - 1, 0)], np.nan)
        base = np.where(np.isfinite(prev) & (g.starts > 0), prev, o_first)
        distance = np.abs(o_last - base)
    else:
        need("odometry", "odometry")
        distance = nanS.copy()

    cur_mean = np.full((S, 6), np.nan)
    cur_sd, cur_max, cur_n = cur_mean.copy(), cur_mean.copy(), np.zeros((S, 6))
    for j, w in enumerate(TABLE3_WHEELS):
        x = _col(c, f"current_{w.lower()}")
        if x is None:
            need(f"current {w}", f"current_{w.lower()}")
            continue
        x = np.abs(x)  # a signed current (braking < 0, as motor controllers report it) counts by magnitude
        cur_mean[:, j], cur_sd[:, j], cur_max[:, j], cur_n[:, j] = g.mean_sd_max(x)

    sums: dict[str, np.ndarray] = {}
    series: dict[str, np.ndarray] = {}
    for name, absval in (("pitch", False), ("roll", True), ("bogie_l", True), ("bogie_r", True),
                         ("differential", True)):  # fmt: skip
        x = _col(c, name)
        if x is None:
            need(name, name)
            sums[name], sums[name + "_n"] = nanS.copy(), np.zeros(S)
            continue
        deg = np.degrees(x)
        series[name] = deg[g.rows]
        sums[name], sums[name + "_n"] = g.sum_count(np.abs(deg) if absval else deg)

    roll, pitch, yaw = _col(c, "roll"), _col(c, "pitch"), _col(c, "yaw")
    tilt = nanS.copy()
    if roll is not None and pitch is not None:
        ts, tk = g.sum_count(np.degrees(np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))))
        with np.errstate(invalid="ignore", divide="ignore"):
            tilt = np.where(tk > 0, ts / np.where(tk > 0, tk, 1.0), np.nan)

    straight = np.zeros(S, dtype=bool)
    if rad is not None:
        straight = np.isinf(g.first(rad, allow_inf=True)) & (kind != KIND_TIP)
    head_mean, head_sd, yaw_change = nanS.copy(), nanS.copy(), nanS.copy()
    if yaw is not None:
        y0, y1 = g.first_last(yaw)
        yaw_change = np.degrees(_wrap(y1 - y0))
        he = np.full(rows, np.nan)
        he[g.rows] = np.degrees(_wrap(yaw[g.rows] - y0[g.seg[g.rows]]))
        hm, hs, _, _ = g.mean_sd_max(he)
        head_mean, head_sd = np.where(straight, hm, np.nan), np.where(straight, hs, np.nan)
    else:
        need("heading error", "yaw")
    if rad is None:
        need("heading error", "cmd_radius")

    dh_col, len_col = _col(c, "step_delta_heading"), _col(c, "step_length")
    delta_heading = np.degrees(g.first(dh_col)) if dh_col is not None else nanS.copy()
    if dh_col is None:
        need("non-straight heading error", "step_delta_heading")
    step_length = g.first(len_col) if len_col is not None else nanS.copy()

    # slip and elevation from per-wheel slip or position columns
    slip, elevation = nanS.copy(), nanS.copy()
    pos = next((names for names in POSITION_COLUMNS if all(n in c for n in names)), None)
    arc_len = np.where(np.isfinite(step_length), np.abs(step_length), distance)
    slip_ok = (kind != KIND_TIP) & (kind != KIND_UNKNOWN) & (arc_len >= SLIP_MIN_LENGTH_M)
    slip_cols = [f"slip_{s}" for s in SUFFIXES]
    sx = sy = None
    if all(n in c for n in slip_cols):
        acc = np.zeros(S)
        for n in slip_cols:
            m, _, _, _ = g.mean_sd_max(np.asarray(c[n], dtype=np.float64))
            acc += m
        slip = np.where(slip_ok, acc / 6.0, np.nan)
    if pos is not None:
        px, py, pz = (np.asarray(c[n], dtype=np.float64) for n in pos)
        z0, z1 = g.first_last(pz)
        elevation = -(z1 - z0)
        sx, sy = px[g.rows], py[g.rows]
        series["x"], series["y"], series["elev"] = sx, sy, -pz[g.rows]
        if not all(n in c for n in slip_cols) and od is not None:
            seg = g.seg[g.rows]
            same = np.concatenate([[False], seg[1:] == seg[:-1]])
            d = np.sqrt(np.diff(sx, prepend=np.nan) ** 2 + np.diff(sy, prepend=np.nan) ** 2
                        + np.diff(pz[g.rows], prepend=np.nan) ** 2)  # fmt: skip
            d = np.where(same & np.isfinite(d), d, 0.0)
            path_len = np.bincount(g.seg[g.rows], weights=d, minlength=S)
            with np.errstate(invalid="ignore", divide="ignore"):
                slip = np.where(slip_ok & (distance > 0), 1.0 - path_len / distance, np.nan)
    else:
        need("elevation and path", "sim_x|x", "sim_y|y", "sim_z|z")
        if not all(n in c for n in slip_cols):
            need("slip", "slip_lf..slip_rr|sim_x, sim_y, sim_z|x, y, z")

    wl_step: list[np.ndarray] = []
    wl_dur: list[np.ndarray] = []
    wcols = 0
    for w in ("lm", "lr", "rm", "rr"):
        if f"f_wheelie_{w}" not in c:
            continue
        wcols += 1
        st, du = wheelie_events(np.asarray(c[f"f_wheelie_{w}"], dtype=bool), t)
        wl_step.append(g.seg[st] if st.size else np.zeros(0, np.int64))
        wl_dur.append(du)
    if not wcols:
        need("wheelie detections", "f_wheelie_lm..rr")

    try:
        r_all, use = speed_ratio_samples(c)
        ratio_step = g.seg[use]
        inside = ratio_step >= 0
        ratio, ratio_step = r_all[inside], ratio_step[inside]
    except KeyError:
        need("speed ratio", "f_wheel_rate_cmd_*/f_wheel_rate_ack_*|f_trctl_speed_ratio")
        ratio, ratio_step = np.zeros(0), np.zeros(0, np.int64)

    return DriveData(
        path=path, rows=rows, file_bytes=int(file_bytes), dt=dt, missing=missing,
        step_id=g.step_id, kind=kind, trctl=trctl, n=g.n, duration=duration, distance=distance,
        t0=t0, t1=t1, cur_mean=cur_mean, cur_sd=cur_sd, cur_max=cur_max, cur_n=cur_n, sums=sums,
        straight=straight, head_mean=head_mean, head_sd=head_sd, yaw_change=yaw_change,
        delta_heading=delta_heading, step_length=step_length, tilt=tilt, slip=slip, elevation=elevation,
        wheelie_step=np.concatenate(wl_step) if wl_step else np.zeros(0, np.int64),
        wheelie_duration=np.concatenate(wl_dur) if wl_dur else np.zeros(0),
        wheelie_columns=wcols, ratio=ratio, ratio_step=ratio_step.astype(np.int64),
        s_step=g.seg[g.rows], s_series=series,
    )  # fmt: skip
