"""Trend demonstration on the physics testbed: drives with TRCTL off (before) and on (after) over varied
terrain, then ``trctl trend`` over the two sets (docs/validation.md, "Trending"; figures in
docs/trend-demo/).

Run once from the repository root (about 5 min on one core)::

    PYTHONPATH=src python scripts/trend_demo.py [--out build/trend-demo] [--runs 1]

Each scenario below is driven ``--runs`` times per period (seeded start perturbation and sensor noise,
``trctl simulate --run K``) at ``--length-scale`` (0.3: short drives), written as Parquet under
``OUT/before`` and ``OUT/after``; existing files are kept (delete OUT to redo). Then the trend JSON, the
HTML report and its PNG figures go to ``OUT``, then ``trctl plot`` and its Sec. 5 checks of the flat and
dome drives; with ``--docs`` the PNGs (trend figures, the dome-straight drives) and JSON go to
docs/trend-demo.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

#: Varied terrain of the ground campaign (trctl.sim.scenarios): flat, arcs, turn in place, dome,
#: bump, slopes, ramp forward and backward, sand, rocks by waypoint, complex terrain.
SCENARIOS = (
    "flat-straight",
    "flat-shallow-arc",
    "flat-medium-arc",
    "flat-turn-in-place",
    "dome-straight",
    "dome-shallow-arc",
    "speed-bump",
    "slope-up-20",
    "slope-down-20",
    "slope-across-20",
    "ramp-9",
    "ramp-9-backward",
    "sand-incline-up",
    "sand-dune",
    "waypoint",
    "complex-terrain",
)


#: ``trctl`` of this interpreter (the PYTHONPATH in force).
TRCTL = [sys.executable, "-c", "import sys; from trctl.cli import main; sys.exit(main())"]


def simulate(out: Path, runs: int, length_scale: float) -> None:
    for period, flag in (("before", "--no-trctl"), ("after", "--trctl")):
        d = out / period
        d.mkdir(parents=True, exist_ok=True)
        for k in range(runs):
            for name in SCENARIOS:
                f = d / f"{name}-run{k}.parquet"
                if f.exists():
                    continue
                t0 = time.perf_counter()
                cmd = TRCTL + ["simulate", "--scenario", name, flag,
                       "--run", str(k), "--length-scale", str(length_scale), "--out", str(f)]  # fmt: skip
                r = subprocess.run(cmd, capture_output=True, text=True)
                status = "ok" if r.returncode == 0 else f"FAILED: {r.stderr.strip().splitlines()[-1:]}"
                print(f"{period} {name} run {k}: {time.perf_counter() - t0:.1f} s {status}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="build/trend-demo", type=Path)
    ap.add_argument("--runs", default=1, type=int)
    ap.add_argument("--length-scale", default=0.3, type=float)
    ap.add_argument("--docs", action="store_true", help="copy the PNG figures and JSON to docs/trend-demo")
    ap.add_argument("--sim-only", action="store_true")
    a = ap.parse_args()
    simulate(a.out, a.runs, a.length_scale)
    if a.sim_only:
        return
    cmd = TRCTL + ["trend", str(a.out / "before"), "--vs", str(a.out / "after"),
           "--labels", "TRCTL off,TRCTL on", "--json", str(a.out / "trend.json"),
           "--report", str(a.out / "report.html"), "--figures", str(a.out / "figures")]  # fmt: skip
    t0 = time.perf_counter()
    r = subprocess.run(cmd, text=True)
    print(f"trend: {time.perf_counter() - t0:.1f} s, exit {r.returncode}")
    if r.returncode:
        sys.exit(r.returncode)
    # Sec. 5 checks of single drives: contact angles vs the known terrain, modelled torque beside them
    checks = {}
    for period in ("before", "after"):
        for name in ("flat-straight", "flat-medium-arc", "dome-straight", "dome-shallow-arc"):
            log = a.out / period / f"{name}-run0.parquet"
            png, js = a.out / "figures" / f"drive_{period}_{name}.png", a.out / f"check_{period}_{name}.json"
            r = subprocess.run(TRCTL + ["plot", str(log), "--out", str(png), "--pinned", "--json", str(js)],
                               capture_output=True, text=True)  # fmt: skip
            print(f"{period} {name}: {r.stdout.strip().splitlines()[-2] if r.returncode == 0 else r.stderr}")
            if r.returncode == 0:
                checks[f"{period}/{name}"] = json.loads(js.read_text())
    (a.out / "sec5_checks.json").write_text(json.dumps(checks, indent=1) + "\n")
    if a.docs:
        dst = Path("docs/trend-demo")
        dst.mkdir(parents=True, exist_ok=True)
        for p in sorted((a.out / "figures").glob("*.png")):
            if not p.name.startswith("drive_") or "dome-straight" in p.name:
                shutil.copy(p, dst / p.name)
        shutil.copy(a.out / "sec5_checks.json", dst / "sec5_checks.json")
        res = json.loads((a.out / "trend.json").read_text())
        (dst / "trend.json").write_text(json.dumps(res, indent=1) + "\n")
        print(f"copied figures and trend.json to {dst}")


if __name__ == "__main__":
    main()
