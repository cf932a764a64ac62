"""Log I/O speed and size for one hour of 8 Hz telemetry (28,800 records of every ``FIELDS`` column).

Run on demand: ``python benchmarks/bench_logs.py [--rows N]``. Prints write/read seconds and file
size per format, each as a ratio to ``numpy.savez`` of the same columns measured in the same run, and
the zstd Parquet size per metre (paper Table 2's Mbit/m) for a run at Curiosity's ~4.5 cm/s.
"""

from __future__ import annotations

import argparse
import os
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


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rows", type=int, default=28_800)
    n = ap.parse_args().rows
    cols = _table(n)
    with tempfile.TemporaryDirectory() as d:
        base = Path(d) / "base.npz"
        w0 = _timed(lambda: np.savez(base, **cols))
        r0 = _timed(lambda: dict(np.load(base)))
        s0 = os.path.getsize(base)
        print(f"{n} rows x {len(cols)} columns; baseline numpy.savez: write {w0:.3f} s, read {r0:.3f} s, "
              f"{s0 / 1e6:.2f} MB")  # fmt: skip
        print(
            f"{'format':>8} {'write s':>9} {'x base':>7} {'read s':>9} {'x base':>7} {'MB':>8} {'x base':>7}"
        )
        for ext in logs.FORMATS:
            p = Path(d) / f"run{ext}"
            w = _timed(lambda p=p: logs.write_table(p, cols))
            r = _timed(lambda p=p: logs.read_table(p))
            s = os.path.getsize(p)
            print(f"{ext:>8} {w:9.3f} {w / w0:7.1f} {r:9.3f} {r / r0:7.1f} {s / 1e6:8.2f} {s / s0:7.2f}")
    dist = float(cols["odometry"][-1] - cols["odometry"][0])
    size = logs.compressed_size(cols)
    print(f"compressed_size {size} B over {dist:.1f} m: {size * 8e-6 / dist:.3f} Mbit/m "
          f"(paper Table 2 flight: 1.2 Mbit/m for its own data product)")  # fmt: skip


if __name__ == "__main__":
    main()
