"""Beyond the paper (Sec. 7.1): planar vs TRCTL vs torque feedback vs measured velocity, quantified.

Run once (about 15 minutes of compute, 7.5 minutes wall, on 2 shared cores with the defaults)::

    PYTHONPATH=src python scripts/algorithm_study.py [--courses 16] [--runs 3] [--workers 2]

It drives, on the MuJoCo testbed (``scarecrow`` plant, Curiosity geometry), every algorithm of
``ALGORITHMS`` below on

- ``course``: procedural Fig. 9 courses (terrain ``complex-course``, seeds ``0..courses-1``, run index
  = seed), the 10 m arc of ``complex-terrain`` shortened by ``--course-length-scale`` (0.5: 5 m, the
  first half of the tiles), metrics over the tiles (``tile_zone``);
- ``dome`` (``dome-straight``), ``ramp`` (``ramp-9``) and ``wheelie`` (the Fig. 13 case): ``--runs``
  seeded runs each (start pose perturbed, ``trctl.sim.scenarios``);

with the same seeds for every algorithm, so every comparison is paired. Per run: mean and 95th
percentile of the per-sample resultant load (hub load cells, all wheels, N) and of |drive torque|
(N m), mean slip, mean |heading error| of the arcs (deg), drive duration (s), speed ratio (planar
duration / duration, same seed) and wheelie detections. Per case and algorithm: the mean across
courses / runs with its 95 % Student-t interval (``scipy.stats``), and the paired difference against
``adaptive`` (mean, 95 % t interval, paired t-test p). The campaign runner (``trctl campaign``) is not
used: it cannot express the emulated visual odometry (a ``DriveOptions`` field, not a parameter) nor
the per-sample loads the CDFs need.

``tf_unsigned`` (courses only) is an ablation: torque feedback on a plant whose current model drops the
torque's sign (``|tau| / k + I0``, the testbed before the signed current), what the first look at the
algorithm measured.

Outputs: ``OUT/results.json`` (every run's metrics and the summary, strict JSON), a Markdown table on
stdout (``docs/validation.md``), and CDF plots of the per-sample resultant load per algorithm
(``FIG_DIR/algorithm_study_cdf.png``, ``FIG_DIR/algorithm_study_gain_cdf.png``).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

#: label -> (algorithm name of ``trctl.analysis.algorithms``, torque-feedback gain or None, unsigned current)
ALGORITHMS: dict[str, tuple[str, float | None, bool]] = {
    "planar": ("planar", None, False),
    "adaptive": ("adaptive", None, False),
    "tf_resultant": ("torque_feedback", 0.5, False),
    "tf_traction": ("torque_feedback_traction", 0.5, False),
    "tf_resultant_g0.25": ("torque_feedback", 0.25, False),
    "tf_resultant_g1": ("torque_feedback", 1.0, False),
    "tf_resultant_g2": ("torque_feedback", 2.0, False),
    "adaptive+mv": ("adaptive+measured_velocity", None, False),
    "tf_resultant+mv": ("torque_feedback+measured_velocity", 0.5, False),
    "tf_unsigned": ("torque_feedback", 0.5, True),
}
ABLATIONS = {"tf_unsigned": ("course",)}  # label -> the cases it runs on

#: case -> (scenario, length scale key, procedural course?)
CASES = {
    "course": ("complex-terrain", True),
    "dome": ("dome-straight", False),
    "ramp": ("ramp-9", False),
    "wheelie": ("wheelie", False),
}

METRICS = ("load_mean", "load_p95", "torque_mean", "torque_p95", "slip_mean", "heading_error_deg",
           "duration_s", "speed_ratio", "wheelies")  # fmt: skip
PAIRED = ("load_mean", "load_p95", "torque_mean", "torque_p95", "slip_mean", "duration_s")


@dataclass(frozen=True)
class Task:
    case: str
    k: int
    label: str
    length_scale: float


def _unsigned_plant() -> Any:
    """The scarecrow plant with the torque's sign dropped from its current model (the ablation)."""
    from trctl.sim.mujoco import PlantConfig

    @dataclass(frozen=True)
    class UnsignedCurrent(PlantConfig):
        def current(self, torque: np.ndarray) -> np.ndarray:
            return np.abs(super().current(torque))

    base = PlantConfig.preset("scarecrow")
    return UnsignedCurrent(**{f: getattr(base, f) for f in base.__dataclass_fields__})


