"""TRCTL off vs on on the physics testbed: the paper's Fig. 12 table, Figs 10-11 CDFs, and drive metrics.

Per wheel and per group (all, front, middle, rear) the mean load (N) and the mean |drive torque| (N m),
averaged over the driving samples while the rover is on the tile course, pooled over runs; reductions
are ``(off - on) / off`` (paper Sec. 3, Fig. 12). Loads come two ways: the contact **resultant** (the
magnitude of the summed ground force on the wheel) and the **hub** load cell (the force the wheel's hub
transmits: the contact force less the wheel's own weight and inertia, what Scarecrow's cells measured),
each pooled over left and right wheels (``pooled``) or on the starboard (right) wheels only
(``starboard``, as the paper's cells were). ``groups`` is the resultant, pooled table; ``load_tables``
holds all four, keyed ``"resultant/pooled"``, ``"resultant/starboard"``, ``"hub/pooled"``,
``"hub/starboard"``. The paper's table gives no units; its values fit lbf and in-lbf or ft-lbf for
Scarecrow (318 kg on Earth: ~520 N = 117 lbf static load per wheel), so only the percentages are
compared.

Other metrics: the lifted-wheel fraction per wheel (share of those samples with a contact resultant
under ``LIFTED_N`` = 1 N), slip per wheel (``1 - ground speed / rim speed``: the wheel centre's speed
along the contact tangent against its spin times ``R_w``, summed over the driving samples in contact —
the simulator's truth, so climbing a rock is not slip), unintended yaw on straight arcs (heading
change), drive duration and mean speed ratio (on / off duration), wheelie detections (count, mean
duration, mean distance between onsets; Table 2).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.geometry import WHEEL_NAMES

if TYPE_CHECKING:
    from ..sim.drive import DriveResult

__all__ = [
    "heading_error_deg",
    "GROUPS",
    "STARBOARD",
    "LIFTED_N",
    "PAPER_FIG12",
    "Comparison",
    "compare_runs",
    "format_table",
    "plot_cdfs",
    "pool",
    "slip",
    "wheelie_counts",
]

GROUPS = {"all": [0, 1, 2, 3, 4, 5], "front": [0, 1], "middle": [2, 3], "rear": [4, 5]}
#: The paper's hub load cells: starboard (right) wheels only.
STARBOARD = {"all": [1, 3, 5], "front": [1], "middle": [3], "rear": [5]}
#: A wheel whose contact resultant is below this (N) is lifted.
LIFTED_N = 1.0

#: Paper Fig. 12 (Scarecrow, complex terrain): (load off, load on, %, torque off, torque on, %).
PAPER_FIG12 = {
    "all": (140.9, 138.2, 5.1, 30.2, 25.6, 15.6),
    "front": (154.4, 139.8, 9.4, 35.4, 28.6, 19.4),
    "middle": (154.1, 151.0, 2.0, 27.7, 26.8, 3.4),
    "rear": (169.4, 162.8, 3.9, 39.8, 31.6, 20.7),
}


@dataclass(frozen=True)
class Comparison:
    """Result of ``compare_runs`` (all numbers SI; JSON via ``to_dict``)."""

    scenario: str
    runs: int
    load_off: list[float]  # per wheel, N
    load_on: list[float]
    torque_off: list[float]  # per wheel, N m
    torque_on: list[float]
    groups: dict[str, dict[str, float]]
    slip_off: list[float]
    slip_on: list[float]
    yaw_error_off_deg: float
    yaw_error_on_deg: float
    duration_off: float
    duration_on: float
    speed_ratio: float
    wheelies_off: dict[str, float]
    wheelies_on: dict[str, float]
    timeouts: int
    telemetry_mbit_per_m_off: float  # the controller's records, zstd Parquet (paper Table 2: 0.7 vs 1.2)
    telemetry_mbit_per_m_on: float
    load_tables: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    lifted_off: list[float] = field(default_factory=list)  # per wheel, fraction of samples
    lifted_on: list[float] = field(default_factory=list)
    hub_off: list[float] = field(default_factory=list)  # per wheel, N
    hub_on: list[float] = field(default_factory=list)
    current_off: list[float] = field(default_factory=list)  # per wheel, mean |drive current|, A
    current_on: list[float] = field(default_factory=list)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["paper_fig12"] = PAPER_FIG12
        d["units"] = {"load": "N", "torque": "N m", "slip": "fraction", "duration": "s",
                      "lifted": "fraction"}  # fmt: skip
        return d


def pool(results, key: str) -> np.ndarray:
    """|``key``| samples (N, 6) of ``DriveResult`` s, pooled over runs: driving and on the course."""
    parts = []
    for r in results:
        s = r.samples
        m = s["driving"] & s["tile_zone"]
        parts.append(np.abs(s[key][m]))
    return np.concatenate(parts) if parts else np.zeros((0, 6))


def slip(results, R_w: float | None = None) -> np.ndarray:
    """Per-wheel slip ``1 - sum(ground speed) / sum(rim speed)`` over the driving samples in contact,
    pooled over ``results`` (module docstring); NaN for a wheel never driven on the ground.

    Parameters: ``results`` — ``DriveResult`` list with ``ground_speed`` and ``rim_speed`` samples;
    ``R_w`` — unused (the rim speed is the simulator's), kept for callers that pass it.
    """
    g_sum, r_sum = np.zeros(6), np.zeros(6)
    for r in results:
        s = r.samples
        m = s["driving"]
        if "ground_speed" not in s or not m.any():
            continue
        gs, rs = s["ground_speed"][m], s["rim_speed"][m]
        ok = np.isfinite(gs) & (np.abs(rs) > 1e-4)
        sense = np.sign(rs)  # backward driving: speeds along the rolling sense
        g_sum += np.where(ok, gs * sense, 0.0).sum(axis=0)
        r_sum += np.where(ok, rs * sense, 0.0).sum(axis=0)
    return np.where(r_sum > 0, 1.0 - g_sum / np.where(r_sum > 0, r_sum, 1.0), np.nan)


def lifted_fraction(results, threshold: float = LIFTED_N) -> np.ndarray:
    """Per-wheel share of the driving, on-course samples whose contact resultant is under ``threshold``.

    Parameters: ``results`` — ``DriveResult`` list; ``threshold`` — N (default ``LIFTED_N``).
    """
    v = pool(results, "resultant")
    return (v < threshold).mean(axis=0) if v.shape[0] else np.full(6, np.nan)


def _mean_abs(results, key: str) -> list[float]:
    """Per-wheel mean |``key``| over the pooled samples, or [] when a result lacks it."""
    return pool(results, key).mean(0).tolist() if all(key in r.samples for r in results) else []


def _table(lo: np.ndarray, ln: np.ndarray, to: np.ndarray, tn: np.ndarray, groups: dict) -> dict:
    out = {}
    for gname, idx in groups.items():
        a, b = float(lo[:, idx].mean()), float(ln[:, idx].mean())
        c, d = float(to[:, idx].mean()), float(tn[:, idx].mean())
        out[gname] = {"load_off": a, "load_on": b, "load_reduction": (a - b) / a,
                      "torque_off": c, "torque_on": d, "torque_reduction": (c - d) / c}  # fmt: skip
    return out


def wheelie_counts(results) -> dict[str, float]:
    n, durs, gaps = 0, [], []
    for r in results:
        s = r.samples
        f = s["wheelie"].any(axis=1) if s["wheelie"].ndim == 2 else np.zeros(s["t"].shape, bool)
        e = np.diff(np.concatenate([[0], f.astype(int), [0]]))
        on, off = np.flatnonzero(e == 1), np.flatnonzero(e == -1)
        n += on.size
        t = s["t"]
        durs += [float(t[min(b, t.size - 1)] - t[a]) for a, b in zip(on, off, strict=True)]
        gaps += list(np.diff(s["odometry"][on]))
    return {"count": float(n), "mean_duration_s": float(np.mean(durs)) if durs else math.nan,
            "mean_distance_m": float(np.mean(gaps)) if gaps else math.nan}  # fmt: skip


def heading_error_deg(results) -> float:
    errs = [abs(st["heading_error"]) for r in results for st in r.steps if st["kind"] == "arc"]
    return math.degrees(float(np.mean(errs))) if errs else math.nan


def _mbit_per_m(results) -> float:
    """Mean compressed telemetry per metre driven over runs (``trctl info``'s figure)."""
    from .summary import summarize

    vals = [summarize(r.telemetry)["mbit_per_m"] for r in results if r.telemetry]
    vals = [v for v in vals if v is not None]
    return float(np.mean(vals)) if vals else math.nan


def compare_runs(off: list, on: list, scenario: str, R_w: float) -> Comparison:
    """Fig. 12 metrics from lists of ``DriveResult`` with TRCTL off and on."""
    lo, ln = pool(off, "resultant"), pool(on, "resultant")
    to, tn = pool(off, "torque"), pool(on, "torque")
    groups = _table(lo, ln, to, tn, GROUPS)
    tables = {"resultant/pooled": groups, "resultant/starboard": _table(lo, ln, to, tn, STARBOARD)}
    has_hub = all("hub" in r.samples for r in [*off, *on])
    ho, hn = (pool(off, "hub"), pool(on, "hub")) if has_hub else (np.full((1, 6), np.nan),) * 2
    if has_hub:
        tables["hub/pooled"] = _table(ho, hn, to, tn, GROUPS)
        tables["hub/starboard"] = _table(ho, hn, to, tn, STARBOARD)
    dur_off = float(np.mean([sum(st["duration"] for st in r.steps if "duration" in st) for r in off]))
    dur_on = float(np.mean([sum(st["duration"] for st in r.steps if "duration" in st) for r in on]))
    timeouts = sum(bool(st.get("timeout")) for r in [*off, *on] for st in r.steps)
    return Comparison(
        scenario=scenario, runs=len(on),
        load_off=lo.mean(0).tolist(), load_on=ln.mean(0).tolist(),
        torque_off=to.mean(0).tolist(), torque_on=tn.mean(0).tolist(), groups=groups,
        slip_off=slip(off).tolist(), slip_on=slip(on).tolist(),
        yaw_error_off_deg=heading_error_deg(off), yaw_error_on_deg=heading_error_deg(on),
        duration_off=dur_off, duration_on=dur_on, speed_ratio=dur_off / dur_on if dur_on else math.nan,
        wheelies_off=wheelie_counts(off), wheelies_on=wheelie_counts(on), timeouts=timeouts,
        telemetry_mbit_per_m_off=_mbit_per_m(off), telemetry_mbit_per_m_on=_mbit_per_m(on),
        load_tables=tables, lifted_off=lifted_fraction(off).tolist(), lifted_on=lifted_fraction(on).tolist(),
        hub_off=ho.mean(0).tolist(), hub_on=hn.mean(0).tolist(),
        current_off=_mean_abs(off, "current"), current_on=_mean_abs(on, "current"),
    )  # fmt: skip


def format_table(c: Comparison, paper: bool = True) -> str:
    """The Fig. 12 layout (loads N, torques N m), the paper's percentages beside ours: the contact
    resultant pooled over both sides, then the hub load cells on the starboard wheels as the paper
    measured them (``load_tables`` holds all four combinations), and the lifted-wheel fractions.

    Parameters: ``c`` — the comparison; ``paper`` — add the paper's absolute Fig. 12 values.
    """
    lines = [f"Load and torque reduction, scenario {c.scenario}, {c.runs} run(s) each (TRCTL off / on)"]
    tables = c.load_tables or {"resultant/pooled": c.groups}
    which = [k for k in ("resultant/pooled", "hub/starboard") if k in tables]
    for key in which:
        kind, wheels = key.split("/")
        what = "contact resultant" if kind == "resultant" else "hub load cell"
        side = "left and right pooled" if wheels == "pooled" else "starboard wheels only, as the paper"
        lines.append(f"loads: {what}, {side}")
        lines.append(f"{'group':<7} {'load off':>9} {'load on':>8} {'red.':>7} {'paper':>6} | "
                     f"{'torque off':>10} {'on':>7} {'red.':>7} {'paper':>6}")  # fmt: skip
        for gname, v in tables[key].items():
            p = PAPER_FIG12[gname]
            lines.append(
                f"{gname:<7} {v['load_off']:9.1f} {v['load_on']:8.1f} {100 * v['load_reduction']:6.1f}% "
                f"{p[2]:5.1f}% | {v['torque_off']:10.1f} {v['torque_on']:7.1f} "
                f"{100 * v['torque_reduction']:6.1f}% "
                f"{p[5]:5.1f}%"
            )
    others = [k for k in tables if k not in which]
    if others:
        red = "; ".join(
            f"{k}: " + " ".join(f"{g} {100 * v['load_reduction']:.1f}%" for g, v in tables[k].items())
            for k in others
        )
        lines.append(f"load reductions, {red}")
    lines.append("per wheel   " + " ".join(f"{n:>7}" for n in WHEEL_NAMES))
    for lab, arr in (("load off N", c.load_off), ("load on N", c.load_on), ("torque off", c.torque_off),
                     ("torque on", c.torque_on)):  # fmt: skip
        lines.append(f"{lab:<11} " + " ".join(f"{v:7.1f}" for v in arr))
    for lab, arr in (("hub off N", c.hub_off), ("hub on N", c.hub_on)):
        if arr:
            lines.append(f"{lab:<11} " + " ".join(f"{v:7.1f}" for v in arr))
    for lab, arr in (("|I| off A", c.current_off), ("|I| on A", c.current_on)):
        if arr:
            lines.append(f"{lab:<11} " + " ".join(f"{v:7.2f}" for v in arr))
    for lab, arr in (("lifted off%", c.lifted_off), ("lifted on %", c.lifted_on)):
        if arr:
            lines.append(f"{lab:<11} " + " ".join(f"{100 * v:7.1f}" for v in arr))
    lines.append(f"{'slip off %':<11} " + " ".join(f"{100 * v:7.2f}" for v in c.slip_off))
    lines.append(f"{'slip on %':<11} " + " ".join(f"{100 * v:7.2f}" for v in c.slip_on))
    lines.append(
        f"duration off {c.duration_off:.1f} s, on {c.duration_on:.1f} s (speed ratio {c.speed_ratio:.3f}); "
        f"|heading error| off {c.yaw_error_off_deg:.2f} deg, on {c.yaw_error_on_deg:.2f} deg; "
        f"wheelies on: {int(c.wheelies_on['count'])}; timeouts {c.timeouts}"
    )
    mo, mn = c.telemetry_mbit_per_m_off, c.telemetry_mbit_per_m_on
    lines.append(f"telemetry (8 Hz records, zstd Parquet) off {mo:.3f} Mbit/m, on {mn:.3f} Mbit/m "
                 f"({mn / mo:.2f}x; paper Table 2 flight: 0.7 vs 1.2 Mbit/m, 1.8x)")  # fmt: skip
    if paper:
        lines.append("paper Fig. 12 (Scarecrow, units not stated): all 140.9/138.2 load, 30.2/25.6 torque")
    return "\n".join(lines)


def plot_cdfs(off: list, on: list, out_dir: Path, wheel: int = 5) -> list[Path]:
    """Figs 10-11: cumulative distributions of ``wheel``'s (default RR) load and torque, off red, on green."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for key, fig_no, unit, what in (
        ("resultant", 10, "N", "resultant load"),
        ("torque", 11, "N m", "drive torque"),
    ):
        fig, ax = plt.subplots(figsize=(5, 3.5))
        for res, col, lab in ((off, "red", "TRCTL off"), (on, "green", "TRCTL on")):
            v = np.sort(pool(res, key)[:, wheel])
            if v.size:
                ax.plot(v, np.arange(1, v.size + 1) / v.size, color=col, label=lab)
        ax.set_xlabel(f"{WHEEL_NAMES[wheel]} {what} [{unit}]")
        ax.set_ylabel("cumulative fraction")
        ax.set_title(f"Fig. {fig_no}-style: {WHEEL_NAMES[wheel]} {what}")
        ax.legend()
        fig.tight_layout()
        p = out_dir / f"fig{fig_no}_{WHEEL_NAMES[wheel].lower()}_{key}_cdf.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def run_comparison(scenario: str, runs: int, plant: str | Any = "scarecrow", length_scale: float = 1.0,
                   progress: bool = True, geom=None) -> tuple[Comparison, list, list]:  # fmt: skip
    """Drive ``scenario`` ``runs`` times with TRCTL off and on (seeded runs 0..runs-1)."""
    from ..core.geometry import RoverGeometry
    from ..sim.scenarios import get, run_scenario

    sc = get(scenario)
    g = geom or RoverGeometry.preset("curiosity")
    total = 2 * runs * sum(abs(getattr(p, "length", 0.0)) for p in sc.plan(g)) * length_scale
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(total, 2), unit="m", desc=f"{scenario} x{runs} off/on", leave=False)
    off: list[DriveResult] = []
    on: list[DriveResult] = []
    for k in range(runs):
        for flag, acc in ((False, off), (True, on)):
            r, _ = run_scenario(sc, geom=g, plant=plant, trctl=flag, run=k, length_scale=length_scale,
                                progress=(lambda d: bar.update(round(d, 4))) if bar else None)  # fmt: skip
            acc.append(r)
    if bar:
        bar.close()
    return compare_runs(off, on, scenario, g.R_w), off, on
