"""Time histories of physics runs, and the Fig. 13 wheelie case (paper Sec. 6, Fig. 13).

``plot_time_history(runs, path)`` draws, for one or more ``DriveResult`` (labelled), the left bogie
angle, the LM wheel's height above its start, the LM normal load and estimated drive current, and the
wheelie-suppression flags, against the distance driven. ``wheelie_case(...)`` runs the Fig. 13
configuration three ways (TRCTL off; TRCTL on, suppression off; TRCTL on, suppression on) and
``plot_wheelie_case`` writes the comparison PNG.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..sim.drive import DriveResult

__all__ = ["WHEELIE_CASES", "plot_time_history", "plot_wheelie_case", "wheelie_case"]

#: (label, trctl, suppression) of the three Fig. 13 runs.
WHEELIE_CASES = (
    ("TRCTL off", False, False),
    ("TRCTL on, suppression off", True, False),
    ("TRCTL on, suppression on", True, True),
)

_COLOURS = ("tab:gray", "tab:red", "tab:green", "tab:blue", "tab:orange")


def plot_time_history(runs: Mapping[str, object], path: Path, *, title: str = "") -> Path:
    """PNG of left-bogie angle, LM load and current and the LM/LR suppression flags vs distance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    for k, (label, r) in enumerate(runs.items()):
        s = r.samples  # type: ignore[attr-defined]
        c = _COLOURS[k % len(_COLOURS)]
        x = s["odometry"]
        axs[0].plot(x, np.degrees(s["rho"][:, 0]), color=c, label=label)
        axs[1].plot(x, s["normal"][:, 2], color=c)
        axs[2].plot(x, s["current"][:, 2], color=c)
        axs[3].plot(x, s["wheelie"][:, 0].astype(float) + 0.04 * k, color=c)
    axs[0].set_ylabel("left bogie rho [deg]\n(+ raises LM)")
    axs[1].set_ylabel("LM normal load [N]")
    axs[2].set_ylabel("LM current [A]")
    axs[3].set_ylabel("f_wheelie_lm")
    axs[3].set_xlabel("distance driven [m]")
    axs[0].legend(fontsize=8)
    if title:
        axs[0].set_title(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def wheelie_case(*, plant: str = "scarecrow", length_scale: float = 1.0, geom=None) -> dict[str, DriveResult]:
    """The Fig. 13 scenario (``trctl.sim.scenarios`` "wheelie") driven three ways (``WHEELIE_CASES``)."""
    from ..sim.scenarios import run_scenario

    out: dict[str, DriveResult] = {}
    for label, trctl, supp in WHEELIE_CASES:
        r, _ = run_scenario("wheelie", geom=geom, plant=plant, trctl=trctl, wheelie=supp,
                            length_scale=length_scale)  # fmt: skip
        out[label] = r
    return out


def plot_wheelie_case(runs: Mapping[str, object], path: Path) -> Path:
    """Fig. 13-style comparison PNG of ``wheelie_case`` runs."""
    peak = {k: math.degrees(float(r.samples["rho"][:, 0].max())) for k, r in runs.items()}  # type: ignore[attr-defined]
    t = "Fig. 13 case (LF at a rock, LM cresting one); peak rho " + ", ".join(
        f"{v:.1f}" for v in peak.values()
    )
    return plot_time_history(runs, path, title=t + " deg")
