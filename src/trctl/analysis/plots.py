"""Figures in the style of the paper's Fig. 7: ideal wheel rates beside the algorithm's output.

matplotlib with the Agg backend (no display needed); every function writes a PNG and returns its path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..core.geometry import WHEEL_NAMES

__all__ = ["fig7"]


def fig7(run: Any, path: str | Path, *, title: str | None = None) -> Path:
    """Fig. 7 layout for a ``trctl.sim.kinematic.KinematicRun``: top, the six ideal no-slip rates
    (paper contact definition, "perfect knowledge", left) beside the real algorithm's rates
    (``contact_angles`` + ``wheel_rates``, flat-ground approximation, true sensor signals, right);
    bottom, the matching contact angles (the paper: "the juxtaposition of the contact angle and angular
    rate plots was crucial"). The ideal rates are at the simulator's speed, the algorithm's have its
    fastest wheel at the cap; samples where a contact jumps (a rock edge) are left blank."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ca, w = run.algorithm()
    mask = run.smooth[:, None] & ~run.lifted
    x = run.s
    fig, ax = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    series = [
        (ax[0, 0], run.theta_dot_paper, "ideal wheel rate [rad/s]", "simulation, perfect knowledge"),
        (ax[0, 1], w.theta_dot, "TRCTL wheel rate [rad/s]", "TRCTL (flat-ground approximation)"),
        (ax[1, 0], np.degrees(run.eta_paper), "ideal contact angle [deg]", None),
        (ax[1, 1], np.degrees(ca.eta), "estimated contact angle [deg]", None),
    ]
    for a, data, ylabel, head in series:
        for i, name in enumerate(WHEEL_NAMES):
            a.plot(x, np.where(mask[:, i], data[:, i], np.nan), label=name, lw=1.2)
        a.set_ylabel(ylabel)
        a.grid(True, alpha=0.3)
        if head:
            a.set_title(head)
    ylo = min(np.nanmin(np.where(mask, run.theta_dot_paper, np.nan)), np.nanmin(w.theta_dot))
    yhi = max(np.nanmax(np.where(mask, run.theta_dot_paper, np.nan)), np.nanmax(w.theta_dot))
    pad = 0.05 * (yhi - ylo + 1e-12)
    for a in ax[0]:
        a.set_ylim(ylo - pad, yhi + pad)
    for a in ax[1]:
        a.set_xlabel("distance travelled [m]")
    ax[0, 0].legend(ncol=3, fontsize=8)
    fig.suptitle(
        title or f"{run.geom.name}: {run.terrain.name or run.terrain.kind}, radius {run.cmd.radius} m"
    )
    fig.tight_layout()
    p = Path(path)
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p
