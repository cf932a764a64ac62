"""Settled poses per second of the 3D kinematic simulator on one core (issue 3 floor: 2,000/s).

Run: ``python benchmarks/bench_settle.py``. The baseline, measured in the same run, is the plain
sequential scheme (every pose solved alone, warm-started from the previous one), against the batched
solver that ``trctl.sim.settle.settle`` uses (coarse batch + interpolated fine batch).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from trctl import DriveCommand, RoverGeometry, planar_rates  # noqa: E402
from trctl import terrain as T  # noqa: E402
from trctl.sim import settle as S  # noqa: E402
from trctl.sim.kinematic import simulate  # noqa: E402


def sequential(g, t, x, y, yaw, psi):
    rig = S.Rig.of(g, psi)
    pb = S._Problem(rig, t, x, y, yaw)
    q = S._initial_guess(pb.sub(np.arange(1)), rig)
    for i in range(x.size):
        q, _, _, _ = S._newton(pb.sub(np.array([i])), q, None, 40)


def main() -> None:
    g = RoverGeometry.preset("curiosity")
    cases = [
        ("flat", T.make("flat", geom=g)),
        ("dome RF", T.make("dome", geom=g)),
        ("bump RF", T.make("bump", geom=g, wheel="RF")),
        ("complex", T.make("complex", geom=g)),
    ]
    n = 4000  # 4 m at 1 mm
    print(
        f"{'terrain':10s} {'batched poses/s':>16s} {'sequential poses/s':>19s} {'ratio':>7s}"
        f" {'simulate() samples/s':>21s}"
    )
    for name, t in cases:
        x = np.linspace(0.0, 4.0, n)
        y = np.zeros(n)
        yaw = np.zeros(n)
        psi = np.zeros(6)
        t0 = time.perf_counter()
        res = S.settle(g, t, psi, x, y, yaw)
        tb = time.perf_counter() - t0
        m = 400  # the sequential baseline is slow: time a 40 cm stretch
        t0 = time.perf_counter()
        sequential(g, t, x[:m], y[:m], yaw[:m], psi)
        ts = (time.perf_counter() - t0) / m * n
        t0 = time.perf_counter()
        run = simulate(g, t, DriveCommand(math.inf, 1), distance=4.0, spacing=1e-3)
        tf = time.perf_counter() - t0
        ok = "" if res.converged.all() else f"  ({(~res.converged).sum()} poses not converged)"
        print(f"{name:10s} {n / tb:16.0f} {n / ts:19.0f} {ts / tb:7.1f} {run.n / tf:21.0f}{ok}")
    p = planar_rates(g, DriveCommand(6.0, 1))
    t = T.make("dome", geom=g)
    t0 = time.perf_counter()
    run = simulate(g, t, DriveCommand(6.0, 1), distance=4.0)
    print(
        f"arc r=6 m over the dome: {run.n / (time.perf_counter() - t0):.0f} samples/s"
        f" (psi {np.degrees(p.psi).round(1)} deg)"
    )


if __name__ == "__main__":
    main()
