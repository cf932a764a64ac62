"""Benchmark: campaign throughput (runs/minute) with 1 and 2 workers, and the campaign's overhead per run.

Run on demand: ``python benchmarks/bench_campaign.py [--runs 8] [--length-scale 1.0]``. The workload
is ``--runs`` complex-terrain runs over procedural courses (``complex-course``, seeds 0..runs-1,
TRCTL on), the run the Fig. 12 study repeats. Measured in the same process, one after the other:

1. the baseline: the same runs called in-process, one by one (``trctl.sim.scenarios.run_scenario``);
2. ``run_campaign`` with 1 worker (a fresh output folder): wall time includes the worker's start, the
   metrics, the telemetry shipped back and written, the records and the index;
3. ``run_campaign`` with 2 workers.

It prints runs/minute of each, the 2-worker speed-up (target >= 1.6x on the 2-core project machine;
two CPU-bound processes there measure about 1.75x) and the campaign's overhead per run against the
baseline ((campaign 1 worker - baseline) / runs, as a fraction of a baseline run; target <= 5 %), split
into the part spent in the worker around the run (metrics, telemetry encoding; from the records'
``wall_s``) and the rest (the worker's start and imports, transfer, files, index), and checks the three
give the same metrics. The load average is printed: on a shared machine other jobs
take cores from the 2-worker case first.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from trctl.analysis.campaign import expand, read_index, run_campaign  # noqa: E402
from trctl.analysis.campaign.runner import run_metrics  # noqa: E402
from trctl.core.geometry import RoverGeometry  # noqa: E402
from trctl.sim.scenarios import get, run_scenario  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--length-scale", type=float, default=1.0)
    a = ap.parse_args()
    data = {
        "base": {"scenario": "complex-terrain", "terrain": {"name": "complex-course"},
                 "length_scale": a.length_scale},
        "grid": {"terrain": {"seed": {"start": 0, "stop": a.runs}}},
    }  # fmt: skip
    _, runs = expand(data)
    print(f"load average {os.getloadavg()[0]:.2f} (cores {os.cpu_count()}); {a.runs} runs, "
          f"length scale {a.length_scale}")  # fmt: skip

    g = RoverGeometry.preset("curiosity")
    t_base = 0.0
    base_metrics = {}
    for r in runs:
        sc = replace(get("complex-terrain"), terrain=("complex-course", {"seed": r.params["terrain.seed"]}))
        t0 = time.perf_counter()
        res, _ = run_scenario(sc, geom=g, run=0, length_scale=a.length_scale)
        t_base += time.perf_counter() - t0
        base_metrics[r.run_id] = run_metrics(res, g.R_w)

    walls: dict[int, float] = {}
    in_worker: dict[int, float] = {}
    metrics = {}
    for w in (1, 2):
        with tempfile.TemporaryDirectory(prefix="bench-campaign-") as d:
            t0 = time.perf_counter()
            run_campaign(runs, Path(d), workers=w, progress=False)
            walls[w] = time.perf_counter() - t0
            recs = read_index(d)
            metrics[w] = {x["run_id"]: x["metrics"] for x in recs}
            in_worker[w] = sum(float(x["wall_s"]) for x in recs)
    n = len(runs)
    print(f"in-process run_scenario  {t_base:7.2f} s  {60 * n / t_base:6.1f} runs/min  (baseline)")
    for w in (1, 2):
        print(f"campaign, {w} worker(s)    {walls[w]:7.2f} s  {60 * n / walls[w]:6.1f} runs/min")
    speedup = walls[1] / walls[2]
    over = (walls[1] - t_base) / n / (t_base / n)
    print(f"2 workers / 1 worker: {speedup:.2f}x (target >= 1.6x)  {'PASS' if speedup >= 1.6 else 'MISS'}")
    print(f"campaign overhead per run: {1e3 * (walls[1] - t_base) / n:.0f} ms = {100 * over:.1f} % of a run "
          f"(target <= 5 %)  {'PASS' if over <= 0.05 else 'MISS'}")  # fmt: skip
    print(f"  of which in the worker per run (run + metrics + telemetry encoding): "
          f"{1e3 * (in_worker[1] - t_base) / n:.0f} ms; outside (worker start, transfer, files, index): "
          f"{1e3 * (walls[1] - in_worker[1]) / n:.0f} ms")  # fmt: skip
    same = metrics[1] == metrics[2] == base_metrics
    print(f"metrics identical in-process, 1 and 2 workers: {same}")
    print(f"load average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
