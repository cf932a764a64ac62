"""One-page summary of a telemetry run (paper Sec. 4.3, 5 and Table 2) and the ``trctl info`` verb.

``summarize(columns)`` works on any column table: each figure is computed from the columns it needs
and is ``None`` when they are missing or it is undefined (no distance driven, no detection...).
Figures and the paper's flight values they compare with (Curiosity, sols 1678-2160):

- mean speed ratio (``telemetry.mean_speed_ratio``), unclipped and clipped to [0, 1] like Table 1's
  field (paper 0.899, an average of that field);
- ADAPTIVE / PLANAR samples: ``f_trctl_algorithm`` counted over the samples where TRCTL commands the
  wheels (``f_trctl_active``; all samples only when that column is missing, and the summary says so).
  An idle cycle (no step, step done or timed out) or one with TRCTL disabled records the algorithm in
  force but commands nothing, so it counts under neither;
- wheelie detections per wheel: rising edges of ``f_wheelie_*``; a detection lasts from its rising
  sample to the first sample without it (to one sample period past the last sample if it is still on);
  mean distance between detections = distance driven / detections (paper 2.7 s and 4.6 m);
- speed-ratio distribution and per-step currents (``step_stats``): the samples and drive steps exactly
  as ``trctl trend`` takes them (``trend.period_summary`` of this one drive): the speed ratio over the
  drive-step samples with TRCTL active and the Ackermann reference moving (mean, N, deciles), and per
  wheel the mean over steps of the step's mean current and of its SD (ddof = 1), with the all-wheel
  mean and max of the step means (paper Table 3); None without a ``step_id`` column;
- suspected lifted wheels per bogie wheel (``wheel_lifted_*``: low current with the bogie beyond the
  wheelie angle threshold, reported whether or not the wheelie rule corrected it): samples and
  seconds (samples x the median sample period); ``None`` for a table without those columns;
- telemetry size per metre: ``logs.compressed_size`` of the whole table in Mbit (1e6 bits) over the
  distance driven (paper 1.2 Mbit/m — of its own data product, so only the order of magnitude compares).

Time comes from the ``time`` column; without one, samples are taken 1/8 s apart (the 8 Hz cycle) and
``time_source`` says so. Duration and distance are the spans (max - min) of the finite ``time`` and
``odometry`` values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.geometry import WHEEL_NAMES
from ..io.telemetry import ALGORITHM_ADAPTIVE, ALGORITHM_PLANAR, mean_speed_ratio, wheel_fields

__all__ = ["PAPER_FLIGHT", "format_summary", "summarize", "wheelie_events"]

#: The paper's flight figures (Table 2 and Sec. 4.3) that ``summarize`` reports alongside.
PAPER_FLIGHT = {
    "mean_speed_ratio": 0.899,
    "wheelie_mean_duration_s": 2.7,
    "wheelie_mean_distance_m": 4.6,
    "mbit_per_m": 1.2,
}

_WHEELIE_WHEELS = ("LM", "LR", "RM", "RR")
_NOMINAL_DT = 1.0 / 8.0


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _time(columns: Mapping[str, np.ndarray], n: int) -> tuple[np.ndarray, str]:
    if "time" in columns:
        return np.asarray(columns["time"], dtype=np.float64), "time column"
    return np.arange(n) * _NOMINAL_DT, "8 Hz nominal (no time column)"


def _period(t: np.ndarray) -> float:
    d = np.diff(t[np.isfinite(t)])
    d = d[d > 0]
    return float(np.median(d)) if d.size else _NOMINAL_DT


def wheelie_events(flag: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start indices and durations (s) of the detections in a boolean ``flag`` series sampled at
    times ``t``: a detection starts at each rising edge (a True sample after a False one, or the first
    sample) and ends at the next False sample; one still on at the end lasts one period past it."""
    w = np.asarray(flag, dtype=bool)
    n = w.size
    prev = np.concatenate([[False], w[:-1]])
    starts = np.flatnonzero(w & ~prev)
    ends = np.flatnonzero(~w & prev)
    if ends.size < starts.size:  # still on at the last sample
        ends = np.append(ends, n)
    t_end = np.append(t, t[-1] + _period(t)) if n else t
    return starts, t_end[ends] - t[starts]


def _count(columns: Mapping[str, np.ndarray], name: str) -> int | None:
    return int(np.count_nonzero(columns[name])) if name in columns else None


