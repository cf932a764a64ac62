"""Physics testbed speed: simulated seconds per wall second on one core (issue 5; floor 50x).

Runs the complex-terrain drive (a shortened arc by default; ``--full`` for the 10 m course) with TRCTL
off and on, whole scenarios (model build, settling, the controller at 8 Hz, sampling at 16 Hz, decode),
and, as the baseline measured in the same run, the bare physics (``mujoco.mj_step`` with no control
loop, no sensing and no rolling-resistance refresh) over the same simulated time, so the loop's
overhead shows as a ratio.

    python benchmarks/bench_physics.py [--full]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from trctl import RoverGeometry  # noqa: E402
from trctl.sim.physics import Plant, PlantConfig, patches_from_terrain  # noqa: E402
from trctl.sim.scenarios import run_scenario  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--full", action="store_true", help="the full 10 m course")
    a = ap.parse_args()
    scale = 1.0 if a.full else 0.3
    run_scenario("flat-straight", length_scale=0.05)  # warm imports and the core's JIT
    rows = []
    for on in (False, True):
        t = time.perf_counter()
        r, p = run_scenario("complex-terrain", trctl=on, length_scale=scale)
        wall = time.perf_counter() - t
        rows.append((f"drive, TRCTL {'on ' if on else 'off'}", p.time, wall))
    # baseline: bare physics over the same simulated time, rover driving straight at the cap
    from trctl import terrain as T

    g = RoverGeometry.preset("curiosity")
    terr = T.make("complex", g)
    p = Plant(g, PlantConfig(), patches_from_terrain(terr), terrain=terr)
    p.place()
    p.settle(2.0)
    p.command(np.full(6, g.theta_dot_max), np.zeros(6))
    n = int(rows[0][1] / p.cfg.timestep)
    import mujoco

    t = time.perf_counter()
    mujoco.mj_step(p.model, p.data, nstep=n)  # no rolling-resistance refresh, no sensing, no control
    rows.append(("bare mj_step (baseline)", n * p.cfg.timestep, time.perf_counter() - t))
    base = rows[-1][1] / rows[-1][2]
    print(f"complex-terrain, length scale {scale}, timestep {p.cfg.timestep * 1e3:.2f} ms, one core")
    for name, sim, wall in rows:
        rt = sim / wall
        print(f"{name:<26} {sim:7.1f} s sim {wall:6.2f} s wall {rt:6.1f}x real time "
              f"({rt / base:.2f} of baseline) {'OK' if rt >= 50 else 'BELOW 50x FLOOR'}")  # fmt: skip


if __name__ == "__main__":
    main()