def run_task(t: Task) -> dict[str, Any]:
    """One drive; its metrics and its per-sample resultant loads (float32, N)."""
    from trctl.analysis.algorithms import algorithm_metrics, algorithm_options
    from trctl.core.geometry import RoverGeometry
    from trctl.sim.scenarios import get, run_scenario

    name, gain, unsigned = ALGORITHMS[t.label]
    g = RoverGeometry.preset("curiosity")
    o = algorithm_options(name)
    p = o.params
    assert p is not None
    if gain is not None:
        p = replace(p, torque_feedback=replace(p.torque_feedback, gain=gain))
    o = replace(o, params=p, vo=replace(o.vo, seed=t.k) if o.vo is not None else None)
    scen, procedural = CASES[t.case]
    sc = get(scen)
    if procedural:
        sc = replace(sc, terrain=("complex-course", {"seed": t.k}))
    t0 = time.perf_counter()
    try:
        r, _ = run_scenario(sc, geom=g, plant=_unsigned_plant() if unsigned else "scarecrow", run=t.k,
                            length_scale=t.length_scale, options=o)  # fmt: skip
    except Exception as e:  # a run that fails is reported, the study goes on
        return {"case": t.case, "k": t.k, "label": t.label, "error": f"{type(e).__name__}: {e}"}
    m = algorithm_metrics(r, g.R_w)
    s = r.samples
    mask = s["driving"] & s["tile_zone"]
    load = np.abs(s["resultant"][mask]).ravel()
    torque = np.abs(s["torque"][mask]).ravel()
    return {
        "case": t.case, "k": t.k, "label": t.label, "wall_s": time.perf_counter() - t0,
        "load_mean": float(load.mean()) if load.size else math.nan,
        "load_p95": float(np.percentile(load, 95)) if load.size else math.nan,
        "torque_mean": float(torque.mean()) if torque.size else math.nan,
        "torque_p95": float(np.percentile(torque, 95)) if torque.size else math.nan,
        "slip_mean": m["slip_mean"], "heading_error_deg": m["heading_error_deg"],
        "duration_s": m["duration_s"], "wheelies": m["wheelies"],
        "loads": load.astype(np.float32),
    }  # fmt: skip


def _finite(xs: list[float]) -> np.ndarray:
    a = np.asarray(xs, dtype=float)
    return a[np.isfinite(a)]


def mean_ci(xs: list[float]) -> dict[str, float | int | None]:
    """Mean and 95 % Student-t half-width of the finite values (``scipy.stats.t``)."""
    from scipy import stats

    a = _finite(xs)
    if a.size == 0:
        return {"n": 0, "mean": None, "hw": None}
    if a.size < 2:
        return {"n": 1, "mean": float(a.mean()), "hw": None}
    hw = float(stats.t.ppf(0.975, a.size - 1) * a.std(ddof=1) / math.sqrt(a.size))
    return {"n": int(a.size), "mean": float(a.mean()), "hw": hw}


