"""``trctl trend`` at scale: 1,000 drive files of 1,000 rows each (~1 M rows of every telemetry column).

Run on demand: ``python benchmarks/bench_trend.py [--files 1000] [--rows 1000] [--keep DIR]``. Writes
the drives as zstd Parquet (500 before, 500 after; 10 steps of 90 rows per drive), then in a fresh
process pinned to one core times (a) the baseline: ``read_table`` of every file (the columns trend
reads) and nothing else, and
(b) ``trend`` (tables and JSON), printing wall and CPU seconds (CPU time is the fair figure on a
loaded shared machine), rows/s, peak RSS and the ratios to the baseline.
Targets: tables + JSON <= 30 s on one core, <= 2 GB. Figures and the HTML report are timed separately
afterwards in the same process.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET_S, TARGET_MB = 30.0, 2048.0


def _drive(rng: np.random.Generator, rows: int, level: float) -> dict[str, np.ndarray]:
    from trctl.io import telemetry as tl

    c = tl.empty_columns(rows)
    t = np.arange(rows) / 8.0
    for f in tl.FIELDS:
        if f.dtype == "float64":
            c[f.name] = np.sin(t / rng.uniform(5, 60)) * rng.uniform(0.01, 0.3) + rng.normal(0, 1e-3, rows)
        elif f.dtype == "bool":
            c[f.name] = rng.random(rows) < 0.01
    c["time"] = t
    sid = np.arange(rows) // 100
    c["step_id"] = np.where(np.arange(rows) % 100 < 90, sid, -1).astype(np.int64)
    c["cmd_radius"] = np.where(sid % 5 == 4, 0.0, np.where(sid % 3 == 1, 8.0, np.inf))
    c["cmd_direction"] = np.where(sid % 7 == 3, -1, 1).astype(np.int64)
    c["odometry"] = np.cumsum(np.where(c["step_id"] >= 0, 0.005, 0.0))
    c["f_trctl_active"] = c["step_id"] >= 0
    for s in tl.SUFFIXES:
        c[f"current_{s}"] = level + 0.1 * rng.standard_normal(rows)
        c[f"f_wheel_rate_ack_{s}"] = np.full(rows, 4.0)
        c[f"f_wheel_rate_cmd_{s}"] = 4.0 * rng.uniform(0.7, 1.0, rows)
    c["sim_x"], c["sim_y"], c["sim_z"] = np.cumsum(np.full(rows, 0.0048)), np.zeros(rows), -t * 1e-3
    return c


def write_drives(root: Path, files: int, rows: int) -> tuple[Path, Path]:
    from trctl.io.logs import write_table

    b, a = root / "before", root / "after"
    if len(list(b.glob("*.parquet"))) + len(list(a.glob("*.parquet"))) == files:
        return b, a
    b.mkdir(parents=True, exist_ok=True)
    a.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    for i in range(files):
        d, level = (b, 0.40) if i % 2 == 0 else (a, 0.35)
        write_table(d / f"drive{i:05d}.parquet", _drive(rng, rows, level))
    return b, a


def _child(b: str, a: str, out: str) -> None:
    """One core: baseline read, then trend (tables + JSON), then figures and report."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    import pyarrow as pa

    pa.set_cpu_count(1)
    pa.set_io_thread_count(1)
    from trctl.analysis.trend import TREND_COLUMNS, expand_inputs, trend
    from trctl.io.logs import read_table

    files = expand_inputs([b, a])[0]
    t0, c0 = time.perf_counter(), time.process_time()
    rows = 0
    for f in files:  # the I/O floor: the columns trend reads, nothing computed
        rows += len(read_table(f, columns=TREND_COLUMNS).columns["time"])
    t_read, c_read = time.perf_counter() - t0, time.process_time() - c0
    t0, c0 = time.perf_counter(), time.process_time()
    res = trend([b], [a])
    text = json.dumps(res.json, allow_nan=False)
    t_trend, c_trend = time.perf_counter() - t0, time.process_time() - c0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    from trctl.analysis.report import trend_report
    from trctl.analysis.trend_figures import write_figures

    t0 = time.perf_counter()
    figs = write_figures(res)
    t_fig = time.perf_counter() - t0
    t0 = time.perf_counter()
    page = trend_report(res, figs)
    t_rep = time.perf_counter() - t0
    Path(out).write_text(json.dumps({"files": len(files), "rows": rows, "read_s": t_read, "trend_s": t_trend,
                                     "read_cpu_s": c_read, "trend_cpu_s": c_trend, "load": os.getloadavg()[0],
                                     "peak_rss_mb": rss, "json_bytes": len(text), "figures_s": t_fig,
                                     "report_s": t_rep, "report_bytes": len(page)}))  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=1000)
    ap.add_argument("--rows", type=int, default=1000)
    ap.add_argument("--keep", type=Path, default=None, help="keep the drives in this folder (reused)")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        _child(*a.child)
        return
    with tempfile.TemporaryDirectory() as tmp:
        root = a.keep or Path(tmp)
        t0 = time.perf_counter()
        b, af = write_drives(root, a.files, a.rows)
        print(
            f"drives: {a.files} files x {a.rows} rows in {root} ({time.perf_counter() - t0:.1f} s to write)"
        )
        out = Path(tmp) / "result.json"
        subprocess.run([sys.executable, __file__, "--child", str(b), str(af), str(out)], check=True)
        r = json.loads(out.read_text())
    rate = r["rows"] / r["trend_s"]
    base = f"{r['read_s']:.2f} s ({r['rows'] / r['read_s']:,.0f} rows/s)"
    print(f"baseline read_table of every file (trend's columns): {base}")
    ratio = r["trend_s"] / r["read_s"]
    print(f"trend tables + JSON: {r['trend_s']:.2f} s ({rate:,.0f} rows/s), {ratio:.2f}x the baseline;"
          f" peak RSS {r['peak_rss_mb']:.0f} MB; JSON {r['json_bytes']:,} B")  # fmt: skip
    cpu_ratio = r["trend_cpu_s"] / r["read_cpu_s"]
    print(f"CPU time (one core): baseline {r['read_cpu_s']:.2f} s, trend {r['trend_cpu_s']:.2f} s "
          f"({cpu_ratio:.2f}x); load average {r['load']:.1f} during the run")  # fmt: skip
    ok_t, ok_m = r["trend_s"] <= TARGET_S, r["peak_rss_mb"] <= TARGET_MB
    verdict = {True: "met", False: "MISSED"}
    ok_c = r["trend_cpu_s"] <= TARGET_S
    mem = f"<= {TARGET_MB:.0f} MB: {verdict[ok_m]}"
    print(f"target <= {TARGET_S:.0f} s: wall {verdict[ok_t]}, CPU {verdict[ok_c]}; {mem}")
    rep = f"{r['report_s']:.2f} s, {r['report_bytes']:,} B"
    print(f"figures (9 PNG): {r['figures_s']:.2f} s; HTML report: {rep}")


if __name__ == "__main__":
    main()
