"""Benchmark: ``Controller.step`` latency per 8 Hz cycle and ``trctl replay`` throughput.

Run on demand: ``python benchmarks/bench_controller.py [--n 4000]``. For three scenarios (flat
straight; an arc with suspension motion, the typical case; an inconsistent state where no candidate
stays within the cap, the worst case: all six candidates evaluated and rates scaled) it prints the
median and 99th-percentile latency of one ``step`` for each kernel, with the ``core`` kernel (the
public ``contact_angles`` + ``wheel_rates`` at N = 1) as the baseline measured in the same run, and
the ratio. Then replay throughput in samples/s (in memory, and through a Parquet file). Floor (issue
4): <= 100 us per cycle on the 2-core project machine.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from trctl import RoverGeometry, planar_rates  # noqa: E402
from trctl.controller import Controller, ControllerSample, DriveStep  # noqa: E402
from trctl.logs import read_table, write_table  # noqa: E402
from trctl.replay import replay, synthetic_sensor_log  # noqa: E402


def samples(g: RoverGeometry, scenario: str, n: int) -> list[ControllerSample]:
    rng = np.random.default_rng(1)
    step = DriveStep.arc(1e4, 0.0 if scenario == "flat straight" else 2e3)
    p = planar_rates(g, step.command())
    t = np.arange(n) * 0.125
    out = []
    for k in range(n):
        if scenario == "flat straight":
            kw = dict(omega=(0.0, 0.0, 0.0), beta=0.0, rho=(0.0, 0.0))
        elif scenario == "arc, suspension moving":
            tk = t[k]
            om = (0.002 * math.sin(0.3 * tk), 0.003 * math.cos(0.2 * tk), p.omega_z)
            rho = (0.08 * math.sin(0.4 * tk), 0.06 * math.cos(0.3 * tk))
            kw = dict(omega=om, beta=0.05 * math.sin(0.25 * tk), rho=rho)
        else:
            kw = dict(omega=(0.05, 0.08, p.omega_z), beta=0.2 + 0.01 * rng.normal(), rho=(0.3, -0.3),
                      beta_dot=0.08, rho_dot=(0.1, -0.1))  # fmt: skip
        out.append(ControllerSample(time=t[k], steer=tuple(p.psi), current=(0.3,) * 6, step=step, **kw))
    return out


def latencies(c: Controller, ss: list[ControllerSample]) -> np.ndarray:
    for s in ss[:50]:  # warm-up (numba dispatch, caches)
        c.step(s)
    c.reset()
    lat = np.empty(len(ss))
    clock = time.perf_counter
    for i, s in enumerate(ss):
        t0 = clock()
        c.step(s)
        lat[i] = clock() - t0
    return lat * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=4000, help="cycles per scenario and kernel")
    ap.add_argument("--replay-n", type=int, default=20000, help="samples in the replay log")
    ap.add_argument("--rover", default="curiosity")
    args = ap.parse_args()
    g = RoverGeometry.preset(args.rover)
    kernels = ["numba", "python", "core"]
    print(f"rover {g.name}; {args.n} cycles per scenario; latency of Controller.step in us (median / p99)")
    for scen in ("flat straight", "arc, suspension moving", "inconsistent state (worst case)"):
        ss = samples(g, scen, args.n)
        res = {k: latencies(Controller(g, kernel=k), ss if k != "core" else ss[: max(500, args.n // 8)])
               for k in kernels}  # fmt: skip
        base = float(np.median(res["core"]))
        for k in kernels:
            med, p99 = float(np.median(res[k])), float(np.percentile(res[k], 99))
            tag = "" if k == "core" else f"  {base / med:5.1f}x faster than core"
            floor = "ok" if med <= 100 else "MISSED"
            print(f"[{scen}] {k:>6}: {med:7.1f} / {p99:7.1f} us (floor 100 us: {floor}){tag}")
    cols = synthetic_sensor_log(g, n=args.replay_n, seed=0)
    replay(synthetic_sensor_log(g, n=100), g)  # warm-up
    t0 = time.perf_counter()
    r = replay(cols, g)
    t_mem = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        src, out = os.path.join(d, "s.parquet"), os.path.join(d, "t.parquet")
        write_table(src, cols, topic="sensors")
        t0 = time.perf_counter()
        rr = replay(read_table(src).columns, g)
        write_table(out, rr.columns)
        t_file = time.perf_counter() - t0
    n = r.n_samples
    print(f"[replay] {n} samples: in memory {n / t_mem:,.0f} samples/s (controller loop alone "
          f"{n / r.seconds:,.0f}/s); Parquet in -> Parquet out {n / t_file:,.0f} samples/s; "
          f"{n / t_mem / 8:,.0f}x real time at 8 Hz")  # fmt: skip


if __name__ == "__main__":
    main()
