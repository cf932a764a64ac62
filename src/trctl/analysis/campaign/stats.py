"""Campaign statistics: the Fig. 12 table with 95 % confidence intervals and paired off / on tests.

``summarize_campaign(records, by)`` groups the finished runs by the ``by`` parameters (default: every
parameter that varies across the campaign except ``trctl`` and the seeds — ``run`` and any
``*.seed``), and within a group:

- per TRCTL setting (off / on) and per Fig. 12 group (all, front, middle, rear), the mean of the
  per-run mean load (N) and |torque| (N m) across runs with its 95 % Student-t interval
  (``scipy.stats.t``), and the same for the other metrics (currents, slip, heading error, duration,
  speed ratio, wheelies);
- the paired comparison: runs matched on every parameter but ``trctl`` (same terrain, seed, run),
  per pair the reduction ``(off - on) / off``; its mean with the 95 % t interval, the pooled reduction
  ``1 - mean(on) / mean(off)`` (the paper's Fig. 12 definition), and the p-values of a paired t-test
  (``scipy.stats.ttest_rel``) and a Wilcoxon signed-rank test (``scipy.stats.wilcoxon``).

Undefined figures (fewer than two runs for an interval, no pairs) are ``None``: the JSON is strict.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["FIG12_GROUPS", "OTHER_METRICS", "default_by", "format_summary", "summarize_campaign"]

FIG12_GROUPS = ("all", "front", "middle", "rear")

#: Metrics summarised beside the Fig. 12 table (``run_metrics`` names).
OTHER_METRICS = ("current_all", "slip_mean", "heading_error_deg", "duration_s", "time_ratio", "speed_ratio",
                 "wheelies", "timeouts")  # fmt: skip


def _is_seed(k: str) -> bool:
    return k == "run" or k.endswith(".seed") or k == "seed"


def default_by(records: Sequence[Mapping[str, Any]]) -> list[str]:
    """The parameters that vary across ``records`` other than ``trctl`` and the seeds."""
    keys = sorted({k for r in records for k in r["params"]})
    out = []
    for k in keys:
        if k == "trctl" or _is_seed(k):
            continue
        vals = {_key(r["params"].get(k)) for r in records}
        if len(vals) > 1:
            out.append(k)
    return out


def _key(v: Any) -> str:
    import json

    return json.dumps(v, sort_keys=True)


def mean_ci(x: Sequence[float] | np.ndarray, level: float = 0.95) -> dict[str, float | int | None]:
    """Mean, sample standard deviation and the Student-t ``level`` interval of the finite values."""
    from scipy import stats

    a = np.asarray([v for v in x if v is not None], dtype=float)
    a = a[np.isfinite(a)]
    n = int(a.size)
    if n == 0:
        return {"n": 0, "mean": None, "sd": None, "ci_low": None, "ci_high": None}
    m = float(a.mean())
    if n < 2:
        return {"n": n, "mean": m, "sd": None, "ci_low": None, "ci_high": None}
    sd = float(a.std(ddof=1))
    h = float(stats.t.ppf(0.5 + level / 2, n - 1)) * sd / math.sqrt(n)
    return {"n": n, "mean": m, "sd": sd, "ci_low": m - h, "ci_high": m + h}


def paired(off: np.ndarray, on: np.ndarray) -> dict[str, Any]:
    """Paired off / on comparison of one metric (module docstring)."""
    from scipy import stats

    ok = np.isfinite(off) & np.isfinite(on) & (off != 0)
    a, b = off[ok], on[ok]
    out: dict[str, Any] = {"pairs": int(a.size)}
    red = mean_ci((a - b) / a)
    out["reduction"] = red
    out["pooled_reduction"] = float(1.0 - b.mean() / a.mean()) if a.size and a.mean() != 0 else None
    out["p_ttest"] = out["p_wilcoxon"] = None
    if a.size >= 2 and np.any(a != b):
        with np.errstate(all="ignore"):
            p = float(stats.ttest_rel(a, b).pvalue)
        out["p_ttest"] = p if math.isfinite(p) else None
        try:
            w = float(stats.wilcoxon(a, b).pvalue)
            out["p_wilcoxon"] = w if math.isfinite(w) else None
        except ValueError:
            pass
    return out


def summarize_campaign(
    records: Sequence[Mapping[str, Any]], by: Sequence[str] | None = None
) -> dict[str, Any]:
    """The campaign summary (module docstring) of run ``records`` (``read_index``); JSON-ready."""
    ok = [r for r in records if r.get("status") == "ok" and r.get("metrics")]
    failed = [r for r in records if r.get("status") != "ok"]
    by_keys = list(by) if by is not None else default_by(ok)
    known = {k for r in records for k in r.get("params", {})}
    bad = [k for k in by_keys if k not in known]
    if bad:
        raise ValueError(f"--by: unknown parameter(s) {bad}; known are {sorted(known)}")
    groups: dict[str, list[Mapping[str, Any]]] = {}
    labels: dict[str, dict[str, Any]] = {}
    for r in ok:
        lab = {k: r["params"].get(k) for k in by_keys}
        key = _key(lab)
        groups.setdefault(key, []).append(r)
        labels[key] = lab
    out_groups = [_group(labels[k], groups[k]) for k in sorted(groups)]
    from ..compare import PAPER_FIG12

    return {
        "runs": len(records),
        "ok": len(ok),
        "failed": len(failed),
        "by": by_keys,
        "confidence": 0.95,
        "units": {"load": "N", "torque": "N m", "current": "A", "duration": "s", "heading_error": "deg"},
        "paper_fig12": {
            g: {"load_reduction_pct": v[2], "torque_reduction_pct": v[5]} for g, v in PAPER_FIG12.items()
        },  # fmt: skip
        "groups": out_groups,
    }


def _group(label: Mapping[str, Any], recs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    off = [r for r in recs if r["params"].get("trctl") is False]
    on = [r for r in recs if r["params"].get("trctl") is True]

    def vals(rs: Sequence[Mapping[str, Any]], m: str) -> list[float]:
        return [np.nan if r["metrics"].get(m) is None else float(r["metrics"][m]) for r in rs]

    fig12: dict[str, Any] = {}
    for g in FIG12_GROUPS:
        fig12[g] = {}
        for q in ("load", "torque"):
            fig12[g][q] = {"off": mean_ci(vals(off, f"{q}_{g}")), "on": mean_ci(vals(on, f"{q}_{g}"))}
    other = {m: {"off": mean_ci(vals(off, m)), "on": mean_ci(vals(on, m))} for m in OTHER_METRICS}
    # pairs: the same parameters but trctl
    by_rest: dict[str, dict[bool, Mapping[str, Any]]] = {}
    for r in recs:
        rest = _key({k: v for k, v in r["params"].items() if k != "trctl"})
        by_rest.setdefault(rest, {})[bool(r["params"].get("trctl"))] = r
    pairs = [(p[False], p[True]) for p in by_rest.values() if False in p and True in p]
    cmp: dict[str, Any] = {}
    for g in FIG12_GROUPS:
        cmp[g] = {}
        for q in ("load", "torque"):
            a = np.array(vals([p[0] for p in pairs], f"{q}_{g}"), dtype=float)
            b = np.array(vals([p[1] for p in pairs], f"{q}_{g}"), dtype=float)
            cmp[g][q] = paired(a, b)
    return {"label": dict(label), "runs_off": len(off), "runs_on": len(on), "pairs": len(pairs),
            "fig12": fig12, "paired": cmp, "metrics": other}  # fmt: skip


def _ci(d: Mapping[str, Any], scale: float = 1.0, spec: str = ".1f") -> str:
    if d.get("mean") is None:
        return "n/a"
    m = d["mean"] * scale
    if d.get("ci_low") is None:
        return f"{m:{spec}}"
    h = (d["ci_high"] - d["ci_low"]) / 2 * scale
    return f"{m:{spec}} ± {h:{spec}}"


def _p(p: float | None) -> str:
    return "n/a" if p is None else f"{p:.2g}"


def format_summary(s: Mapping[str, Any]) -> str:
    """The summary as text: per group the Fig. 12 table (mean ± 95 % CI half-width) and the paired
    reductions with their p-values, the paper's percentages beside."""
    pf = s["paper_fig12"]
    lines = [f"{s['ok']} ok / {s['failed']} failed of {s['runs']} runs; groups by {s['by'] or '(none)'}; "
             "mean ± 95% CI half-width across runs"]  # fmt: skip
    for g in s["groups"]:
        lab = ", ".join(f"{k}={v}" for k, v in g["label"].items()) or "all runs"
        lines.append("")
        lines.append(f"[{lab}]  TRCTL off {g['runs_off']} runs, on {g['runs_on']}, {g['pairs']} pairs")
        lines.append(f"{'group':<7} {'load off N':>13} {'load on N':>13} {'reduction %':>13} {'p':>7} "
                     f"{'paper':>6} | {'torque off':>12} {'torque on':>12} {'reduction %':>13} {'p':>7} "
                     f"{'paper':>6}")  # fmt: skip
        for grp in FIG12_GROUPS:
            f, c = g["fig12"][grp], g["paired"][grp]
            lines.append(
                f"{grp:<7} {_ci(f['load']['off']):>13} {_ci(f['load']['on']):>13} "
                f"{_ci(c['load']['reduction'], 100):>13} {_p(c['load']['p_ttest']):>7} "
                f"{pf[grp]['load_reduction_pct']:5.1f}% | {_ci(f['torque']['off']):>12} "
                f"{_ci(f['torque']['on']):>12} {_ci(c['torque']['reduction'], 100):>13} "
                f"{_p(c['torque']['p_ttest']):>7} {pf[grp]['torque_reduction_pct']:5.1f}%"
            )
        m = g["metrics"]
        lines.append(
            "  ".join(
                f"{k} off {_ci(m[k]['off'], spec='.3g')} on {_ci(m[k]['on'], spec='.3g')}"
                for k in ("slip_mean", "heading_error_deg", "duration_s", "wheelies")
            )  # fmt: skip
        )
    lines.append("")
    lines.append("reduction: mean over pairs of (off - on) / off; p: paired t-test (Wilcoxon in the JSON)")
    return "\n".join(lines)
