"""Before/after trending over many drives: the paper's flight-results analysis (Sec. 6, Tables 2-4).

A *drive* is one telemetry file (``trctl.io.logs.read_table``: Parquet, CSV, MCAP, or a plain CSV
column table carrying trctl's column names). A *drive step* is a contiguous run of rows with the same
``step_id >= 0``. ``load_drive`` reduces a drive to per-step values (``DriveData``); ``trend`` pools
the steps of two periods and builds the Table 2 / Table 4 rows, Table 3 per wheel with a Welch t-test,
the speed-ratio distribution (Fig. 14), and the arrays the figures (``trctl.analysis.trend_figures``)
draw. Every figure is computed from the columns it needs; a row whose columns are missing, an unreadable
file, a step without usable samples are counted and reported (``skipped``, ``errors``, ``periods``),
never fatal and never silently dropped.

Definitions (the paper's where it gives one; the rest are stated here and in the JSON ``notes``):

- step kind: turn in place (TIP) when the step's ``cmd_radius`` is 0, else forward / backward by the
  sign of ``cmd_direction`` (conventions §6). Without those columns, the paper's rule on the commanded
  rates of a left and a right wheel (``f_theta_dot_cmd_lf`` / ``_rf``, step means): both > 0 forward,
  both < 0 backward, opposite signs TIP. Percentages of forward / backward / TIP driving are **by
  time** (sample count times the drive's median sample period).
- TRCTL step: more than half of the step's samples have ``f_trctl_active``.
- currents (Table 3): per step and wheel, the mean and the sample SD (``ddof = 1``) of the finite
  ``|current_*|`` samples of the step (magnitudes: a current logged with the torque's sign counts as
  the load it is on the motor); "all": per step, the mean and the max over the six wheels of the
  step's per-wheel mean (steps with all six means). Before/after compared by a two-sided Welch t-test
  (``scipy.stats.ttest_ind(equal_var=False)``) on the per-step values, significant at alpha = 0.05.
  The paper does not name its test.
- attitude and suspension rows: averages over the samples of drive steps; roll, bogie and differential
  angles as absolute values (the paper's "average absolute value"; roll as |roll| too), pitch signed
  (> 0 nose up, conventions §10).
- heading error of a straight arc (``cmd_radius`` infinite): ``yaw - yaw`` at the step's first sample,
  wrapped to (-180, 180] deg, per sample; the step's mean and SD (ddof = 1); the rows are the mean over
  arcs of |mean| and of SD. A non-straight arc's heading error is ``|yaw change - step_delta_heading|``
  (needs the ``step_delta_heading`` column); the "+/-3.99 deg" row takes arcs with ``int(|delta
  heading| in deg) == 3``.
- slip of a non-TIP step at least 0.35 m long (the flight software's threshold, Sec. 6): the mean of
  the six ``slip_*`` columns (fraction) when logged, else ``1 - (path length of O from the position
  columns) / (odometry span)``; position columns are ``sim_x, sim_y, sim_z`` (``trctl simulate``'s
  ground truth) or ``x, y, z`` (visual odometry or any other position, world frame, z down,
  conventions §10). Reported in percent.
- elevation change: the sum over steps of ``-(z_last - z_first)`` (z down).
- traverse rate: per drive, its step odometry over the time from its first to its last step sample;
  averaged over drives (N = drives).
- telemetry Mbit/m: file sizes on disk (1e6 bits) over the odometry (the format's own compression:
  zstd Parquet, none for CSV); with ``split_by="trctl"`` a file's size is shared by sample count.
- wheelie detections: rising edges of ``f_wheelie_*`` (``summary.wheelie_events``), assigned to the step
  of their first sample; distance between detections = odometry / detections.
- tilt (Figs 20-21): ``arccos(cos roll cos pitch)``, averaged over the step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..io.strict_json import jsonable
from .drives import (
    KIND_BACKWARD,
    KIND_FORWARD,
    KIND_TIP,
    KIND_UNKNOWN,
    POSITION_COLUMNS,
    SLIP_MIN_LENGTH_M,
    TABLE3_WHEELS,
    TREND_COLUMNS,
    DriveData,
    NotADrive,
    expand_inputs,
    is_sensor_log,
    load_drive,
    step_values,
)

__all__ = [
    "ALPHA",
    "KIND_BACKWARD",
    "KIND_FORWARD",
    "KIND_TIP",
    "KIND_UNKNOWN",
    "PAPER_TABLE2",
    "PAPER_TABLE3",
    "POSITION_COLUMNS",
    "RESERVED_KEYS",
    "SLIP_MIN_LENGTH_M",
    "TABLE3_WHEELS",
    "TEST_NOTE",
    "TREND_COLUMNS",
    "DriveData",
    "NotADrive",
    "Period",
    "TrendResult",
    "TABLE2_ROWS",
    "expand_inputs",
    "format_trend",
    "is_sensor_log",
    "period_ratio",
    "period_summary",
    "split_by_trctl",
    "table3_rows",
    "unintended_yaw",
    "load_drive",
    "load_period",
    "nonstraight_heading_error",
    "step_values",
    "trend",
    "welch",
]

ALPHA = 0.05
#: keys of a Table 3 entry that are not period labels.
RESERVED_KEYS = ("n", "reduction_pct", "p_value", "significant")
TEST_NOTE = (
    "two-sided Welch t-test (scipy.stats.ttest_ind, equal_var=False) on the per-step values, "
    "significant at alpha = 0.05; the paper does not name its test"
)

_PER_STEP_ROWS = 200_000  # figure samples kept per period (decimated beyond)

#: The paper's Table 3 (3.6 km before/after, A; reduction %): wheel -> (mean before, after, %, SD before,
#: after, %), and the two "all wheels" rows.
PAPER_TABLE3: dict[str, tuple[float, ...]] = {
    "LF": (0.354, 0.320, 9.7, 0.215, 0.166, 23.0),
    "LM": (0.316, 0.312, 1.4, 0.184, 0.155, 15.5),
    "LR": (0.412, 0.385, 6.5, 0.238, 0.177, 25.7),
    "RF": (0.370, 0.324, 12.4, 0.224, 0.164, 26.8),
    "RM": (0.300, 0.289, 3.6, 0.181, 0.149, 18.0),
    "RR": (0.433, 0.399, 9.7, 0.245, 0.177, 27.7),
    "all_mean": (0.353, 0.287, 18.7),
    "all_max": (0.375, 0.312, 16.8),
}
#: A few of the paper's Table 2 values (before, after) for side-by-side reading.
PAPER_TABLE2: dict[str, tuple[float | None, float | None]] = {
    "pct_forward": (88.3, 79.1),
    "pct_backward": (3.8, 14.5),
    "pct_turn_in_place": (7.9, 6.4),
    "average_pitch_all_deg": (2.7, 4.9),
    "average_roll_deg": (1.0, 0.5),
    "average_abs_bogie_l_deg": (2.6, 2.5),
    "average_abs_bogie_r_deg": (2.9, 2.6),
    "average_abs_differential_deg": (1.2, 1.1),
    "straight_heading_error_mean_of_abs_mean_deg": (0.45, 0.25),
    "straight_heading_error_mean_of_sd_deg": (0.36, 0.20),
    "heading_error_399_arcs_deg": (1.00, 0.87),
    "max_slip_pct": (59.6, 98.7),
    "average_slip_pct": (9.9, 9.1),
    "average_traverse_rate_m_per_h": (35.0, 33.3),
    "telemetry_mbit_per_m": (0.7, 1.2),
    "wheelie_mean_duration_s": (None, 2.7),
    "wheelie_mean_distance_m": (None, 4.6),
}


# ------------------------------------------------------------------------------------- periods
@dataclass
class Period:
    """The drives of one period and, per drive, the mask of its steps that belong to the period (all of
    them, or those of one side of ``split_by="trctl"``)."""

    label: str
    drives: list[DriveData] = field(default_factory=list)
    masks: list[np.ndarray] = field(default_factory=list)
    errors: list[dict[str, str]] = field(default_factory=list)
    files: int = 0
    ignored_files: int = 0
    drives_without_steps: int = 0
    sensor_logs: int = 0

    def cat(self, name: str) -> np.ndarray:
        """Per-step attribute ``name`` of every selected step, concatenated over drives."""
        parts = [np.asarray(getattr(d, name))[m] for d, m in zip(self.drives, self.masks, strict=True)]
        if not parts:
            return np.zeros((0, 6)) if name.startswith("cur_") else np.zeros(0)
        return np.concatenate(parts)

    def cat_sum(self, name: str) -> np.ndarray:
        parts = [d.sums[name][m] for d, m in zip(self.drives, self.masks, strict=True)]
        return np.concatenate(parts) if parts else np.zeros(0)


def load_period(
    label: str, args: Sequence[str], *, progress: Callable[[int, int], None] | None = None
) -> Period:
    """Read every drive of ``args`` (``expand_inputs``); an unreadable file or a table without steps is
    recorded in ``errors`` and the rest read on."""
    from ..io.logs import LogError

    files, errors, ignored = expand_inputs(args)
    per = Period(label=label, errors=list(errors), files=len(files), ignored_files=ignored)
    for i, f in enumerate(files):
        if is_sensor_log(f):
            per.ignored_files += 1
            per.sensor_logs += 1
            continue
        try:
            d = load_drive(f)
        except NotADrive:
            per.ignored_files += 1
            per.sensor_logs += 1
            continue
        except (LogError, ValueError, OSError) as e:
            msg = " ".join(str(e).split())
            per.errors.append({"file": str(f), "error": msg})
        else:
            per.drives.append(d)
            per.masks.append(np.ones(d.steps, dtype=bool))
            if d.steps == 0:
                per.drives_without_steps += 1
        if progress is not None:
            progress(i + 1, len(files))
    return per


def split_by_trctl(per: Period, labels: tuple[str, str]) -> tuple[Period, Period]:
    """Two periods from one: the steps without TRCTL active (first) and with it (second); the steps of
    drives without ``f_trctl_active`` go to neither and are counted in ``skipped``."""
    a = Period(label=labels[0], errors=per.errors, files=per.files, ignored_files=per.ignored_files,
               drives_without_steps=per.drives_without_steps, sensor_logs=per.sensor_logs)  # fmt: skip
    b = Period(label=labels[1], files=per.files)
    for d in per.drives:
        a.drives.append(d)
        a.masks.append(d.trctl == 0)
        b.drives.append(d)
        b.masks.append(d.trctl == 1)
    return a, b


# ------------------------------------------------------------------------------------- statistics
def welch(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided Welch t-test p-value of the finite values of ``a`` and ``b`` (NaN when undefined)."""
    from scipy import stats

    x, y = np.asarray(a, float), np.asarray(b, float)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size < 2 or y.size < 2:
        return math.nan
    with np.errstate(all="ignore"):
        r = stats.ttest_ind(x, y, equal_var=False)
    return float(r.pvalue)