def summarize(columns: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """Summary of a run (see the module docstring); JSON-ready (``None`` for undefined figures)."""
    from ..io.logs import compressed_size

    names = list(columns)
    n = len(np.asarray(columns[names[0]])) if names else 0
    t, time_source = _time(columns, n)
    ft = t[np.isfinite(t)]
    duration = float(ft.max() - ft.min()) if ft.size else None
    distance = None
    if "odometry" in columns:
        od = np.asarray(columns["odometry"], dtype=np.float64)
        od = od[np.isfinite(od)]
        distance = float(od.max() - od.min()) if od.size else None

    out: dict[str, Any] = {"samples": n, "columns": len(names), "time_source": time_source}
    out["duration_s"] = duration
    out["distance_m"] = distance

    try:
        m, used = mean_speed_ratio(columns, return_count=True)
        out["mean_speed_ratio"], out["speed_ratio_samples"] = _finite_or_none(m), used
        out["mean_speed_ratio_clipped"] = _finite_or_none(mean_speed_ratio(columns, clipped=True))
    except KeyError:
        out["mean_speed_ratio"], out["speed_ratio_samples"] = None, 0
        out["mean_speed_ratio_clipped"] = None

    out["trctl_active_samples"] = _count(columns, "f_trctl_active")
    out["algorithm_samples"] = out["algorithm_samples_over"] = None
    if "f_trctl_algorithm" in columns:
        alg = np.asarray(columns["f_trctl_algorithm"])
        out["algorithm_samples_over"] = "all samples (no f_trctl_active column)"
        if "f_trctl_active" in columns:  # an idle sample carries the configured algorithm: not counted
            alg = alg[np.asarray(columns["f_trctl_active"], dtype=bool)]
            out["algorithm_samples_over"] = "f_trctl_active samples"
        out["algorithm_samples"] = {
            "ADAPTIVE": int(np.count_nonzero(alg == ALGORITHM_ADAPTIVE)),
            "PLANAR": int(np.count_nonzero(alg == ALGORITHM_PLANAR)),
        }

    for key, prefix in (("contact_fail_samples", "f_contact_fail"), ("rate_fail_samples", "f_rate_fail")):
        cols = wheel_fields(prefix)
        out[key] = {w: _count(columns, c) for w, c in zip(WHEEL_NAMES, cols, strict=True)}
    out["fault_samples"] = {
        "timeout": _count(columns, "f_fault_timeout"),
        "input": _count(columns, "f_input_fault"),
    }

    wheelies: dict[str, Any] = {}
    all_durations: list[np.ndarray] = []
    total = 0
    for w in _WHEELIE_WHEELS:
        name = f"f_wheelie_{w.lower()}"
        if name not in columns:
            continue
        _, dur = wheelie_events(columns[name], t)
        dur_f = dur[np.isfinite(dur)]
        total += dur.size
        all_durations.append(dur_f)
        wheelies[w] = _wheelie_stats(dur.size, dur_f, distance)
    if wheelies:
        wheelies["all"] = _wheelie_stats(total, np.concatenate(all_durations), distance)
    out["wheelies"] = wheelies or None

    out["step_stats"] = None
    out["step_stats_note"] = ""
    if "step_id" in columns:
        from .trend import Period, period_summary, step_values

        try:
            d = step_values(columns)
        except ValueError as e:
            out["step_stats_note"] = str(e)
        else:
            per = Period(label="run", drives=[d], masks=[np.ones(d.steps, dtype=bool)], files=1)
            out["step_stats"] = period_summary(per)
    else:
        out["step_stats_note"] = "no step_id column"
    lifted: dict[str, Any] = {}
    period = _period(t) if n > 1 else _NOMINAL_DT
    for w in _WHEELIE_WHEELS:
        name = f"wheel_lifted_{w.lower()}"
        if name in columns:
            k = _count(columns, name)
            lifted[w] = {"samples": k, "seconds": _finite_or_none(k * period) if k is not None else None}
    out["lifted_wheels"] = lifted or None

    size = compressed_size(columns)
    out["compressed_bytes"] = size
    out["mbit_per_m"] = size * 8e-6 / distance if distance and distance > 0 else None
    out["paper_flight"] = dict(PAPER_FLIGHT)
    return out


def _wheelie_stats(count: int, durations: np.ndarray, distance: float | None) -> dict[str, Any]:
    return {
        "detections": int(count),
        "mean_duration_s": float(durations.mean()) if durations.size else None,
        "mean_distance_m": distance / count if count and distance is not None and distance > 0 else None,
    }


def _fmt(x: Any, unit: str = "", spec: str = ".4g") -> str:
    if x is None:
        return "n/a"
    return f"{x:{spec}}{' ' + unit if unit else ''}"


def _per_wheel(d: Mapping[str, int | None]) -> str:
    if all(v is None for v in d.values()):
        return "n/a"
    return "  ".join(f"{k} {'-' if v is None else v}" for k, v in d.items())


def format_summary(s: Mapping[str, Any]) -> str:
    """The summary as an aligned human-readable table."""
    pf = s["paper_flight"]
    rows = [
        ("samples", f"{s['samples']} ({s['columns']} columns)"),
        ("duration", f"{_fmt(s['duration_s'], 's', '.3f')}  [time: {s['time_source']}]"),
        ("distance", _fmt(s["distance_m"], "m", ".3f")),
        (
            "mean speed ratio",
            f"{_fmt(s['mean_speed_ratio'], spec='.4f')} over {s['speed_ratio_samples']} samples,"
            f" clipped to [0, 1] {_fmt(s['mean_speed_ratio_clipped'], spec='.4f')}"
            f"  [paper flight {pf['mean_speed_ratio']}]",
        ),
        ("TRCTL active", f"{_fmt(s['trctl_active_samples'], spec='d')} samples"),
    ]
    alg = s["algorithm_samples"]
    rows.append(
        (
            "algorithm",
            "n/a"
            if alg is None
            else f"ADAPTIVE {alg['ADAPTIVE']}, PLANAR {alg['PLANAR']}  [over {s['algorithm_samples_over']}]",
        )
    )
    rows.append(("contact fail", _per_wheel(s["contact_fail_samples"])))
    rows.append(("rate fail", _per_wheel(s["rate_fail_samples"])))
    rows.append(("faults", _per_wheel(s["fault_samples"])))
    for w, st in (s["wheelies"] or {}).items():
        rows.append(
            (
                f"wheelies {w}",
                f"{st['detections']} detections, mean {_fmt(st['mean_duration_s'], 's', '.2f')}, "
                f"every {_fmt(st['mean_distance_m'], 'm', '.2f')}",
            )
        )
    if s["wheelies"]:
        rows.append(
            (
                "",
                f"[paper flight: {pf['wheelie_mean_duration_s']} s, every {pf['wheelie_mean_distance_m']} m]",
            )
        )
    st = s.get("step_stats")
    if st is None:
        rows.append(("per step", f"n/a ({s.get('step_stats_note', '')})"))
    else:
        sr = st["speed_ratio"]
        dec = sr["deciles"]
        rows.append(("speed ratio", f"{_fmt(sr['mean'], spec='.4f')} over {sr['n']} drive-step samples"))
        if dec is not None:
            rows.append(("  deciles", " ".join(f"{x:.3f}" for x in dec)))
        sc = st["step_currents"]
        rows.append(("step currents", f"{sc['steps']} drive steps; mean of step mean / mean of step SD (A):"))
        per_w = [f"{w} {_fmt(v['mean_of_mean_A'], spec='.3f')}/{_fmt(v['mean_of_sd_A'], spec='.3f')}"
                 for w, v in sc["wheels"].items()]  # fmt: skip
        rows.append(("", "  ".join(per_w)))
        a = sc["all"]
        mm, mx = _fmt(a["mean_of_mean_A"], "A", ".3f"), _fmt(a["mean_of_max_A"], "A", ".3f")
        rows.append(("", f"all wheels: mean of step mean {mm}, of step max {mx} ({a['steps']} steps)"))
    lifted = s.get("lifted_wheels")
    if lifted:
        rows.append(
            (
                "lifted (suspected)",
                "  ".join(
                    f"{w} {v['samples']} samples ({_fmt(v['seconds'], 's', '.1f')})"
                    for w, v in lifted.items()
                ),
            )
        )
    rows.append(
        (
            "telemetry size",
            f"{s['compressed_bytes']} B zstd Parquet, {_fmt(s['mbit_per_m'], 'Mbit/m', '.3f')}"
            f"  [paper flight {pf['mbit_per_m']} Mbit/m]",
        )
    )
    width = max(16, *(len(k) for k, _ in rows))
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)
