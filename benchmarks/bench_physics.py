"""Physics testbed speed: simulated seconds per wall second on one core (issue 5; floor 50x).

Runs the complex-terrain drive (a shortened arc by default; ``--full`` for the 10 m course) with TRCTL
off and on, whole scenarios (model build, settling, the controller at 8 Hz, sampling at 16 Hz, decode),
and, as the baseline measured in the same run, the bare physics (``mujoco.mj_step`` with no control
loop, no sensing and no rolling-resistance refresh) over the same simulated time, so the loop's
overhead shows as a ratio.

Then the profile scenarios (ramp, speed bump, sand dune; floor 20x): each whole scenario on the box-chain
ground, and bare ``mj_step`` over ``--bare`` s of driving across the feature on the box chain and, as the
baseline, on the 2 cm height field these terrains used to be (``patches_from_terrain(profile_boxes=False)``).

    python benchmarks/bench_physics.py [--full] [--bare SECONDS]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from trctl import RoverGeometry  # noqa: E402
from trctl.sim.mujoco import Plant, PlantConfig, patches_from_terrain  # noqa: E402
from trctl.sim.scenarios import run_scenario  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--full", action="store_true", help="the full 10 m course")
    ap.add_argument("--bare", type=float, default=8.0, help="bare-physics seconds per profile build")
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
    profiles(g, a.bare)


def profiles(g: RoverGeometry, bare_s: float) -> None:
    """Ramp, bump and dune: whole scenarios, and bare physics on the box chain against the height field."""
    import mujoco

    from trctl.sim.scenarios import get

    print(f"\nprofile scenarios (floor 20x); bare physics over {bare_s:.0f} s driving across the feature")
    for name in ("ramp-9", "ramp-9-backward", "speed-bump", "sand-dune"):
        t = time.perf_counter()
        r, p = run_scenario(name)
        wall = time.perf_counter() - t
        rt = p.time / wall
        print(f"{name:<16} scenario {p.time:6.1f} s sim {wall:6.2f} s wall {rt:6.1f}x "
              f"{'OK' if rt >= 20 else 'BELOW 20x FLOOR'}")  # fmt: skip
        terr = get(name).make_terrain(g)
        sign = -1.0 if name.endswith("backward") else 1.0
        start = terr.base.start if hasattr(terr, "base") else terr.start
        # front (or rear, backward) wheels at the foot of the feature
        x0 = start - 1.3 if sign > 0 else start + 4.8 + 1.2
        speed = {}
        for boxes in (False, True):
            q = Plant(g, PlantConfig(), patches_from_terrain(terr, profile_boxes=boxes), terrain=terr)
            q.place(x0)
            q.settle(0.5)
            q.command(np.full(6, sign * g.theta_dot_max), np.zeros(6))
            n = int(bare_s / q.cfg.timestep)
            t = time.perf_counter()
            mujoco.mj_step(q.model, q.data, nstep=n)
            speed[boxes] = n * q.cfg.timestep / (time.perf_counter() - t)
            kind = "box chain   " if boxes else "height field"
            print(f"  bare mj_step, {kind} {speed[boxes]:7.1f}x real time, ncon {q.data.ncon}")
        print(f"  speed-up of the box chain over the height field: {speed[True] / speed[False]:.0f}x")


if __name__ == "__main__":
    main()
