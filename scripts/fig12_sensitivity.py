"""Fig. 12 sensitivity of the physics testbed: one plant or ground factor at a time, a few course layouts.

Each variant changes one factor of the default complex course (loose soil at mu 0.6 with the soft soil
contact between hard, mu 1 tiles and rocks; chassis centre of mass above the middle wheels; PI drive
servo; rolling resistance 0.05 hard / 0.15 soft) and drives the 10 m course with TRCTL off and on (run 0)
on each layout (the course's rock seed). Printed: the pooled contact-resultant load reductions per
group, the starboard hub-cell reductions, the all-wheel torque reduction, and the middle wheels'
lifted fraction off -> on (percent of driving samples on the course with a resultant under 1 N),
averaged over layouts. The campaign tools redo this at scale.

    python scripts/fig12_sensitivity.py [--seeds 9 3] [--scale 1.0] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from trctl import RoverGeometry  # noqa: E402
from trctl.analysis.compare import compare_runs  # noqa: E402
from trctl.sim.mujoco import PlantConfig  # noqa: E402
from trctl.sim.scenarios import SOIL_FRICTION, get, run_scenario  # noqa: E402

BASE = PlantConfig()
#: (name, what changes, plant config, soil friction, soil soft?)
VARIANTS: list[tuple[str, str, PlantConfig, float, bool]] = [
    ("baseline", "soil mu 0.6 soft, CoM x 0, PI servo", BASE, SOIL_FRICTION, True),
    ("rigid mu 1", "ground between tiles rigid, mu 1 (the old course)", BASE, 1.0, False),
    ("soil mu 0.8", "friction only: soil mu 0.8, soft", BASE, 0.8, True),
    ("soil hard", "softness only: soil mu 0.6, hard contact", BASE, SOIL_FRICTION, False),
    ("CoM +0.2 m", "chassis CoM 0.2 m forward", BASE.with_(chassis_com_x=0.2), SOIL_FRICTION, True),
    ("CoM -0.2 m", "chassis CoM 0.2 m aft", BASE.with_(chassis_com_x=-0.2), SOIL_FRICTION, True),
    ("servo P only", "no integral action", BASE.with_(drive_integral_time=0.0), SOIL_FRICTION, True),
    ("servo kv x0.25", "proportional gain / 4", BASE.with_(drive_rate_error=0.4), SOIL_FRICTION, True),
    ("c_rr x2", "rolling resistance 0.10 / 0.30",
     BASE.with_(rolling_resistance=0.1, sand_rolling_resistance=0.3), SOIL_FRICTION, True),
    ("c_rr 0", "no rolling resistance", BASE.with_(rolling_resistance=0.0, sand_rolling_resistance=0.0),
     SOIL_FRICTION, True),
]  # fmt: skip


def run_variant(cfg: PlantConfig, mu: float, soft: bool, seeds: list[int], scale: float):
    g = RoverGeometry.preset("curiosity")
    sc0 = get("complex-terrain")
    comps = []
    for seed in seeds:
        sc = dataclasses.replace(sc0, terrain=("complex", {"friction": mu, "seed": seed}))
        res = {}
        for on in (False, True):
            r, _ = run_scenario(sc, geom=g, plant=cfg, trctl=on, length_scale=scale,
                                soft_below=0.7 if soft else 0.0)  # fmt: skip
            res[on] = r
        comps.append(compare_runs([res[False]], [res[True]], "complex-terrain", g.R_w))
    return comps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[9, 3], help="course layouts (rock seeds)")
    ap.add_argument("--scale", type=float, default=1.0, help="drive length scale")
    ap.add_argument("--only", nargs="*", default=None, help="variant names to run")
    a = ap.parse_args()
    print(
        f"layouts {a.seeds}, length scale {a.scale}; reductions (off - on) / off in %, averaged over layouts"
    )
    print(
        "| variant | change | load all | front | middle | rear | hub stbd all | torque all "
        "| middle lifted off -> on |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    for name, what, cfg, mu, soft in VARIANTS:
        if a.only and name not in a.only:
            continue
        comps = run_variant(cfg, mu, soft, a.seeds, a.scale)

        def red(table: str, group: str, key: str = "load_reduction", comps: list = comps) -> float:
            return 100.0 * float(np.mean([c.load_tables[table][group][key] for c in comps]))

        lo = 100.0 * float(np.mean([np.mean(c.lifted_off[2:4]) for c in comps]))
        ln = 100.0 * float(np.mean([np.mean(c.lifted_on[2:4]) for c in comps]))
        rp = "resultant/pooled"
        print(f"| {name} | {what} | {red(rp, 'all'):.1f} | {red(rp, 'front'):.1f} "
              f"| {red(rp, 'middle'):.1f} | {red(rp, 'rear'):.1f} "
              f"| {red('hub/starboard', 'all'):.1f} | {red(rp, 'all', 'torque_reduction'):.1f} "
              f"| {lo:.1f} -> {ln:.1f} |", flush=True)  # fmt: skip
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
