"""Fault campaign on the physics testbed: every fault class of ``trctl.sim.faults`` over several drives.

For each class, ``--drives`` seeded drives of a scenario (default: the complex-terrain course, shortened
by ``--length-scale``) with the fault switched on ``--onset`` seconds into the drive, beside the same
drives without faults. Printed (and written as Markdown with ``--out``):

- *flagged*: drives where the controller raised a fault flag (``f_input_fault``, ``f_rate_fail_*``,
  ``f_contact_fail_*``, ``f_fault_timeout``) no later than one cycle after onset;
- *completed*: drives whose every step ended by reaching its length (``step_done``);
- *safe stops*: drives that did not complete but stopped through the timeout or the loop's guard,
  or spent the fault on planar fallback;
- *bad commands*: commanded rates that were non-finite or above the cap (must be 0);
- *chassis contact*: samples where the chassis touched the ground (must be 0);
- worst mean load and mean |torque| of any wheel during driving, against the fault-free drives.

Run: ``python scripts/fault_campaign.py --drives 4 --out docs/fault-campaign.md``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from trctl.sim.drive import DriveOptions
from trctl.sim.faults import Fault
from trctl.sim.scenarios import run_scenario

#: One representative fault of each class; magnitudes in the units of ``trctl.sim.faults``.
CLASSES: dict[str, dict] = {
    "gyro bias (0.01 rad/s, z)": dict(kind="gyro_bias", magnitude=0.01, axis=2),
    "gyro spike (5 rad/s, y)": dict(kind="gyro_spike", magnitude=5.0, axis=1),
    "gyro dropout (NaN, 2 s)": dict(kind="gyro_dropout", duration=2.0),
    "encoder stuck (left bogie)": dict(kind="encoder_stuck", target="bogie_l"),
    "encoder noise (0.01 rad, differential)": dict(kind="encoder_noise", magnitude=0.01),
    "encoder offset (0.02 rad, right bogie)": dict(kind="encoder_offset", magnitude=0.02, target="bogie_r"),
    "steering offset (0.02 rad, LF)": dict(kind="steer_offset", magnitude=0.02, wheel=0),
    "clock stall (3 s)": dict(kind="clock_stall", duration=3.0),
    "clock jump (+30 s)": dict(kind="clock_jump", magnitude=30.0),
    "dropped samples (1 s)": dict(kind="sample_drop", duration=1.0),
    "duplicated samples (1 s)": dict(kind="sample_duplicate", duration=1.0),
    "stalled drive wheel (LM)": dict(kind="wheel_stall", wheel=2),
    "failed current sensor (RR, NaN)": dict(kind="current_fail", magnitude=math.nan, wheel=5),
}
FLAGS = ("f_input_fault", "f_fault_timeout")
WHEELS = ("lf", "rf", "lm", "rm", "lr", "rr")


def _metrics(r, onset_t: float | None, cap: float) -> dict:
    tel, s = r.telemetry, r.samples
    t = np.asarray(tel["time"], dtype=float)
    td = np.stack([tel[f"f_theta_dot_cmd_{w}"] for w in WHEELS], axis=1)
    bad = int((~np.isfinite(td)).sum() + (np.abs(np.nan_to_num(td)) > cap * (1 + 1e-12)).sum())
    flag = np.zeros(len(t), dtype=bool)
    for k in FLAGS:
        flag |= np.asarray(tel[k], dtype=bool)
    for w in WHEELS:
        flag |= np.asarray(tel[f"f_rate_fail_{w}"], dtype=bool) | np.asarray(
            tel[f"f_contact_fail_{w}"], dtype=bool
        )
    flagged = False
    planar = False
    if onset_t is not None:
        # records before the onset are one per 8 Hz cycle from the drive's first cycle, unfaulted
        k0 = int(math.ceil(onset_t * 8.0 - 1e-9))
        flagged = bool(flag[k0 : k0 + 2].any())
        act = np.asarray(tel["f_trctl_active"], dtype=bool)
        alg = np.asarray(tel["f_trctl_algorithm"])
        planar = bool(((alg[k0:] == 1) & act[k0:]).any())
    steps = r.steps
    completed = all(not st.get("timeout") and not st.get("rejected") for st in steps if "duration" in st)
    m = s["driving"]
    load = s["resultant"][m].mean(axis=0) if m.any() else np.full(6, np.nan)
    torque = np.abs(s["torque"][m]).mean(axis=0) if m.any() else np.full(6, np.nan)
    return {
        "flagged": flagged,
        "completed": completed,
        "safe_stop": (not completed) and any(st.get("timeout") for st in steps),
        "planar": planar,
        "bad": bad,
        "chassis": int(np.asarray(s["chassis_contact"], dtype=bool).sum()),
        "load": float(np.nanmax(load)),
        "torque": float(np.nanmax(torque)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="complex-terrain")
    ap.add_argument("--drives", type=int, default=3)
    ap.add_argument("--length-scale", type=float, default=0.3)
    ap.add_argument("--onset", type=float, default=8.0, help="fault onset, s after the drive began")
    ap.add_argument("--out", default=None, help="write the table as Markdown here")
    a = ap.parse_args()
    from trctl import RoverGeometry

    cap = RoverGeometry.preset("curiosity").theta_dot_max
    t0 = time.perf_counter()
    base = [
        _metrics(run_scenario(a.scenario, run=k, length_scale=a.length_scale)[0], None, cap)
        for k in range(a.drives)
    ]
    ref_load = max(b["load"] for b in base)
    ref_torque = max(b["torque"] for b in base)
    rows = [
        "| fault class | drives | flagged | completed | safe stops | planar after onset | bad commands "
        "| chassis contact | worst load, N (fault-free) | worst torque, N m (fault-free) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, spec in CLASSES.items():
        ms = []
        for k in range(a.drives):
            f = Fault(start=a.onset, **spec)
            o = DriveOptions(faults=(f,), fault_seed=k)
            r, _ = run_scenario(a.scenario, run=k, length_scale=a.length_scale, options=o)
            ms.append(_metrics(r, a.onset, cap))
        n = len(ms)

        def pct(key: str, ms=ms, n=n) -> str:
            return f"{100 * sum(bool(m[key]) for m in ms) / n:.0f}%"

        rows.append(
            f"| {name} | {n} | {pct('flagged')} | {pct('completed')} | {sum(m['safe_stop'] for m in ms)} "
            f"| {pct('planar')} | {sum(m['bad'] for m in ms)} | {sum(m['chassis'] for m in ms)} "
            f"| {max(m['load'] for m in ms):.0f} ({ref_load:.0f}) "
            f"| {max(m['torque'] for m in ms):.1f} ({ref_torque:.1f}) |"
        )
        print(rows[-1], flush=True)
    table = "\n".join(rows)
    print(table)
    print(f"{(1 + len(CLASSES)) * a.drives} drives in {time.perf_counter() - t0:.0f} s")
    if a.out:
        with open(a.out, "w") as fh:
            fh.write(table + "\n")


if __name__ == "__main__":
    main()
