"""Benchmark: ``trctl plan`` on a 50-step drive sequence (target: under a second, the whole command).

Run on demand: ``python benchmarks/bench_plan.py [--steps 50] [--repeat 5]``. Writes a sequence of
``--steps`` steps (VO-stepped arcs of varied curvature, turns in place, TRCTL commands and a waypoint;
VO and the waypoint expand them to more drive steps), then times, best of ``--repeat``:

- the whole command as a user runs it (a fresh ``trctl plan FILE --json OUT`` process: interpreter,
  imports, parsing, planning, output);
- the baseline measured in the same run: a fresh interpreter importing ``trctl`` and its CLI (what
  every verb pays before it does anything), so the difference is what the plan itself costs;
- ``plan_sequence`` in process (parsing excluded) and the parse alone.
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from trctl.analysis.plan import plan_sequence
from trctl.control.sequence import Arc, DriveSequence, SetTrctl, SetVO, TurnInPlace, Waypoint

TARGET_S = 1.0


def sequence(n: int) -> DriveSequence:
    steps: list = [SetVO(True, 1.0, 50.0)]
    k = 0
    while len(steps) < n:
        k += 1
        if k % 10 == 0:
            steps.append(TurnInPlace(math.radians(15.0 * (-1) ** k)))
        elif k % 17 == 0:
            steps += [SetTrctl(False), Arc(0.5), SetTrctl(True)]
        elif k % 23 == 0:
            steps.append(Waypoint(3.0 * k, 2.0))
        else:
            steps.append(Arc(1.0 + (k % 4) * 0.5, math.radians(((k % 7) - 3) * 2.0)))
    return DriveSequence(tuple(steps[:n]), name=f"bench-{n}", description="bench_plan.py")


def best_of(f, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    seq = sequence(args.steps)
    exe = shutil.which("trctl")
    cmd = [exe] if exe else [sys.executable, "-m", "trctl.cli"]
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "seq.toml"
        seq.save(f)
        n_drive = len(plan_sequence(DriveSequence.load(f)).steps)
        text = f.read_text()

        def cli() -> None:
            subprocess.run([*cmd, "plan", str(f), "--json", str(Path(d) / "p.json")], check=True,
                           capture_output=True)  # fmt: skip

        def bare() -> None:
            subprocess.run([sys.executable, "-c", "import trctl, trctl.cli"], check=True, capture_output=True)

        t_cli = best_of(cli, args.repeat)
        t_bare = best_of(bare, args.repeat)
        t_parse = best_of(lambda: DriveSequence.loads(text), args.repeat * 4)
        t_plan = best_of(lambda: plan_sequence(DriveSequence.loads(text)), args.repeat * 4)
    print(f"sequence: {args.steps} steps in the file, {n_drive} drive steps after VO and waypoint expansion")
    print(f"trctl plan (whole command, fresh process): {t_cli:.3f} s; target {TARGET_S:.1f} s: "
          f"{'ok' if t_cli < TARGET_S else 'MISSED'} ({t_cli / TARGET_S:.2f}x of the target)")  # fmt: skip
    print(f"baseline: python -c 'import trctl, trctl.cli' (same run): {t_bare:.3f} s; plan is "
          f"{t_cli / t_bare:.2f}x the baseline, "
          f"+{t_cli - t_bare:.3f} s")  # fmt: skip
    print(f"in process: parse {t_parse * 1e3:.1f} ms, parse + plan {t_plan * 1e3:.1f} ms "
          f"({t_plan / n_drive * 1e6:.0f} us per drive step)")  # fmt: skip


if __name__ == "__main__":
    main()
