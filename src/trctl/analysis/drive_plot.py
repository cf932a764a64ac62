"""The Sec. 5 panels of one drive (paper Sec. 5, Fig. 4 quantities): attitude angles and rates,
suspension angles and calculated rates, estimated contact angles per wheel beside the modelled drive
torque, commanded wheel rates against the Ackermann reference, drive currents, and the flags as a strip
(TRCTL active, PLANAR algorithm, contact / rate computation fails, wheelie corrections, timeout and
input faults). Drive-step boundaries are dashed vertical lines.

``plot_drive(columns, path, x="time"|"odometry", pinned=False)``; ``pinned=True`` fixes each panel's
magnitude axis to ``PINNED`` for every drive (values beyond are clipped at the frame), as the paper
did, so that drives compare at a glance. Angles in degrees, rates in deg/s, wheel speeds in cm/s
(Table 1's unit), currents in A, torques in N m. A panel whose columns are missing says so.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..io.telemetry import SUFFIXES
from .drive_checks import MotorModel, modelled_torque

__all__ = ["PANELS", "PINNED", "plot_drive"]

#: Fixed magnitude ranges of ``--pinned``, per panel.
PINNED: dict[str, tuple[float, float]] = {
    "attitude": (-30.0, 30.0),
    "attitude_rate": (-10.0, 10.0),
    "suspension": (-25.0, 25.0),
    "suspension_rate": (-10.0, 10.0),
    "contact": (-60.0, 60.0),
    "torque": (-300.0, 300.0),
    "wheel_rate": (-15.0, 15.0),
    "current": (0.0, 6.0),
}
PANELS = ("attitude", "attitude_rate", "suspension", "suspension_rate", "contact", "torque", "wheel_rate",
          "current", "flags")  # fmt: skip
_WHEELS = tuple(s.upper() for s in SUFFIXES)
_Series = tuple[str, "np.ndarray | None", str, dict[str, Any]]
_WCOL = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _f(c: Mapping[str, np.ndarray], name: str) -> np.ndarray | None:
    return np.asarray(c[name], dtype=np.float64) if name in c else None


def plot_drive(
    c: Mapping[str, np.ndarray],
    path: str | Path,
    *,
    x: str = "time",
    pinned: bool = False,
    title: str = "",
    motor: MotorModel | None = None,
) -> Path:
    """Write the Sec. 5 panels of the drive ``c`` (a column table) as a PNG at ``path`` (module
    docstring); ``x``: ``"time"`` (s) or ``"odometry"`` (m); ``motor`` for the modelled torque."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if x not in ("time", "odometry"):
        raise ValueError(f"x: 'time' or 'odometry', got {x!r}")
    n = len(next(iter(c.values()))) if c else 0
    xs = _f(c, x)
    xlabel = "time (s)" if x == "time" else "odometry (m)"
    if xs is None:
        xs, xlabel = np.arange(n) / 8.0, f"sample / 8 Hz (s; no {x} column)"
    fig, axs = plt.subplots(len(PANELS), 1, figsize=(11, 2.1 * len(PANELS)), sharex=True)
    ax = dict(zip(PANELS, axs, strict=True))

    def lines(
        key: str, series: list[tuple[str, np.ndarray | None, str, dict[str, Any]]], ylabel: str
    ) -> None:
        a = ax[key]
        drawn = False
        for label, y, col, kw in series:
            if y is not None and np.isfinite(y).any():
                a.plot(xs, y, color=col, label=label, **({"lw": 0.9} | kw))
                drawn = True
        if not drawn:
            a.text(0.5, 0.5, f"no {key.replace('_', ' ')} columns", transform=a.transAxes, ha="center",
                   va="center", color="0.4")  # fmt: skip
        a.set_ylabel(ylabel, fontsize=8)
        if pinned and key in PINNED:
            a.set_ylim(*PINNED[key])
        a.grid(True, alpha=0.3)
        if drawn:
            a.legend(fontsize=7, ncol=6, loc="upper right")

    deg = np.degrees

    def d(name: str) -> np.ndarray | None:
        v = _f(c, name)
        return None if v is None else deg(v)

    blue, orange, green = "tab:blue", "tab:orange", "tab:green"
    att: list[_Series] = [("roll", d("roll"), blue, {}), ("pitch", d("pitch"), orange, {})]
    att.append(("yaw - yaw0", _rel(d("yaw")), green, {}))
    lines("attitude", att, "attitude (deg)")
    frame = "world"
    for k in "xyz":
        v = _f(c, f"f_rover_{k}_rate")
        if v is not None and np.isfinite(v).any():
            frame = "rover"
    rates: list[_Series] = [
        (f"{frame} {k} rate", d(f"f_{frame}_{k}_rate"), col, {})
        for k, col in zip("xyz", (blue, orange, green), strict=True)
    ]
    lines("attitude_rate", rates, "attitude rate (deg/s)")
    sus: list[_Series] = [("left bogie", d("bogie_l"), blue, {}), ("right bogie", d("bogie_r"), orange, {})]
    sus.append(("differential", d("differential"), green, {}))
    lines("suspension", sus, "suspension (deg)")
    sr: list[_Series] = [
        ("left bogie", d("f_bogie_l_rate"), blue, {}),
        ("right bogie", d("f_bogie_r_rate"), orange, {}),
    ]
    sr.append(("differential", d("f_differential_rate"), green, {}))
    lines("suspension_rate", sr, "calculated suspension rate (deg/s)")
    per_wheel = list(zip(_WHEELS, SUFFIXES, _WCOL, strict=True))
    lines(
        "contact",
        [(w, d(f"f_contact_angle_{s}"), col, {}) for w, s, col in per_wheel],
        "estimated contact angle (deg)",
    )
    tau = modelled_torque(c, motor)
    lines(
        "torque",
        [(w, tau[w], col, {}) for w, _, col in per_wheel],
        "modelled drive torque\nfrom current (N m)",
    )
    wr: list[_Series] = [(f"{w} cmd", _f(c, f"f_wheel_rate_cmd_{s}"), col, {}) for w, s, col in per_wheel]
    wr += [
        (f"{w} Ackermann", _f(c, f"f_wheel_rate_ack_{s}"), col, {"ls": ":", "lw": 0.8})
        for w, s, col in per_wheel
    ]
    lines("wheel_rate", wr, "wheel speed (cm/s)\nsolid cmd, dotted Ackermann")
    lines("current", [(w, _f(c, f"current_{s}"), col, {}) for w, s, col in per_wheel], "drive current (A)")
    _flags(ax["flags"], c, xs)
    _step_marks(axs, c, xs)
    axs[-1].set_xlabel(xlabel)
    axs[0].set_title(title or "drive", fontsize=10)
    fig.tight_layout()
    p = Path(path)
    fig.savefig(p, dpi=90)
    plt.close(fig)
    return p


