"""Benchmark: the numerical core (contact_angles + wheel_rates), batch and single-sample.

Run on demand: ``python benchmarks/bench_core.py [--n 1000000]``. Prints batch throughput (samples/s,
one core), single-sample latency, and a naive per-sample loop (the same functions called with N = 1
for each sample) measured in the same run, with ratios. Floors (issue 2): >= 2 M samples/s batch,
<= 50 us per single sample on the 2-core project machine.
"""

from __future__ import annotations

import argparse
import math
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from trctl import DriveCommand, RoverGeometry, RoverState, contact_angles, planar_rates, wheel_rates  # noqa: E402


def make_state(g: RoverGeometry, n: int, psi: np.ndarray, seed: int = 0) -> RoverState:
    rng = np.random.default_rng(seed)
    return RoverState(
        omega=rng.normal(0, 0.003, (n, 3)),
        beta=rng.uniform(-0.15, 0.15, n),
        beta_dot=rng.normal(0, 0.003, n),
        rho=rng.uniform(-0.15, 0.15, (n, 2)),
        rho_dot=rng.normal(0, 0.003, (n, 2)),
        psi=np.broadcast_to(psi, (n, 6)),
    )


def run(g: RoverGeometry, s: RoverState, cmd: DriveCommand) -> np.ndarray:
    ca = contact_angles(g, s, cmd)
    return wheel_rates(g, s, ca.eta, cmd).theta_dot


def best_of(f, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--loop", type=int, default=2000, help="samples in the naive loop")
    ap.add_argument("--rover", default="curiosity")
    args = ap.parse_args()
    g = RoverGeometry.preset(args.rover)
    for label, cmd in (("straight", DriveCommand(math.inf, 1)), ("arc r=5 m", DriveCommand(5.0, 1))):
        psi = planar_rates(g, cmd).psi
        big = make_state(g, args.n, psi)
        t_batch = best_of(lambda big=big, cmd=cmd: run(g, big, cmd), 3)
        singles = [big.take(i) for i in range(args.loop)]
        run(g, singles[0], cmd)
        t_loop = best_of(lambda singles=singles, cmd=cmd: [run(g, s1, cmd) for s1 in singles], 3)
        one = singles[0]
        t_one = best_of(lambda one=one, cmd=cmd: run(g, one, cmd), 200)
        batch_rate = args.n / t_batch
        loop_rate = args.loop / t_loop
        print(f"[{label}] batch: {args.n} samples in {t_batch:.3f} s = {batch_rate / 1e6:.2f} M samples/s"
              f" (floor 2 M/s: {'ok' if batch_rate >= 2e6 else 'MISSED'})")  # fmt: skip
        print(f"[{label}] single sample: {t_one * 1e6:.1f} us (floor 50 us: "
              f"{'ok' if t_one <= 50e-6 else 'MISSED'})")  # fmt: skip
        print(f"[{label}] naive per-sample loop: {loop_rate:.0f} samples/s, {1e6 / loop_rate:.1f} us each;"
              f" batch is {batch_rate / loop_rate:.0f}x the loop")  # fmt: skip


if __name__ == "__main__":
    main()
