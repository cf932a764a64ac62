"""Drive logs with known statistics for the trend tests (not a test module)."""

from __future__ import annotations

import math

import numpy as np

WHEELS = ["lf", "lm", "lr", "rf", "rm", "rr"]


def make_drive(rng: np.random.Generator, steps: list[tuple[int, str, bool]], level: float, idle: int = 3):
    """A drive of ``steps`` (rows, kind 'fwd'/'bwd'/'tip'/'arc', TRCTL active) with ``idle`` rows of
    step_id -1 before each step; currents ~ N(level * wheel factor, 0.1)."""
    cols: dict[str, list] = {k: [] for k in ("time", "step_id", "cmd_radius", "cmd_direction", "odometry",
                                              "f_trctl_active", "roll", "pitch", "yaw")}  # fmt: skip
    for w in WHEELS:
        cols[f"current_{w}"] = []
    t, od, sid = 0.0, 0.0, 0
    for n, kind, act in steps:
        for phase, rows in (("idle", idle), ("step", n)):
            for _ in range(rows):
                cols["time"].append(t)
                t += 0.125
                if phase == "idle":
                    cols["step_id"].append(-1)
                    cols["cmd_radius"].append(math.nan)
                    cols["cmd_direction"].append(0)
                    cols["f_trctl_active"].append(False)
                else:
                    cols["step_id"].append(sid)
                    cols["cmd_radius"].append({"tip": 0.0, "arc": 5.0}.get(kind, math.inf))
                    cols["cmd_direction"].append(-1 if kind == "bwd" else 1)
                    cols["f_trctl_active"].append(act)
                    od += 0.0 if kind == "tip" else 0.01
                cols["odometry"].append(od)
                cols["roll"].append(rng.normal(0, 0.02))
                cols["pitch"].append(rng.normal(0.05, 0.02))
                cols["yaw"].append(rng.normal(0, 0.002))
                for j, w in enumerate(WHEELS):
                    cols[f"current_{w}"].append(rng.normal(level * (1 + 0.1 * j), 0.1))
        sid += 1
    out = {k: np.asarray(v) for k, v in cols.items()}
    out["step_id"] = out["step_id"].astype(np.int64)
    out["cmd_direction"] = out["cmd_direction"].astype(np.int64)
    out["f_trctl_active"] = out["f_trctl_active"].astype(bool)
    return out