def _rel(y: np.ndarray | None) -> np.ndarray | None:
    if y is None:
        return None
    f = y[np.isfinite(y)]
    return y - f[0] if f.size else y


def _flags(a: Any, c: Mapping[str, np.ndarray], xs: np.ndarray) -> None:
    rows: list[tuple[str, np.ndarray | None]] = [
        ("TRCTL active", _any(c, ["f_trctl_active"])),
        ("PLANAR", None if "f_trctl_algorithm" not in c else np.asarray(c["f_trctl_algorithm"]) == 1),
        ("contact fail", _any(c, [f"f_contact_fail_{s}" for s in SUFFIXES])),
        ("rate fail", _any(c, [f"f_rate_fail_{s}" for s in SUFFIXES])),
    ]
    rows += [(f"wheelie {w.upper()}", _any(c, [f"f_wheelie_{w}"])) for w in ("lm", "lr", "rm", "rr")]
    rows += [("timeout", _any(c, ["f_fault_timeout"])), ("input fault", _any(c, ["f_input_fault"]))]
    labels = []
    for k, (name, v) in enumerate(rows):
        labels.append(name if v is not None else f"{name} (n/a)")
        if v is not None and v.any():
            a.fill_between(xs, k - 0.4, k + 0.4, where=v, step="mid", color="tab:red", alpha=0.8, lw=0)
    a.set_yticks(range(len(rows)), labels, fontsize=6)
    a.set_ylim(-0.6, len(rows) - 0.4)
    a.set_ylabel("flags", fontsize=8)
    a.grid(True, axis="x", alpha=0.3)


def _any(c: Mapping[str, np.ndarray], names: list[str]) -> np.ndarray | None:
    have = [np.asarray(c[n], dtype=bool) for n in names if n in c]
    if not have:
        return None
    return np.logical_or.reduce(have)


def _step_marks(axs: Any, c: Mapping[str, np.ndarray], xs: np.ndarray) -> None:
    if "step_id" not in c:
        return
    sid = np.asarray(c["step_id"])
    starts = np.flatnonzero((sid >= 0) & np.concatenate([[True], sid[1:] != sid[:-1]]))
    for a in axs:
        for i in starts:
            a.axvline(xs[i], color="0.3", ls="--", lw=0.7, alpha=0.7)
