"""A one-page plot of a telemetry table (``trctl replay --plot``): commands, speed ratio, attitude and
suspension, contact angles, against time."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

__all__ = ["plot_telemetry"]

_WHEELS = ("lf", "lm", "lr", "rf", "rm", "rr")


def plot_telemetry(columns: Mapping[str, np.ndarray], path: str | Path, *, title: str = "") -> Path:
    """Write a PNG of telemetry ``columns`` (``trctl.telemetry`` fields): the wheel-rate commands
    (rad/s), the TRCTL speed ratio with the TRCTL-active samples, roll, pitch and the suspension angles
    (deg), and the contact angles (deg), all against time from the first record (s). Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = {k: np.asarray(v) for k, v in columns.items()}
    t = np.asarray(c["time"], dtype=float)
    t = t - (t[np.isfinite(t)][0] if np.isfinite(t).any() else 0.0)
    deg = 180.0 / math.pi
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True, constrained_layout=True)
    for w in _WHEELS:
        ax[0].plot(t, c[f"f_theta_dot_cmd_{w}"], lw=1, label=w.upper())
    ax[0].set_ylabel("wheel-rate command [rad/s]")
    ax[0].legend(ncol=6, fontsize=8, loc="upper right")
    ax[1].plot(
        t, c["f_trctl_speed_ratio"], lw=1, color="tab:green", label="speed ratio (commanded / Ackermann)"
    )
    active = c["f_trctl_active"].astype(bool)
    ax[1].fill_between(t, 0, 1, where=active, color="tab:green", alpha=0.12, step="mid",
                       transform=ax[1].get_xaxis_transform(), label="TRCTL active")  # fmt: skip
    ax[1].set_ylabel("speed ratio [-]")
    ax[1].legend(fontsize=8, loc="lower right")
    for k, lab in (("roll", "roll"), ("pitch", "pitch"), ("differential", "differential"),
                   ("bogie_l", "bogie left"), ("bogie_r", "bogie right")):  # fmt: skip
        ax[2].plot(t, c[k] * deg, lw=1, label=lab)
    ax[2].set_ylabel("attitude, suspension [deg]")
    ax[2].legend(ncol=5, fontsize=8, loc="upper right")
    for w in _WHEELS:
        ax[3].plot(t, c[f"f_contact_angle_{w}"] * deg, lw=1, label=w.upper())
    ax[3].set_ylabel("contact angle [deg]")
    ax[3].set_xlabel("time since the first record [s]")
    ax[3].legend(ncol=6, fontsize=8, loc="upper right")
    for a in ax:
        a.grid(alpha=0.3)
    if title:
        ax[0].set_title(title)
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
