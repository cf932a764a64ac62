"""Plan vs run: ``trctl plan``'s predictions against drives on the kinematic and physics testbeds.

Run once (about a minute on 2 cores): ``python scripts/validate_plan.py [--testbed kinematic physics]``.
For each sequence and testbed it drives the sequence (``trctl kinematic --plan`` / ``trctl simulate
--plan`` machinery), writes its telemetry, and compares with

- the default plan (the paper's planning model: speed ratio 0.85, Table 2's Mbit/m), and
- a leave-one-out plan: ``--from`` the logs of the *other* sequences on the same testbed (as Rover
  Planners used recent drives for the next one),

the driving time (sum of the steps' durations, steering and VO stops excluded: the testbeds do not
simulate imaging stops), the mean speed ratio and the telemetry volume (the controller's fields,
zstd Parquet). Prints a Markdown table (``docs/validation.md``).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from trctl import terrain as T
from trctl.analysis.plan import PlanInputs, measure_logs, plan_sequence
from trctl.control.sequence import Arc, DriveSequence, SetVO, TurnInPlace, packaged
from trctl.io.logs import write_table

MIXED = DriveSequence(
    (SetVO(True, 1.0, 50.0), Arc(2.0), TurnInPlace(math.radians(30.0)), Arc(2.0, math.radians(6.0))),
    name="vo-mixed",
    description="VO 1 m steps: 2 m, turn 30 deg, 2 m arc",
)

#: (label, sequence, scenario for the physics terrain, kinematic terrain (name, params))
CASES = [
    ("straight-4m @ speed bump", packaged("straight-4m"), "speed-bump",
     ("bump", {"height": 0.1, "length": 0.8, "friction": 0.8})),
    ("straight-6.5m @ 9 deg ramp", packaged("straight-6.5m"), "ramp-9", ("ramp", {})),
    ("arc-3m-10deg @ flat", packaged("arc-3m-10deg"), "flat-shallow-arc", ("flat", {})),
    ("vo-mixed @ flat", MIXED, "flat-straight", ("flat", {})),
    ("waypoint-4-1.5 @ flat", packaged("waypoint-4-1.5"), "flat-straight", ("flat", {})),
]  # fmt: skip


def run_kinematic(seq: DriveSequence, terrain: tuple, out: Path) -> float:
    from trctl.sim.kinematic_drive import drive_sequence

    g = seq.geometry_model()
    r = drive_sequence(seq, T.make(terrain[0], geom=g, **terrain[1]))
    r.save(out)
    return sum(s["duration"] for s in r.steps)


def run_physics(seq: DriveSequence, scenario: str, out: Path) -> float:
    from trctl.sim.drive import DriveOptions, telemetry_table
    from trctl.sim.scenarios import run_scenario
    from trctl.sim.sequences import primitives

    g = seq.geometry_model()
    o = DriveOptions(params=seq.controller_params())
    r, _ = run_scenario(scenario, geom=g, plan=primitives(seq), options=o)
    write_table(out, telemetry_table(r))
    return sum(s.get("duration", 0.0) for s in r.steps)


def err(pred: float | None, meas: float) -> str:
    if pred is None or not math.isfinite(pred) or meas == 0:
        return "-"
    return f"{100.0 * (pred - meas) / meas:+.1f}%"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    tbs = ["kinematic", "physics"]
    ap.add_argument("--testbed", nargs="+", default=tbs, choices=tbs)
    args = ap.parse_args()
    rows = [
        "| testbed | sequence @ terrain | run: drive s / speed ratio / Mbit | default plan: drive s (err) / "
        "Mbit (err) | leave-one-out plan: ratio, drive s (err) / at traverse rate (err) / Mbit (err) |",
        "|---|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as d:
        for tb in args.testbed:
            logs: dict[str, Path] = {}
            measured: dict[str, tuple[float, float, float]] = {}
            for label, seq, scenario, terr in CASES:
                f = Path(d) / f"{tb}-{len(logs)}.parquet"
                t0 = time.perf_counter()
                dur = run_kinematic(seq, terr, f) if tb == "kinematic" else run_physics(seq, scenario, f)
                m = measure_logs([f])
                mbit = sum(m.mbit_per_m.values()) * m.distance  # one log: one mode
                logs[label], measured[label] = f, (dur, m.speed_ratio, mbit)
                print(f"# {tb} {label}: {dur:.2f} s driving, ratio {m.speed_ratio:.4f}, {mbit:.3f} Mbit "
                      f"({time.perf_counter() - t0:.1f} s wall)", flush=True)  # fmt: skip
            for label, seq, _, _ in CASES:
                dur, ratio, mbit = measured[label]
                p0 = plan_sequence(seq)
                others = [f for k, f in logs.items() if k != label]
                p1 = plan_sequence(seq, PlanInputs.from_logs(measure_logs(others)))
                t0, t1 = p0.totals, p1.totals
                rows.append(
                    f"| {tb} | {label} | {dur:.1f} / {ratio:.3f} / {mbit:.3f} | "
                    f"{t0['duration_s']:.1f} ({err(t0['duration_s'], dur)}) / {t0['mbit']:.2f} "
                    f"({err(t0['mbit'], mbit)}) | {p1.inputs.speed_ratio:.3f}, {t1['duration_s']:.1f} "
                    f"({err(t1['duration_s'], dur)}) / {t1['duration_at_measured_rate_s']:.1f} "
                    f"({err(t1['duration_at_measured_rate_s'], dur)}) / {t1['mbit']:.3f} "
                    f"({err(t1['mbit'], mbit)}) |"
                )
    print("\n".join(rows))


if __name__ == "__main__":
    main()
