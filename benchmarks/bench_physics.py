"""Physics testbed speed: simulated seconds per wall second on one core (issue 5; floor 50x, target 100x).

Runs the complex-terrain drive (a shortened arc by default; ``--full`` for the 10 m course) with TRCTL
off and on, whole scenarios (model build, settling, the controller at 8 Hz, sampling at 16 Hz, decode),
and, as the baseline measured in the same run, the bare physics (``mujoco.mj_step`` with no control
loop, no sensing and no rolling-resistance refresh) over the same simulated time. Each drive also
times what it spends inside ``mujoco.mj_step`` and inside ``Controller.step``: the loop's share is the
whole drive less the time inside ``mj_step``, as a fraction of the whole (target below 15%); the
controller's part of it is printed beside, the rest is the loop's own plumbing (sensing, sampling,
rolling resistance, commands, setup and decode). Load averages and CPU time are printed with the wall
times (a shared machine: compare ratios measured in the same run).

``--baseline REV`` also times the whole package of git revision REV (``src/`` at REV, in a child process
like today's), alternated run by run with today's, so the before/after ratio comes from one run.

Then the profile scenarios (ramp, speed bump, sand dune; floor 20x): each whole scenario on the box-chain
ground, and bare ``mj_step`` over ``--bare`` s of driving across the feature on the box chain and, as the
baseline, on the 2 cm height field these terrains used to be (``patches_from_terrain(profile_boxes=False)``).

    python benchmarks/bench_physics.py [--full] [--repeat K] [--baseline REV] [--bare SECONDS] [--no-profiles]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import trctl  # noqa: E402
from trctl import RoverGeometry  # noqa: E402
from trctl.sim.mujoco import Plant, PlantConfig, patches_from_terrain  # noqa: E402
from trctl.sim.scenarios import run_scenario  # noqa: E402

MODES = (False, True)


def load() -> str:
    return "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def measure(on: bool, scale: float) -> dict[str, float]:
    """One whole complex-terrain scenario: simulated s, wall and CPU s, s inside ``mj_step`` and inside
    ``Controller.step`` (both timed by wrapping them; the wrappers cost about a microsecond a call)."""
    import mujoco

    from trctl.control.controller import Controller

    spent = {"mj": 0.0, "ctrl": 0.0}
    mj_step, ctrl_step = mujoco.mj_step, Controller.step

    def timed_mj(m, d, nstep=1):
        t0 = time.perf_counter()
        mj_step(m, d, nstep=nstep)
        spent["mj"] += time.perf_counter() - t0

    def timed_ctrl(self, sample):
        t0 = time.perf_counter()
        out = ctrl_step(self, sample)
        spent["ctrl"] += time.perf_counter() - t0
        return out

    mujoco.mj_step, Controller.step = timed_mj, timed_ctrl  # type: ignore[method-assign]
    try:
        t, c = time.perf_counter(), time.process_time()
        _, p = run_scenario("complex-terrain", trctl=on, length_scale=scale)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
    finally:
        mujoco.mj_step, Controller.step = mj_step, ctrl_step  # type: ignore[method-assign]
    return {"sim": p.time, "wall": wall, "cpu": cpu, "mj": spent["mj"], "ctrl": spent["ctrl"],
            "steps": round(p.time / p.cfg.timestep)}  # fmt: skip


def child(scale: float, modes: list[bool]) -> None:
    """``--child``: warm up, then one ``measure`` per mode, as JSON on stdout."""
    run_scenario("flat-straight", length_scale=0.05)  # warm imports and the JIT-compiled kernels
    print(json.dumps([measure(on, scale) for on in modes]))


def in_child(src: Path, scale: float, on: bool) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, __file__, "--child", "--scale", str(scale), "--modes", "on" if on else "off"]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])[0]


def checkout(rev: str) -> Path:
    """``src/`` of git revision ``rev`` in a temporary directory."""
    root = Path(__file__).resolve().parents[1]
    tmp = Path(tempfile.mkdtemp(prefix="trctl_physics_baseline_"))
    tar = subprocess.run(["git", "-C", str(root), "archive", rev, "src"], capture_output=True, check=True)
    with tarfile.open(fileobj=__import__("io").BytesIO(tar.stdout)) as tf:
        tf.extractall(tmp, filter="data")
    return tmp / "src"


def row(name: str, r: dict[str, float], base_rt: float) -> str:
    rt = r["sim"] / r["wall"]
    loop = (r["wall"] - r["mj"]) / r["wall"]
    plumbing = (r["wall"] - r["mj"] - r["ctrl"]) / r["wall"]
    verdict = "OK" if rt >= 100 else "BELOW 100x" if rt >= 50 else "BELOW 50x FLOOR"
    return (f"{name:<20} {r['sim']:6.1f} s sim {r['wall']:6.2f} s wall {r['cpu']:6.2f} s CPU "
            f"{rt:6.1f}x real time ({rt / base_rt:.2f} of bare) | in mj_step {r['mj']:5.2f} s "
            f"({r['mj'] / r['steps'] * 1e6:5.1f} us/step, {r['sim'] / r['mj']:5.1f}x) | loop share "
            f"{100 * loop:4.1f}% (controller {100 * r['ctrl'] / r['wall']:4.1f}%, plumbing "
            f"{100 * plumbing:4.1f}%) {verdict}")  # fmt: skip


def bare(sim: float) -> tuple[float, float]:
    """(simulated s, wall s) of bare ``mj_step`` over ``sim`` s, the rover driving straight at the cap."""
    import mujoco

    from trctl import terrain as T

    g = RoverGeometry.preset("curiosity")
    terr = T.make("complex", g)
    p = Plant(g, PlantConfig.for_geometry(g, "scarecrow"), patches_from_terrain(terr), terrain=terr)
    p.place()
    p.settle(2.0)
    p.command(np.full(6, g.theta_dot_max), np.zeros(6))
    n = int(sim / p.cfg.timestep)
    t = time.perf_counter()
    mujoco.mj_step(p.model, p.data, nstep=n)  # no rolling-resistance refresh, no sensing, no control
    return n * p.cfg.timestep, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--full", action="store_true", help="the full 10 m course")
    ap.add_argument("--repeat", type=int, default=1, help="drives per mode (each line is one)")
    ap.add_argument("--baseline", metavar="REV", help="also time the package of git revision REV")
    ap.add_argument("--bare", type=float, default=8.0, help="bare-physics seconds per profile build")
    ap.add_argument("--no-profiles", action="store_true", help="skip the profile scenarios")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--scale", type=float, default=0.3, help=argparse.SUPPRESS)
    ap.add_argument("--modes", default="off,on", help=argparse.SUPPRESS)
    a = ap.parse_args()
    scale = 1.0 if a.full else a.scale
    if a.child:
        child(scale, [m == "on" for m in a.modes.split(",")])
        return
    today = Path(trctl.__file__).resolve().parents[1]
    base = checkout(a.baseline) if a.baseline else None
    print(f"complex-terrain, length scale {scale}, one core, each drive in a fresh process; {load()}")
    rows: list[tuple[str, dict[str, float]]] = []
    for k in range(a.repeat):
        for on in MODES:
            mode = f"TRCTL {'on ' if on else 'off'}"
            order = [("today", today), (a.baseline, base)] if base is not None else [("today", today)]
            for who, src in order if k % 2 == 0 else order[::-1]:  # alternate who runs first
                rows.append((f"{who} {mode}", in_child(src, scale, on)))  # type: ignore[arg-type]
    sim, wall = bare(max(r["sim"] for _, r in rows))
    base_rt = sim / wall
    for name, r in rows:
        print(row(name, r, base_rt))
    print(
        f"{'bare mj_step':<20} {sim:6.1f} s sim {wall:6.2f} s wall {base_rt:6.1f}x real time (the baseline)"
    )
    if base is not None:
        for on in MODES:
            m = f"TRCTL {'on ' if on else 'off'}"
            t = [r for n, r in rows if n == f"today {m}"]
            b = [r for n, r in rows if n == f"{a.baseline} {m}"]
            speed = np.median([x["wall"] / x["sim"] for x in b]) / np.median(
                [x["wall"] / x["sim"] for x in t]
            )
            print(f"{m}: today {speed:.2f}x as fast as {a.baseline} (median wall per simulated s)")
    print(load())
    if not a.no_profiles:
        profiles(RoverGeometry.preset("curiosity"), a.bare)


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
    print(load())


if __name__ == "__main__":
    main()