def _mean(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def _compare(values: dict[str, np.ndarray]) -> dict[str, Any]:
    (la, a), (lb, b) = values.items()
    ma, mb = _mean(a), _mean(b)
    p = welch(a, b)
    red = (ma - mb) / ma * 100.0 if math.isfinite(ma) and ma != 0 and math.isfinite(mb) else math.nan
    n = {la: int(np.isfinite(a).sum()), lb: int(np.isfinite(b).sum())}
    sig = bool(math.isfinite(p) and p < ALPHA)
    return {la: ma, lb: mb, "n": n, "reduction_pct": red, "p_value": p, "significant": sig}


def _ratio(num: float, den: float) -> float:
    return num / den if den and math.isfinite(den) and math.isfinite(num) else math.nan


@dataclass
class TrendResult:
    """``json``: the strict-JSON-ready result (module docstring, user guide); ``periods``: the two
    ``Period`` objects the figures draw."""

    json: dict[str, Any]
    periods: tuple[Period, Period]


def _table2(per: Period) -> tuple[dict[str, float], dict[str, str]]:
    """Table 2 / Table 4 rows of one period and, for rows that could not be computed, why."""
    kind, dist, dur = per.cat("kind"), per.cat("distance"), per.cat("duration")
    trc = per.cat("trctl")
    why: dict[str, str] = {}
    r: dict[str, float] = {}
    fin = np.isfinite(dist)
    r["odometry_m"] = float(dist[fin].sum()) if fin.any() else math.nan
    r["odometry_trctl_m"] = float(dist[fin & (trc == 1)].sum()) if fin.any() else math.nan
    r["odometry_non_trctl_m"] = float(dist[fin & (trc == 0)].sum()) if fin.any() else math.nan
    r["odometry_trctl_unknown_m"] = float(dist[fin & (trc == -1)].sum()) if fin.any() else math.nan
    r["odometry_trctl_pct"] = _ratio(100.0 * r["odometry_trctl_m"], r["odometry_m"])
    used = [int(m.sum()) for m in per.masks]
    r["drives"] = float(sum(1 for u in used if u > 0))
    r["drives_trctl"] = float(
        sum(1 for d, m in zip(per.drives, per.masks, strict=True) if (d.trctl[m] == 1).any())
    )
    r["drive_steps"] = float(kind.size)
    r["drive_steps_excluding_tip"] = float(np.count_nonzero(kind != KIND_TIP))
    r["drive_steps_unknown_kind"] = float(np.count_nonzero(kind == KIND_UNKNOWN))
    el = per.cat("elevation")
    r["elevation_change_m"] = float(np.nansum(el)) if np.isfinite(el).any() else math.nan
    known = kind != KIND_UNKNOWN
    tot = float(dur[known].sum())
    for k, name in ((KIND_FORWARD, "forward"), (KIND_BACKWARD, "backward"), (KIND_TIP, "turn_in_place")):
        r[f"pct_{name}"] = _ratio(100.0 * float(dur[kind == k].sum()), tot)
    for name in ("pitch", "roll", "bogie_l", "bogie_r", "differential"):
        s, n = per.cat_sum(name), per.cat_sum(name + "_n")
        if name == "pitch":
            for k, kn in (
                (KIND_FORWARD, "forward"),
                (KIND_BACKWARD, "backward"),
                (KIND_TIP, "turn_in_place"),
            ):
                m = kind == k
                r[f"average_pitch_{kn}_deg"] = _ratio(float(np.nansum(s[m])), float(n[m].sum()))
            r["average_pitch_all_deg"] = _ratio(float(np.nansum(s)), float(n.sum()))
        else:
            key = "average_roll_deg" if name == "roll" else f"average_abs_{name}_deg"
            r[key] = _ratio(float(np.nansum(s)), float(n.sum()))
    hm, hs = per.cat("head_mean"), per.cat("head_sd")
    ok = np.isfinite(hm)
    r["straight_arcs_n"] = float(ok.sum())
    r["straight_heading_error_mean_of_abs_mean_deg"] = _mean(np.abs(hm))
    r["straight_heading_error_mean_of_sd_deg"] = _mean(hs)
    he = nonstraight_heading_error(per)
    dh = per.cat("delta_heading")
    sel = np.isfinite(he) & (np.floor(np.abs(dh)) == 3)
    r["arcs_399_n"] = float(sel.sum())
    r["heading_error_399_arcs_deg"] = _mean(he[sel])
    if not np.isfinite(dh).any():
        why["heading_error_399_arcs_deg"] = "needs the step_delta_heading column"
    slip = per.cat("slip") * 100.0
    fs = slip[np.isfinite(slip)]
    r["slip_steps_n"] = float(fs.size)
    r["max_slip_pct"] = float(fs.max()) if fs.size else math.nan
    r["average_slip_pct"] = _mean(fs)
    r["average_slip_below_60_pct"] = _mean(fs[fs < 60.0])
    if not fs.size:
        why["max_slip_pct"] = why["average_slip_pct"] = why["average_slip_below_60_pct"] = (
            "needs slip_* or position columns (sim_x/sim_y/sim_z or x/y/z) on non-TIP steps >= 0.35 m"
        )
    rates = []
    mbits = 0.0
    for d, m in zip(per.drives, per.masks, strict=True):
        if not m.any():
            continue
        dd = float(np.nansum(d.distance[m]))
        span = float(np.nanmax(d.t1[m]) - np.nanmin(d.t0[m]) + d.dt)
        if span > 0 and np.isfinite(d.distance[m]).any():
            rates.append(dd / span * 3600.0)
        mbits += d.file_bytes * 8e-6 * (float(d.n[m].sum()) / d.rows if d.rows else 0.0)
    r["traverse_rate_drives_n"] = float(len(rates))
    r["average_traverse_rate_m_per_h"] = float(np.mean(rates)) if rates else math.nan
    r["telemetry_mbit_per_m"] = _ratio(mbits, r["odometry_m"]) if mbits > 0 else math.nan
    if mbits <= 0:
        why["telemetry_mbit_per_m"] = "no file sizes (tables given in memory)"
    ws, wd = _wheelies(per)
    r["wheelie_detections"] = float(ws)
    r["wheelie_mean_duration_s"] = _mean(wd)
    r["wheelie_mean_distance_m"] = _ratio(r["odometry_m"], float(ws)) if ws else math.nan
    return r, why


def nonstraight_heading_error(per: Period) -> np.ndarray:
    """|yaw change - commanded delta heading| (deg) of non-straight, non-TIP arcs (NaN elsewhere)."""
    kind, st = per.cat("kind"), per.cat("straight").astype(bool)
    yc, dh = per.cat("yaw_change"), per.cat("delta_heading")
    ok = (kind != KIND_TIP) & (kind != KIND_UNKNOWN) & ~st & np.isfinite(dh) & np.isfinite(yc)
    return np.where(ok, np.abs((yc - dh + 180.0) % 360.0 - 180.0), np.nan)


def unintended_yaw(per: Period) -> np.ndarray:
    """Per step |heading error| (deg) of non-TIP arcs: |yaw change| of a straight arc, |yaw change -
    delta heading| of a curved one (when ``step_delta_heading`` is logged); NaN elsewhere."""
    st = per.cat("straight").astype(bool)
    yc = per.cat("yaw_change")
    return np.where(st, np.abs(yc), nonstraight_heading_error(per))


def _wheelies(per: Period) -> tuple[int, np.ndarray]:
    n = 0
    durs: list[np.ndarray] = []
    for d, m in zip(per.drives, per.masks, strict=True):
        if not d.wheelie_columns or not m.any():
            continue
        idx = np.flatnonzero(m)
        keep = np.isin(d.wheelie_step, idx)
        n += int(keep.sum())
        durs.append(d.wheelie_duration[keep])
    return n, np.concatenate(durs) if durs else np.zeros(0)


def period_ratio(per: Period) -> np.ndarray:
    parts = [
        d.ratio[np.isin(d.ratio_step, np.flatnonzero(m))] for d, m in zip(per.drives, per.masks, strict=True)
    ]
    return np.concatenate(parts) if parts else np.zeros(0)


def _missing_counts(per: Period) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for d, m in zip(per.drives, per.masks, strict=True):
        if not m.any():
            continue
        for row, cols in d.missing.items():
            e = out.setdefault(row, {"drives": 0, "columns": []})
            e["drives"] += 1
            for col in cols:
                if col not in e["columns"]:
                    e["columns"].append(col)
    return out


def trend(
    before: Sequence[str] | Period,
    after: Sequence[str] | Period | None = None,
    *,
    labels: tuple[str, str] = ("before", "after"),
    split_by: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> TrendResult:
    """Compare two periods of drives (module docstring). ``before`` and ``after``: files, folders or
    globs (or loaded ``Period``). ``split_by="trctl"``: ``after`` must be None and ``before``'s steps
    are split by TRCTL activity (``labels[0]`` non-TRCTL, ``labels[1]`` TRCTL)."""
    la, lb = (str(x) for x in labels)
    if la == lb or {la, lb} & set(RESERVED_KEYS) or not la or not lb:
        raise ValueError(f"labels: two distinct names other than {', '.join(RESERVED_KEYS)}, got {labels}")
    if split_by not in (None, "trctl"):
        raise ValueError(f"split_by: only 'trctl' is supported, got {split_by!r}")
    if split_by == "trctl":
        if after is not None:
            raise ValueError("split_by='trctl' takes one set of drives (no 'after')")
        src = before if isinstance(before, Period) else load_period(la, before, progress=progress)
        pa, pb = split_by_trctl(src, (la, lb))
    else:
        if after is None:
            raise ValueError("trend: give 'after' drives, or split_by='trctl'")
        pa = before if isinstance(before, Period) else load_period(la, before, progress=progress)
        pb = after if isinstance(after, Period) else load_period(lb, after, progress=progress)
        pa.label, pb.label = la, lb
    periods = (pa, pb)

    out: dict[str, Any] = {"format": "trctl-trend 1", "labels": [la, lb], "split_by": split_by}
    out["periods"] = {}
    table2: dict[str, dict[str, Any]] = {}
    skipped: list[dict[str, Any]] = []
    for per in periods:
        rows, why = _table2(per)
        cm = per.cat("cur_mean")
        no_cur = (~np.isfinite(cm)).all(axis=1) if cm.size else np.zeros(0, bool)
        out["periods"][per.label] = {
            "files": per.files,
            "ignored_files": per.ignored_files,
            "sensor_logs_ignored": per.sensor_logs,
            "step_geometry_from_sensor_logs": sum(1 for d in per.drives if d.note),
            "unreadable_files": len(per.errors),
            "drives": len(per.drives),
            "drives_used": int(sum(1 for m in per.masks if m.any())),
            "drives_without_steps": per.drives_without_steps,
            "drive_steps": int(sum(int(m.sum()) for m in per.masks)),
            "samples": int(sum(int(d.n[m].sum()) for d, m in zip(per.drives, per.masks, strict=True))),
            "steps_without_current": int(no_cur.sum()),
            "steps_without_current_per_wheel": {
                w: int((~np.isfinite(cm[:, j])).sum()) if cm.size else 0 for j, w in enumerate(TABLE3_WHEELS)
            },
            "steps_without_sd_per_wheel": {
                w: int((~np.isfinite(per.cat("cur_sd")[:, j])).sum()) if cm.size else 0
                for j, w in enumerate(TABLE3_WHEELS)
            },
            "missing_columns": _missing_counts(per),
            "errors": per.errors,
        }
        if split_by == "trctl" and per is pa:
            unk = sum(int((d.trctl == -1).sum()) for d in per.drives)
            out["periods"][per.label]["steps_trctl_unknown"] = unk
            if unk:
                why_u = f"{unk} step(s) without f_trctl_active samples, in neither set"
                skipped.append({"row": "split_by trctl", "period": "both", "reason": why_u})
        for k, v in rows.items():
            table2.setdefault(k, {})[per.label] = v
        for k, reason in why.items():
            skipped.append({"row": k, "period": per.label, "reason": reason})
        for row, e in out["periods"][per.label]["missing_columns"].items():
            skipped.append({"row": row, "period": per.label,
                            "reason": f"{e['drives']} drive(s) lack {', '.join(e['columns'])}"})  # fmt: skip
        if no_cur.any():
            why_c = f"{int(no_cur.sum())} step(s) without finite current samples"
            skipped.append({"row": "table3", "period": per.label, "reason": why_c})
    out["table2"] = table2

    t3: dict[str, Any] = {}
    cms = {p.label: p.cat("cur_mean") for p in periods}
    sds = {p.label: p.cat("cur_sd") for p in periods}
    for j, w in enumerate(TABLE3_WHEELS):
        t3[w] = {
            "mean_of_mean_current_A": _compare({k: v[:, j] for k, v in cms.items()}),
            "mean_of_sd_current_A": _compare({k: v[:, j] for k, v in sds.items()}),
        }

    def all_wheels(f: Callable[[np.ndarray], np.ndarray]) -> dict[str, np.ndarray]:
        res = {}
        for k, v in cms.items():
            ok = np.isfinite(v).all(axis=1)
            res[k] = np.where(ok, f(np.where(ok[:, None], v, 0.0)), np.nan) if v.size else np.zeros(0)
        return res

    t3["all"] = {
        "mean_of_mean_current_A": _compare(all_wheels(lambda v: v.mean(axis=1))),
        "mean_of_max_current_A": _compare(all_wheels(lambda v: v.max(axis=1))),
    }
    out["table3"] = t3
    out["table3_test"] = TEST_NOTE
    out["speed_ratio"] = {p.label: period_summary(p)["speed_ratio"] for p in periods}
    out["skipped"] = skipped
    out["errors"] = [e for p in periods for e in p.errors] if split_by is None else pa.errors
    out["paper"] = {"table3": PAPER_TABLE3, "table2": PAPER_TABLE2}
    out["notes"] = {
        "pct_forward_backward_tip": "by time (samples x median sample period) over drive steps",
        "average_roll_deg": "mean |roll| over drive-step samples",
        "straight_heading_error": "per straight arc: yaw - yaw at its first sample; mean of |mean|, of SD",
        "slip": "non-TIP steps >= 0.35 m: mean of slip_* or 1 - path length of O (positions) / odometry",
        "telemetry_mbit_per_m": "file size on disk over odometry",
        "table3": TEST_NOTE,
    }
    return TrendResult(json=jsonable(out), periods=periods)


#: Table 2 rows in print order: (key, text, format).
TABLE2_ROWS: tuple[tuple[str, str, str], ...] = (
    ("odometry_m", "odometry (m)", ".2f"),
    ("odometry_trctl_m", "  TRCTL (m)", ".2f"),
    ("odometry_non_trctl_m", "  non-TRCTL (m)", ".2f"),
    ("drives", "drives", ".0f"),
    ("drives_trctl", "  with TRCTL steps", ".0f"),
    ("drive_steps", "drive steps", ".0f"),
    ("drive_steps_excluding_tip", "  excluding turn in place", ".0f"),
    ("elevation_change_m", "elevation change (m)", "+.3f"),
    ("pct_forward", "forward (% of time)", ".1f"),
    ("pct_backward", "backward (% of time)", ".1f"),
    ("pct_turn_in_place", "turn in place (% of time)", ".1f"),
    ("average_pitch_forward_deg", "average pitch, forward (deg)", ".2f"),
    ("average_pitch_backward_deg", "average pitch, backward (deg)", ".2f"),
    ("average_pitch_turn_in_place_deg", "average pitch, turn in place (deg)", ".2f"),
    ("average_pitch_all_deg", "average pitch, all (deg)", ".2f"),
    ("average_roll_deg", "average |roll| (deg)", ".2f"),
    ("average_abs_bogie_l_deg", "average |left bogie| (deg)", ".2f"),
    ("average_abs_bogie_r_deg", "average |right bogie| (deg)", ".2f"),
    ("average_abs_differential_deg", "average |differential| (deg)", ".2f"),
    (
        "straight_heading_error_mean_of_abs_mean_deg",
        "straight arcs: mean of |mean heading error| (deg)",
        ".3f",
    ),
    ("straight_heading_error_mean_of_sd_deg", "straight arcs: mean of SD of heading error (deg)", ".3f"),
    ("straight_arcs_n", "  N straight arcs", ".0f"),
    ("heading_error_399_arcs_deg", "+/-3.99 deg arcs: average |heading error| (deg)", ".3f"),
    ("arcs_399_n", "  N +/-3.99 deg arcs", ".0f"),
    ("max_slip_pct", "max slip (%)", ".1f"),
    ("average_slip_pct", "average slip (%)", ".1f"),
    ("average_slip_below_60_pct", "average slip when < 60% (%)", ".1f"),
    ("slip_steps_n", "  N slip steps", ".0f"),
    ("average_traverse_rate_m_per_h", "average traverse rate (m/h)", ".1f"),
    ("traverse_rate_drives_n", "  N drives", ".0f"),
    ("telemetry_mbit_per_m", "telemetry (Mbit/m, file size)", ".3f"),
    ("wheelie_detections", "wheelie detections", ".0f"),
    ("wheelie_mean_duration_s", "wheelie mean duration (s)", ".2f"),
    ("wheelie_mean_distance_m", "distance between wheelie detections (m)", ".2f"),
)


def _f(v: Any, spec: str) -> str:
    return "n/a" if v is None else format(v, spec)


def table3_rows(res: Mapping[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """Table 3 in the paper's order: (row text, entry of ``res["table3"]``)."""
    t3 = res["table3"]
    rows = [(f"{w} mean of mean current (A)", t3[w]["mean_of_mean_current_A"]) for w in TABLE3_WHEELS]
    rows += [(f"{w} mean of current SD (A)", t3[w]["mean_of_sd_current_A"]) for w in TABLE3_WHEELS]
    rows.append(("all wheels: mean of step mean over wheels (A)", t3["all"]["mean_of_mean_current_A"]))
    rows.append(("all wheels: mean of step max over wheels (A)", t3["all"]["mean_of_max_current_A"]))
    return rows


def format_trend(res: Mapping[str, Any]) -> str:
    """The trend result as aligned text tables (Table 2, Table 3, speed ratio, skipped, errors)."""
    la, lb = res["labels"]
    lines = []
    w = 52
    lines.append(f"{'Table 2/4':<{w}}  {la:>14}  {lb:>14}")
    for key, text, spec in TABLE2_ROWS:
        v = res["table2"].get(key, {})
        lines.append(f"{text:<{w}}  {_f(v.get(la), spec):>14}  {_f(v.get(lb), spec):>14}")
    lines.append("")
    lines.append(f"{'Table 3':<{w}}  {la:>10}  {lb:>10}  {'red. %':>7}  {'p':>9}  sig.  N")
    for text, e in table3_rows(res):
        n = e["n"]
        lines.append(
            f"{text:<{w}}  {_f(e[la], '.4f'):>10}  {_f(e[lb], '.4f'):>10}  {_f(e['reduction_pct'], '.1f'):>7}"
            f"  {_f(e['p_value'], '.3g'):>9}  {'yes ' if e['significant'] else 'no  '}  {n[la]}/{n[lb]}"
        )
    lines.append(f"({res['table3_test']})")
    lines.append("")
    for lab in (la, lb):
        s = res["speed_ratio"][lab]
        dec = s["deciles"]
        dtext = "" if dec is None else "  deciles " + " ".join(f"{x:.3f}" for x in dec)
        lines.append(f"speed ratio {lab}: mean {_f(s['mean'], '.4f')} (N = {s['n']}){dtext}")
    for lab in (la, lb):
        p = res["periods"][lab]
        lines.append(
            f"{lab}: {p['files']} file(s), {p['drives']} drive(s) read, {p['unreadable_files']} unreadable, "
            f"{p['ignored_files']} ignored ({p['sensor_logs_ignored']} sensor logs),"
            f" {p['drive_steps']} step(s), {p['steps_without_current']} without current"
        )
    for s in res["skipped"]:
        lines.append(f"skipped [{s['period']}] {s['row']}: {s['reason']}")
    for e in res["errors"]:
        lines.append(f"error: {e['error'] if e['file'] in e['error'] else e['file'] + ': ' + e['error']}")
    return "\n".join(lines)


def period_summary(per: Period) -> dict[str, Any]:
    """Speed-ratio distribution and per-step current statistics of one period, as ``trend`` computes
    them (``trctl info`` shows them for one file): ``speed_ratio`` {mean, n, deciles} and
    ``step_currents`` {steps, wheels: {W: {mean_of_mean_A, mean_of_sd_A, steps}}, all: {mean_of_mean_A,
    mean_of_max_A, steps}}."""
    r = period_ratio(per)
    cm, sd = per.cat("cur_mean"), per.cat("cur_sd")
    wheels = {}
    for j, w in enumerate(TABLE3_WHEELS):
        col = cm[:, j] if cm.size else np.zeros(0)
        wheels[w] = {"mean_of_mean_A": _mean(col), "mean_of_sd_A": _mean(sd[:, j] if sd.size else col),
                     "steps": int(np.isfinite(col).sum())}  # fmt: skip
    ok = np.isfinite(cm).all(axis=1) if cm.size else np.zeros(0, bool)
    full = cm[ok] if cm.size else np.zeros((0, 6))
    out = {
        "speed_ratio": {
            "mean": float(r.mean()) if r.size else math.nan,
            "n": int(r.size),
            "deciles": np.quantile(r, np.linspace(0.0, 1.0, 11)).tolist() if r.size else None,
        },
        "step_currents": {
            "steps": int(cm.shape[0]),
            "wheels": wheels,
            "all": {
                "mean_of_mean_A": _mean(full.mean(axis=1)) if full.size else math.nan,
                "mean_of_max_A": _mean(full.max(axis=1)) if full.size else math.nan,
                "steps": int(ok.sum()),
            },  # fmt: skip
        },
    }
    return jsonable(out)