def paired(a: list[float], b: list[float]) -> dict[str, float | int | None]:
    """``b - a`` over pairs where both are finite: mean, 95 % t half-width, paired t-test p, and the
    mean relative difference ``(b - a) / a`` (%)."""
    from scipy import stats

    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    d = mean_ci(list(y - x))
    out: dict[str, float | int | None] = {"n": d["n"], "mean": d["mean"], "hw": d["hw"], "p": None}
    if x.size >= 2 and np.any(x != y):
        p = float(stats.ttest_rel(y, x).pvalue)
        out["p"] = p if math.isfinite(p) else None
    nz = x != 0
    out["rel_pct"] = float(np.mean((y[nz] - x[nz]) / x[nz]) * 100) if nz.any() else None
    return out


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per case and algorithm: ``mean_ci`` of every metric and ``paired`` against adaptive."""
    by: dict[tuple[str, str], dict[int, dict[str, Any]]] = {}
    for r in runs:
        if "error" not in r:
            by.setdefault((r["case"], r["label"]), {})[r["k"]] = r
    for (case, _), rs in by.items():  # speed ratio: planar duration / duration, same course or run
        pl = by.get((case, "planar"), {})
        for k, r in rs.items():
            d = pl.get(k, {}).get("duration_s", math.nan)
            r["speed_ratio"] = d / r["duration_s"] if r["duration_s"] > 0 else math.nan
    out: dict[str, Any] = {}
    for case in CASES:
        out[case] = {}
        base = by.get((case, "adaptive"), {})
        for label in ALGORITHMS:
            grp = by.get((case, label))
            if not grp:
                continue
            ks = sorted(grp)
            e: dict[str, Any] = {m: mean_ci([grp[k].get(m, math.nan) for k in ks]) for m in METRICS}
            common = [k for k in ks if k in base]
            e["vs_adaptive"] = {
                m: paired([base[k][m] for k in common], [grp[k][m] for k in common]) for m in PAIRED
            }
            out[case][label] = e
    return out


def _fmt(d: dict[str, Any], spec: str) -> str:
    if d.get("mean") is None:
        return "n/a"
    if d.get("hw") is None:
        return f"{d['mean']:{spec}}"
    return f"{d['mean']:{spec}} ± {d['hw']:{spec}}"


def _fmt_d(d: dict[str, Any], spec: str) -> str:
    if d.get("mean") is None or d.get("n", 0) == 0:
        return "—"
    s = f"{d['mean']:+{spec}}"
    if d.get("hw") is not None:
        s += f" ± {d['hw']:{spec}}"
    if d.get("p") is not None:
        s += f" (p {d['p']:.2g})"
    return s


def markdown(summary: dict[str, Any], meta: dict[str, Any]) -> str:
    """One Markdown table per case: mean ± 95 % CI half-width, and the paired differences vs adaptive."""
    lines = []
    for case, algs in summary.items():
        if not algs:
            continue
        n = max(e["load_mean"]["n"] for e in algs.values())
        lines += [f"**{case}** ({meta['case_note'][case]}; n = {n} per algorithm)", ""]
        lines.append("| algorithm | mean load (N) | Δ vs adaptive (N) | p95 load (N) | Δ vs adaptive (N) | "
                     "mean \\|τ\\| (N m) | Δ vs adaptive (N m) | p95 \\|τ\\| (N m) | slip | "
                     "heading err (°) | duration (s) | speed ratio | wheelies |")  # fmt: skip
        lines.append("|" + "---|" * 13)
        for label, e in algs.items():
            v = e["vs_adaptive"]
            dash = label == "adaptive"

            def d(m: str, spec: str, v: dict[str, Any] = v, dash: bool = dash) -> str:
                return "—" if dash else _fmt_d(v[m], spec)

            lines.append(
                f"| {label} | {_fmt(e['load_mean'], '.1f')} | {d('load_mean', '.1f')} | "
                f"{_fmt(e['load_p95'], '.0f')} | {d('load_p95', '.0f')} | "
                f"{_fmt(e['torque_mean'], '.1f')} | {d('torque_mean', '.1f')} | "
                f"{_fmt(e['torque_p95'], '.0f')} | {_fmt(e['slip_mean'], '.3f')} | "
                f"{_fmt(e['heading_error_deg'], '.2f')} | {_fmt(e['duration_s'], '.1f')} | "
                f"{_fmt(e['speed_ratio'], '.3f')} | {_fmt(e['wheelies'], '.1f')} |"
            )
        lines.append("")
    return "\n".join(lines)


def plot_cdfs(quant: dict[str, list[float]], fig_dir: Path) -> list[Path]:
    """CDFs of the per-sample resultant load, drawn from its quantiles (``"case/label"`` -> the 0, 1,
    ..., 100th percentiles): one panel per case with the main algorithms; and the gain sweep on the
    courses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir.mkdir(parents=True, exist_ok=True)
    main = ["planar", "adaptive", "tf_resultant", "tf_traction", "adaptive+mv", "tf_resultant+mv"]
    style = {"planar": ("0.5", "--"), "adaptive": ("k", "-"), "tf_resultant": ("C3", "-"),
             "tf_traction": ("C0", "-"), "adaptive+mv": ("C2", ":"), "tf_resultant+mv": ("C1", ":"),
             "tf_unsigned": ("C4", "-."), "tf_resultant_g0.25": ("C8", "-"), "tf_resultant_g1": ("C1", "-"),
             "tf_resultant_g2": ("C5", "-")}  # fmt: skip
    out = []

    def curve(ax: Any, key: str, label: str, name: str | None = None) -> float:
        q = quant.get(key)
        if not q:
            return 0.0
        c, ls = style[label]
        ax.plot(q, np.linspace(0.0, 1.0, len(q)), color=c, ls=ls, lw=1.2, label=name or label)
        return float(q[int(0.99 * (len(q) - 1))])

    fig, axs = plt.subplots(2, 2, figsize=(9.0, 6.5))
    for ax, case in zip(axs.ravel(), CASES, strict=True):
        hi = max([curve(ax, f"{case}/{label}", label) for label in main] + [1.0])
        ax.set_xlim(0.0, 1.15 * hi)  # to the 99th percentile: planar's rare spikes would squash the rest
        ax.set_title(case)
        ax.set_xlabel("resultant load per wheel-sample (N)")
        ax.set_ylabel("cumulative fraction")
        ax.grid(alpha=0.3)
    axs[0, 0].legend(fontsize=7, loc="lower right")
    fig.suptitle("Per-sample resultant contact load (scarecrow testbed, Curiosity geometry)")
    fig.tight_layout()
    p = fig_dir / "algorithm_study_cdf.png"
    fig.savefig(p, dpi=80)
    plt.close(fig)
    out.append(p)
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for label in ["adaptive", "tf_resultant_g0.25", "tf_resultant", "tf_resultant_g1", "tf_resultant_g2",
                  "tf_traction", "tf_unsigned"]:  # fmt: skip
        curve(ax, f"course/{label}", label, "tf_resultant_g0.5" if label == "tf_resultant" else label)
    ax.set_xlabel("resultant load per wheel-sample (N)")
    ax.set_ylabel("cumulative fraction")
    ax.set_title("Procedural complex courses: torque-feedback gain sweep")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    p = fig_dir / "algorithm_study_gain_cdf.png"
    fig.savefig(p, dpi=80)
    plt.close(fig)
    out.append(p)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--courses", type=int, default=16, help="procedural course seeds 0..N-1")
    ap.add_argument("--runs", type=int, default=3, help="seeded runs of the dome, ramp and wheelie cases")
    ap.add_argument("--course-length-scale", type=float, default=0.5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--algorithms", default=",".join(ALGORITHMS))
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--out", default="/tmp/algorithm_study")
    ap.add_argument("--fig-dir", default="docs/figures")
    ap.add_argument("--replot", metavar="RESULTS_JSON", help="only redraw the figures and the table of a run")
    a = ap.parse_args()
    if a.replot:
        data = json.loads(Path(a.replot).read_text())
        figs = plot_cdfs(data["load_quantiles"], Path(a.fig_dir))
        print(markdown(data["summary"], data["meta"]))
        print("wrote", ", ".join(map(str, figs)))
        return
    from tqdm import tqdm

    from trctl.io.strict_json import dumps

    labels = [x.strip() for x in a.algorithms.split(",") if x.strip()]
    cases = [x.strip() for x in a.cases.split(",") if x.strip()]
    bad = [x for x in labels if x not in ALGORITHMS] + [x for x in cases if x not in CASES]
    if bad:
        raise SystemExit(
            f"algorithm_study: unknown {bad}; algorithms {list(ALGORITHMS)}, cases {list(CASES)}"
        )
    tasks = []
    for case in cases:
        n = a.courses if CASES[case][1] else a.runs
        ls = a.course_length_scale if CASES[case][1] else 1.0
        for k in range(n):
            for label in labels:
                if label in ABLATIONS and case not in ABLATIONS[label]:
                    continue
                tasks.append(Task(case, k, label, ls))
    t0 = time.perf_counter()
    runs: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=a.workers) as ex:
        futs = [ex.submit(run_task, t) for t in tasks]
        for f in tqdm(as_completed(futs), total=len(futs), desc="drives", unit="run"):
            runs.append(f.result())
    wall = time.perf_counter() - t0
    errors = [r for r in runs if "error" in r]
    loads: dict[tuple[str, str], list[np.ndarray]] = {}
    for r in runs:
        if "loads" in r:
            loads.setdefault((r["case"], r["label"]), []).append(r.pop("loads"))
    pooled = {k: np.concatenate(v) for k, v in loads.items()}
    summary = summarize(runs)
    meta = {
        "plant": "scarecrow", "rover": "curiosity", "courses": a.courses, "runs": a.runs,
        "course_length_scale": a.course_length_scale, "workers": a.workers, "wall_s": wall,
        "compute_s": float(sum(r.get("wall_s", 0.0) for r in runs)), "errors": errors,
        "case_note": {
            "course": f"{a.courses} procedural Fig. 9 courses, {10 * a.course_length_scale:g} m of the "
            "10 m arc",
            "dome": f"dome-straight, {a.runs} runs", "ramp": f"ramp-9, {a.runs} runs",
            "wheelie": f"Fig. 13 wheelie case, {a.runs} runs",
        },
    }  # fmt: skip
    quant = {f"{c}/{lab}": np.quantile(x, np.linspace(0, 1, 101)).tolist() for (c, lab), x in pooled.items()}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(
        dumps(
            {
                "meta": meta,
                "summary": summary,
                "load_quantiles": quant,
                "runs": sorted(runs, key=lambda r: (r["case"], r["label"], r["k"])),
            },
            indent=1,
        )  # fmt: skip
    )
    figs = plot_cdfs(quant, Path(a.fig_dir))
    print(markdown(summary, meta))
    wrote = ", ".join(map(str, [out / "results.json", *figs]))
    print(f"{len(runs)} drives ({len(errors)} failed) in {wall:.0f} s wall, {meta['compute_s']:.0f} s "
          f"compute on {a.workers} workers; wrote {wrote}")  # fmt: skip
    for e in errors:
        print("failed:", json.dumps(e))


if __name__ == "__main__":
    main()
