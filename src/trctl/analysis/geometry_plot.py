"""Side and top view of a rover's linkage on flat ground (``trctl geometry show --plot``)."""

from __future__ import annotations

from pathlib import Path

from ..core.geometry import WHEEL_NAMES, RoverGeometry
from ..core.linkage import linkage_points

__all__ = ["plot_linkage"]


def plot_linkage(g: RoverGeometry, path: str | Path) -> Path:
    """Write a PNG of ``g``'s linkage in the user's frame (conventions §2, §9): the side view (x
    forward, height up) with the rocker and bogie links, pivots, wheels and contact points, and the top
    view (left side up) with the wheels, steerable ones marked. Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    lp = linkage_points(g)
    w, R = lp.wheels, g.R_w
    fig, (side, top) = plt.subplots(2, 1, figsize=(8, 8.5), constrained_layout=True)
    dx, dz = lp.differential
    bx, bz = lp.bogie
    # side view: height = -z (z down, conventions §2)
    xs = [w[:, 0].min() - 1.6 * R, w[:, 0].max() + 1.6 * R]
    side.plot(xs, [0, 0], color="0.4", lw=1, label="ground")
    for i in range(0, 6, 2):
        side.add_patch(Circle((w[i, 0], -w[i, 2]), R, fill=False, color="tab:gray", lw=1.2))
    for k in lp.rocker_wheels:
        side.plot([dx, w[k, 0]], [-dz, -w[k, 2]], color="tab:blue", lw=3, solid_capstyle="round")
    side.plot([dx, bx], [-dz, -bz], color="tab:blue", lw=3, label="rocker", solid_capstyle="round")
    for j, k in enumerate(lp.bogie_wheels):
        side.plot([bx, w[k, 0]], [-bz, -w[k, 2]], color="tab:orange", lw=3, solid_capstyle="round",
                  label="bogie" if j == 0 else None)  # fmt: skip
    side.plot([dx], [-dz], "o", color="k", ms=8, label="rocker pivot D (differential)")
    side.plot([bx], [-bz], "s", color="k", ms=7, label="bogie pivot B")
    side.plot(w[::2, 0], -w[::2, 2], "+", color="k", ms=9, label="wheel centres")
    side.plot(lp.contacts[::2, 0], lp.contacts[::2, 2], "v", color="tab:red", ms=8, label="contact points")
    side.plot([0], [0], "x", color="tab:green", ms=9, mew=2, label="body origin O")
    for i in range(0, 6, 2):
        side.annotate(WHEEL_NAMES[i], (w[i, 0], -w[i, 2] + R), textcoords="offset points", xytext=(0, 4),
                      ha="center", fontsize=9)  # fmt: skip
    side.set_aspect("equal")
    side.set_xlabel("x, forward [m]")
    side.set_ylabel("height above ground [m]")
    side.set_title(
        f"{g.name}: side view from the left, flat ground" + (" (reversed rover)" if g.reversed else "")
    )
    top_h = max(-dz, -float(w[:, 2].min()) + R)
    side.set_ylim(-0.1 * top_h, 1.75 * top_h)  # room for the legend above the linkage
    side.legend(loc="upper center", fontsize=8, ncol=4)
    side.grid(alpha=0.3)
    # top view: y right, drawn with the left side up (seen from above)
    for i in range(6):
        steer = g.steerable[i] if not g.reversed else g.steerable[5 - i]
        top.add_patch(Rectangle((w[i, 0] - R, w[i, 1] - 0.2 * R), 2 * R, 0.4 * R,
                                color="tab:purple" if steer else "tab:gray", alpha=0.7))  # fmt: skip
        top.annotate(WHEEL_NAMES[i], (w[i, 0], w[i, 1]), textcoords="offset points", xytext=(0, 10),
                     ha="center", fontsize=9)  # fmt: skip
    top.plot([], [], "s", color="tab:purple", alpha=0.7, label="steerable wheel")
    top.plot([], [], "s", color="tab:gray", alpha=0.7, label="fixed wheel")
    top.plot(lp.contacts[:, 0], lp.contacts[:, 1], "v", color="tab:red", ms=7, label="contact points")
    top.plot([dx, dx], [w[:, 1].min() * 0.6, w[:, 1].max() * 0.6], "o--", color="k", ms=6,
             label="rocker pivots (differential axis)")  # fmt: skip
    top.plot([0], [0], "x", color="tab:green", ms=9, mew=2, label="body origin O")
    top.set_aspect("equal")
    top.set_ylim(w[:, 1].max() + 2.5 * R, w[:, 1].min() - 2.5 * R)  # left (y < 0) up
    top.set_xlabel("x, forward [m]")
    top.set_ylabel("y, right [m] (left side up)")
    top.set_title("top view")
    top.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8)  # beside: the middle is busy
    top.grid(alpha=0.3)
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
