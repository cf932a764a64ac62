"""Benchmark: replay throughput file to file, today's tree beside a baseline revision's, alternated.

Run on demand: ``python benchmarks/bench_replay.py [--baseline REV] [--n 20000] [--repeat 3]``. One
synthetic sensor log (``trctl.analysis.replay.synthetic_sensor_log``, Curiosity) goes, in a fresh
process each time, through ``replay`` in memory, through Parquet in -> ``replay`` -> Parquet out,
and through the ``trctl replay`` command in-process (its crash journal, metadata and summary
included); it prints samples/s for each (medians over ``--repeat`` processes) and the target of
30,000 samples/s file to file. With ``--baseline REV`` the ``src/`` of git revision REV (extracted
with ``git archive`` into a temporary folder) runs the same script, today's and REV's processes
alternating, so load on a shared machine hits both alike; the ratio is printed. The first run of a
revision compiles its numba kernels (a minute); that process is a warm-up and not counted. A
benchmark, not a test: figures depend on the machine and its load (printed).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = 30000.0

_CHILD = r"""
import json, os, sys, tempfile, time
from click.testing import CliRunner
from trctl import RoverGeometry
from trctl.analysis.replay import replay, synthetic_sensor_log
from trctl.cli import main as cli
from trctl.io.logs import read_table, write_table
g = RoverGeometry.preset("curiosity")
n = int(sys.argv[1])
cols = synthetic_sensor_log(g, n=n, seed=0)
replay(synthetic_sensor_log(g, n=100), g)  # the kernels loaded and dispatched once
with tempfile.TemporaryDirectory() as d:
    src = os.path.join(d, "s.parquet")
    write_table(src, cols, topic="sensors")
    t0 = time.perf_counter()
    replay(cols, g)
    t1 = time.perf_counter()
    write_table(os.path.join(d, "o.parquet"), replay(read_table(src).columns, g).columns)
    t2 = time.perf_counter()
    res = CliRunner().invoke(cli, ["replay", src, "--out", os.path.join(d, "c.parquet")])
    t3 = time.perf_counter()
    assert res.exit_code == 0, res.output
print(json.dumps({"memory": n / (t1 - t0), "file": n / (t2 - t1), "command": n / (t3 - t2)}))
"""

_PATHS = {
    "memory": "replay in memory",
    "file": "Parquet in -> replay -> Parquet out",
    "command": "trctl replay in.parquet --out out.parquet",
}


def extract(rev: str, into: Path) -> Path:
    """The ``src/`` folder of git revision ``rev``, extracted into ``into``."""
    tar = into / "src.tar"
    with tar.open("wb") as f:
        subprocess.run(["git", "archive", rev, "src"], cwd=ROOT, stdout=f, check=True)
    with tarfile.open(tar) as t:
        t.extractall(into, filter="data")
    return into / "src"


def run(src: Path, n: int) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(src), OMP_NUM_THREADS="1")
    p = subprocess.run([sys.executable, "-c", _CHILD, str(n)], env=env, capture_output=True, text=True)
    if p.returncode:
        raise SystemExit(f"{src}: the replay process failed:\n{p.stderr[-3000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=20000, help="samples in the log")
    ap.add_argument("--repeat", type=int, default=3, help="processes per tree")
    ap.add_argument("--baseline", metavar="REV", help="also run the src/ of git revision REV")
    a = ap.parse_args()
    la = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{a.n} samples, medians of {a.repeat} fresh processes; {os.cpu_count()} CPUs, load average {la}")
    with tempfile.TemporaryDirectory() as d:
        trees = {"today": ROOT / "src"}
        if a.baseline:
            trees[a.baseline] = extract(a.baseline, Path(d))
        for src in trees.values():
            run(src, 200)  # warm-up: numba's cache for this tree
        got: dict[str, list[dict[str, float]]] = {k: [] for k in trees}
        for i in range(a.repeat):
            order = list(trees) if i % 2 == 0 else list(trees)[::-1]
            for k in order:
                got[k].append(run(trees[k], a.n))
    med = {k: {p: sorted(r[p] for r in rs)[len(rs) // 2] for p in _PATHS} for k, rs in got.items()}
    for p, label in _PATHS.items():
        row = " | ".join(f"{k} {m[p]:9,.0f} samples/s" for k, m in med.items())
        tail = ""
        if a.baseline:
            tail = f" | ratio {med['today'][p] / med[a.baseline][p]:.2f}"
        if p == "file":
            tail += f" (target {TARGET:,.0f}: {'ok' if med['today'][p] >= TARGET else 'MISSED'})"
        print(f"[{label}] {row}{tail}")
    la = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"load average at the end {la}")


if __name__ == "__main__":
    main()
