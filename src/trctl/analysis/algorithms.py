"""Rate laws side by side on the physics testbed: planar, TRCTL, torque feedback, measured velocity.

An *algorithm* is a named set of controller parameters (the ``ControllerParams`` names):

==============================  ==============================================================
name                            controller
==============================  ==============================================================
``planar``                      TRCTL disabled: the double-Ackermann baseline
``adaptive``                    TRCTL (``variant = "trctl"``, flat-ground velocity, eq 10)
``torque_feedback``             TRCTL plus the torque-feedback correction (Sec. 7.1), objective
                                least summed squared resultant contact force
``torque_feedback_traction``    the same, objective least traction
``...+measured_velocity``       any of the above with contact angles from emulated visual
                                odometry (``velocity_source = "measured"``, ``trctl.sim.vo``)
==============================  ==============================================================

``run_algorithms`` drives one scenario with each (seeded runs, the same seeds for every algorithm, so
the comparison is paired) and ``algorithm_metrics`` reduces each run to the figures the comparison
reports: mean and 95th-percentile resultant load and mean |drive torque| per wheel group (driving
samples on the course), slip, heading error of the arcs, drive duration, speed ratio against
``planar`` and wheelie detections.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..control.params import ControllerParams, Objective, Variant, VelocitySource
from ..core.geometry import RoverGeometry
from .compare import GROUPS, heading_error_deg, slip, wheelie_counts

if TYPE_CHECKING:
    from ..sim.drive import DriveOptions, DriveResult
    from ..sim.mujoco import PlantConfig

__all__ = ["ALGORITHMS", "algorithm_options", "algorithm_metrics", "run_algorithms", "format_algorithms"]

ALGORITHMS = ("planar", "adaptive", "torque_feedback", "torque_feedback_traction")
_MEASURED = "+measured_velocity"


def algorithm_options(name: str, base: ControllerParams | None = None) -> DriveOptions:
    """The drive options of algorithm ``name`` (module docstring).

    Parameters: ``name`` — one of ``ALGORITHMS``, optionally with ``+measured_velocity``; ``base`` —
    controller parameters to start from (defaults otherwise).
    """
    from ..sim.drive import DriveOptions
    from ..sim.vo import VOEmulation

    core, measured = (name[: -len(_MEASURED)], True) if name.endswith(_MEASURED) else (name, False)
    if core not in ALGORITHMS:
        raise ValueError(f"algorithm: unknown {name!r}; choose from {list(ALGORITHMS)} (+measured_velocity)")
    p = base or ControllerParams()
    if core == "planar":
        p = replace(p, trctl_enabled=False)
    elif core.startswith("torque_feedback"):
        obj = Objective.TRACTION if core.endswith("traction") else Objective.RESULTANT
        p = replace(
            p, variant=Variant.TORQUE_FEEDBACK, torque_feedback=replace(p.torque_feedback, objective=obj)
        )
    if measured:
        p = replace(p, velocity_source=VelocitySource.MEASURED)
    return DriveOptions(trctl=core != "planar", params=p, vo=VOEmulation() if measured else None)


def algorithm_metrics(r: DriveResult, R_w: float) -> dict[str, Any]:
    """The figures of one run (module docstring); loads N, torques N m, slip a fraction, angles deg.

    Parameters: ``r`` — a drive's result; ``R_w`` — the wheel radius, m (for slip).
    """
    s = r.samples
    m = s["driving"] & s.get("tile_zone", np.ones(s["t"].shape, dtype=bool))
    load, torque = np.abs(s["resultant"][m]), np.abs(s["torque"][m])
    out: dict[str, Any] = {}
    for g, idx in GROUPS.items():
        lg = load[:, idx].ravel()
        out[f"load_mean_{g}"] = float(lg.mean()) if lg.size else math.nan
        out[f"load_p95_{g}"] = float(np.percentile(lg, 95)) if lg.size else math.nan
        out[f"torque_mean_{g}"] = float(torque[:, idx].mean()) if lg.size else math.nan
    sl = slip([r], R_w)
    out["slip_mean"] = float(np.nanmean(sl)) if np.isfinite(sl).any() else math.nan
    out["heading_error_deg"] = heading_error_deg([r])
    out["duration_s"] = float(sum(st.get("duration", 0.0) for st in r.steps))
    out["wheelies"] = wheelie_counts([r])["count"]
    return out


def run_algorithms(
    scenario: str,
    algorithms: Sequence[str],
    runs: int = 1,
    *,
    geom: RoverGeometry | None = None,
    plant: str | PlantConfig = "scarecrow",
    length_scale: float = 1.0,
) -> dict[str, list[dict[str, Any]]]:
    """Drive ``scenario`` ``runs`` times (seeds 0..runs-1) with each algorithm; per algorithm the list
    of ``algorithm_metrics`` in seed order, with ``speed_ratio`` against ``planar`` when it was run.

    Parameters: ``scenario`` — a scenario name (``trctl scenarios``); ``algorithms`` — names
    (``algorithm_options``); ``runs`` — seeded runs each; ``geom`` — the rover (Curiosity by
    default); ``plant`` — the plant (a preset name or a ``PlantConfig``); ``length_scale`` — shortens
    the drive.
    """
    from ..sim.scenarios import run_scenario

    g = geom or RoverGeometry.preset("curiosity")
    opts = {a: algorithm_options(a) for a in algorithms}  # unknown names fail before any run
    out: dict[str, list[dict[str, Any]]] = {a: [] for a in algorithms}
    for k in range(runs):
        for a in algorithms:
            r, _ = run_scenario(
                scenario, geom=g, plant=plant, run=k, length_scale=length_scale, options=opts[a]
            )
            out[a].append(algorithm_metrics(r, g.R_w))
    if "planar" in out:
        for ms in out.values():
            for m, p in zip(ms, out["planar"], strict=True):
                m["speed_ratio"] = p["duration_s"] / m["duration_s"] if m["duration_s"] > 0 else math.nan
    return out


_ROWS = (
    ("load_mean_all", "mean load, all (N)"), ("load_mean_front", "mean load, front (N)"),
    ("load_mean_middle", "mean load, middle (N)"), ("load_mean_rear", "mean load, rear (N)"),
    ("load_p95_all", "p95 load, all (N)"), ("torque_mean_all", "mean |torque|, all (N m)"),
    ("torque_mean_front", "mean |torque|, front (N m)"), ("slip_mean", "mean slip"),
    ("heading_error_deg", "arc heading error (deg)"), ("duration_s", "duration (s)"),
    ("speed_ratio", "speed ratio vs planar"), ("wheelies", "wheelie detections"),
)  # fmt: skip


def format_algorithms(results: dict[str, list[dict[str, Any]]]) -> str:
    """A text table: one row per figure, one column per algorithm (mean over runs).

    Parameters: ``results`` — ``run_algorithms``'s output.
    """
    names = list(results)
    w = max(12, *(len(n) for n in names))
    lines = [f"{'':<28}" + "".join(f"{n:>{w + 2}}" for n in names)]
    for key, label in _ROWS:
        vals = []
        for n in names:
            xs = [m.get(key, math.nan) for m in results[n]]
            xs = [x for x in xs if isinstance(x, float | int) and math.isfinite(x)]
            vals.append(f"{np.mean(xs):>{w + 2}.4g}" if xs else f"{'n/a':>{w + 2}}")
        lines.append(f"{label:<28}" + "".join(vals))
    return "\n".join(lines)
