"""Log I/O speed and size for one hour of 8 Hz telemetry (28,800 records of every ``FIELDS`` column).

Run on demand: ``python benchmarks/bench_logs.py [--rows N] [--repeat K] [--baseline REV]``. Prints
write/read seconds (best of K), write rows/s by wall-clock and by CPU time (``process_time``, which a
busy shared machine distorts least) and file size per format, as ratios to ``numpy.savez`` of the same
columns measured in the same run (the write ratio on CPU time); ``--baseline REV`` also times
``trctl/io/logs.py`` of git revision REV (e.g. ``main``) on the same columns, same run (the MCAP
writer before the CDR encoding wrote one JSON text per row). Then the streaming ``TelemetryWriter``
(one record per call, as replay feeds it, and whole blocks) and the zstd Parquet size per metre
(paper Table 2's Mbit/m) for a run at Curiosity's ~4.5 cm/s.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from trctl.io import logs
from trctl.io import telemetry as tl


def _table(n: int) -> dict[str, np.ndarray]:
    """Plausible telemetry: smooth signals with sensor noise, sparse flags."""
    rng = np.random.default_rng(0)
    t = np.arange(n) / 8.0
    cols = tl.empty_columns(n)
    for f in tl.FIELDS:
        if f.dtype == "float64":
            cols[f.name] = np.sin(t / rng.uniform(5, 60)) * rng.uniform(0.01, 1) + rng.normal(0, 1e-3, n)
        elif f.dtype == "bool":
            cols[f.name] = rng.random(n) < 0.01
    cols["time"] = t
    cols["odometry"] = 0.045 * t
    cols["step_id"] = (cols["odometry"] // 1.0).astype(np.int64)
    cols["limiting_wheel"] = rng.integers(0, 6, n)
    return cols


_CPU: list[float] = []  # the CPU seconds of the last _best, beside its wall-clock seconds


def _best(fn, repeat: int) -> float:
    """Best wall-clock seconds of ``repeat`` runs; the best CPU seconds (``time.process_time``: the
    figure that a machine shared with other jobs distorts least) go to ``_CPU``."""
    best, cpu = np.inf, np.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        best, cpu = min(best, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
    _CPU[:] = [cpu]
    return float(best)


def baseline_module(rev: str):
    """``trctl/io/logs.py`` as of git revision ``rev``, imported as a module of ``trctl.io``."""
    root = Path(__file__).resolve().parents[1]
    git = ["git", "show", f"{rev}:src/trctl/io/logs.py"]
    src = subprocess.run(git, cwd=root, capture_output=True, text=True, check=True).stdout
    fd, path = tempfile.mkstemp(suffix="_logs.py")
    with os.fdopen(fd, "w") as f:
        f.write(src)
    name = "trctl.io._baseline_logs"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules[name] = mod
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    os.unlink(path)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rows", type=int, default=28_800)
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    ap.add_argument("--baseline", metavar="REV", help="also time trctl/io/logs.py of git revision REV")
    args = ap.parse_args()
    n, k = args.rows, args.repeat
    cols = _table(n)
    base_mod = baseline_module(args.baseline) if args.baseline else None
    with tempfile.TemporaryDirectory() as d:
        base = Path(d) / "base.npz"
        w0 = _best(lambda: np.savez(base, **cols), k)
        r0 = _best(lambda: dict(np.load(base)), k)
        s0 = os.path.getsize(base)
        print(f"{n} rows x {len(cols)} columns, best of {k}; baseline numpy.savez: write {w0:.3f} s "
              f"({n / w0:,.0f} rows/s), read {r0:.3f} s, {s0 / 1e6:.2f} MB")  # fmt: skip
        c0 = _best(lambda: np.savez(base, **cols), k) and _CPU[0]
        print(f"{'format':>18} {'write s':>8} {'rows/s':>9} {'CPU rows/s':>11} {'x base':>7} {'read s':>8} "
              f"{'x base':>7} {'MB':>7} {'x base':>7}")  # fmt: skip
        mods = [("", logs)] + ([(f" ({args.baseline})", base_mod)] if base_mod else [])
        for ext in logs.FORMATS:
            for tag, mod in mods:
                p = Path(d) / f"run{ext}"
                w = _best(lambda p=p, mod=mod: mod.write_table(p, cols), k)
                wc = _CPU[0]
                r = _best(lambda p=p, mod=mod: mod.read_table(p), k)
                s = os.path.getsize(p)
                print(f"{ext + tag:>18} {w:8.3f} {n / w:9,.0f} {n / wc:11,.0f} {wc / c0:7.1f} {r:8.3f} "
                      f"{r / r0:7.1f} {s / 1e6:7.2f} {s / s0:7.2f}")  # fmt: skip
        recs = [{name: a[i].item() for name, a in cols.items()} for i in range(min(n, 20_000))]
        for ext in (".mcap", ".parquet"):
            p = Path(d) / f"stream{ext}"

            def per_record(p=p) -> None:
                p.unlink(missing_ok=True)
                with logs.TelemetryWriter(p) as tw:
                    for r in recs:
                        tw.write(r)

            def blocks(p=p) -> None:
                p.unlink(missing_ok=True)
                with logs.TelemetryWriter(p) as tw:
                    for s in range(0, n, 800):
                        tw.write({name: a[s : s + 800] for name, a in cols.items()})

            wr = _best(per_record, k)
            wrc = _CPU[0]
            wb = _best(blocks, k)
            wbc = _CPU[0]
            print(f"TelemetryWriter{ext}: {len(recs) / wr:,.0f} records/s ({len(recs) / wrc:,.0f} CPU) "
                  f"one record a call, {n / wb:,.0f} rows/s ({n / wbc:,.0f}) in blocks of 800 (a flush "
                  f"and fsync a second)")  # fmt: skip
    dist = float(cols["odometry"][-1] - cols["odometry"][0])
    size = logs.compressed_size(cols)
    print(f"compressed_size {size} B over {dist:.1f} m: {size * 8e-6 / dist:.3f} Mbit/m "
          f"(paper Table 2 flight: 1.2 Mbit/m for its own data product)")  # fmt: skip


if __name__ == "__main__":
    main()
