"""Figures of a trend (paper Figs 14-22): red = before, green = after, as in the paper.

``write_figures(result, folder)`` draws each figure with matplotlib (Agg backend, imported here only)
and returns ``{name: PNG bytes}``, also writing ``folder/<name>.png`` when a folder is given. A figure
whose data are missing in both periods still comes out, with a note saying which columns it needs.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .trend import KIND_TIP, Period, TrendResult, nonstraight_heading_error, period_ratio, unintended_yaw

__all__ = ["COLORS", "FIGURES", "write_figures"]

#: Period colours: the paper's red (TRCTL disabled, before) and green (enabled, after).
COLORS = ("tab:red", "tab:green")
_MAX_POINTS = 20_000


def _samples(per: Period, name: str) -> np.ndarray:
    parts = []
    for d, m in zip(per.drives, per.masks, strict=True):
        if name in d.s_series and m.any():
            parts.append(d.s_series[name][m[d.s_step]])
    return np.concatenate(parts) if parts else np.zeros(0)


def _thin(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = np.arange(y.size)
    if y.size > _MAX_POINTS:
        k = int(np.ceil(y.size / _MAX_POINTS))
        return x[::k], y[::k]
    return x, y


def _note(ax: Any, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=9, color="0.4")


def _legend(ax: Any) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)


def _fig14(res: TrendResult, plt: Any) -> Any:
    fig, ax = plt.subplots(figsize=(7, 4))
    drawn = False
    for per, col in zip(res.periods, COLORS, strict=True):
        r = period_ratio(per)
        if r.size:
            drawn = True
            ax.hist(np.clip(r, 0.0, 1.2), bins=48, range=(0.0, 1.2), color=col, alpha=0.5,
                    label=f"{per.label}: mean {r.mean():.3f}, N = {r.size}")  # fmt: skip
            ax.axvline(r.mean(), color=col, ls="--", lw=1)
    if not drawn:
        _note(ax, "no speed-ratio samples (TRCTL never active, or no f_wheel_rate_cmd/ack columns)")
    ax.set_xlabel("TRCTL speed ratio (commanded / Ackermann speed), clipped to [0, 1.2]")
    ax.set_ylabel("samples")
    ax.set_title("Fig. 14: TRCTL speed ratio")
    _legend(ax)
    return fig


def _chained(per: Period) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """x, y, elevation and cumulative path of the selected samples, each drive starting where the
    previous one ended (the period as one traverse)."""
    xs, ys, es = [], [], []
    ox = oy = oe = 0.0
    for d, m in zip(per.drives, per.masks, strict=True):
        if "x" not in d.s_series or not m.any():
            continue
        sel = m[d.s_step]
        x, y, e = d.s_series["x"][sel], d.s_series["y"][sel], d.s_series["elev"][sel]
        f = np.isfinite(x) & np.isfinite(y) & np.isfinite(e)
        if not f.any():
            continue
        x, y, e = x[f], y[f], e[f]
        xs.append(x - x[0] + ox)
        ys.append(y - y[0] + oy)
        es.append(e - e[0] + oe)
        ox, oy, oe = xs[-1][-1], ys[-1][-1], es[-1][-1]
    if not xs:
        z = np.zeros(0)
        return z, z, z, z
    x, y, e = np.concatenate(xs), np.concatenate(ys), np.concatenate(es)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    return x, y, e, s


def _fig15(res: TrendResult, plt: Any) -> Any:
    fig, ax = plt.subplots(2, 1, figsize=(7, 7))
    drawn = False
    for per, col in zip(res.periods, COLORS, strict=True):
        x, y, e, s = _chained(per)
        if x.size:
            drawn = True
            ax[0].plot(x, y, color=col, lw=1, label=per.label)
            ax[1].plot(s, e, color=col, lw=1, label=per.label)
    if not drawn:
        for a in ax:
            _note(a, "needs position columns (sim_x/sim_y/sim_z or x/y/z)")
    ax[0].set_xlabel("x, initial heading (m)")
    ax[0].set_ylabel("y, right of it (m)")
    ax[0].invert_yaxis()  # world y points right of the heading: seen from above
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[0].set_title("Fig. 15: path (drives chained) and elevation change")
    ax[1].set_xlabel("path length (m)")
    ax[1].set_ylabel("elevation change (m)")
    for a in ax:
        _legend(a)
        a.grid(True, alpha=0.3)
    return fig


def _series_fig(res: TrendResult, plt: Any, names: list[tuple[str, str]], title: str) -> Any:
    fig, ax = plt.subplots(len(names), 1, figsize=(8, 2.4 * len(names)), sharex=False)
    for a, (name, ylabel) in zip(ax, names, strict=True):
        drawn = False
        for per, col in zip(res.periods, COLORS, strict=True):
            y = _samples(per, name)
            if y.size:
                drawn = True
                xs, ys = _thin(y)
                a.plot(xs, ys, color=col, lw=0.6, label=f"{per.label} (N = {y.size})")
        if not drawn:
            _note(a, f"no {name} column")
        a.set_ylabel(ylabel)
        a.grid(True, alpha=0.3)
        _legend(a)
    ax[-1].set_xlabel("sample (drive-step samples, drives in order)")
    ax[0].set_title(title)
    fig.tight_layout()
    return fig


def _fig16(res: TrendResult, plt: Any) -> Any:
    return _series_fig(
        res, plt, [("roll", "roll (deg)"), ("pitch", "pitch (deg)")], "Fig. 16: roll and pitch"
    )


def _fig17(res: TrendResult, plt: Any) -> Any:
    names = [("bogie_l", "left bogie (deg)"), ("bogie_r", "right bogie (deg)"),
             ("differential", "differential (deg)")]  # fmt: skip
    return _series_fig(res, plt, names, "Fig. 17: suspension angles")


def _fig18(res: TrendResult, plt: Any) -> Any:
    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    drawn = False
    for per, col in zip(res.periods, COLORS, strict=True):
        hm, hs = per.cat("head_mean"), per.cat("head_sd")
        ok = np.isfinite(hm)
        if ok.any():
            drawn = True
            ax[0].plot(hm[ok], ".", color=col, ms=4, label=f"{per.label} (N = {int(ok.sum())})")
            ax[1].plot(hs[ok], ".", color=col, ms=4, label=per.label)
    if not drawn:
        _note(ax[0], "no straight arcs with yaw and cmd_radius")
    ax[0].set_ylabel("mean heading error (deg)")
    ax[1].set_ylabel("SD of heading error (deg)")
    ax[1].set_xlabel("straight arc")
    ax[0].set_title("Fig. 18: heading error of straight arcs")
    for a in ax:
        a.grid(True, alpha=0.3)
        _legend(a)
    return fig


def _fig19(res: TrendResult, plt: Any) -> Any:
    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    drawn = False
    for per, col in zip(res.periods, COLORS, strict=True):
        he, dh = nonstraight_heading_error(per), per.cat("delta_heading")
        ok = np.isfinite(he)
        if ok.any():
            drawn = True
            ax[0].plot(dh[ok], he[ok], ".", color=col, ms=4, label=per.label)
            b = np.trunc(dh[ok]).astype(int)
            u, k = np.unique(b, return_counts=True)
            ax[1].bar(u + (-0.2 if col == COLORS[0] else 0.2), k, width=0.4, color=col, label=per.label)
    if not drawn:
        _note(ax[0], "needs the step_delta_heading column (and non-straight arcs)")
    ax[0].set_ylabel("|heading error| (deg)")
    ax[1].set_ylabel("arcs")
    ax[1].set_xlabel("commanded delta heading (deg; bars: reduced to an integer)")
    ax[0].set_title("Fig. 19: heading error vs commanded delta heading, non-straight arcs")
    for a in ax:
        a.grid(True, alpha=0.3)
        _legend(a)
    return fig


def _binned(tilt: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ok = np.isfinite(tilt) & np.isfinite(v)
    b = np.floor(tilt[ok]).astype(int)
    if not b.size:
        z = np.zeros(0)
        return z, z, z
    u, inv, k = np.unique(b, return_inverse=True, return_counts=True)
    s = np.bincount(inv, weights=v[ok])
    return u.astype(float), k.astype(float), s / k


def _tilt_fig(res: TrendResult, plt: Any, value: Callable[[Period], np.ndarray], what: str, title: str,
              need: str, raw: bool) -> Any:  # fmt: skip
    n = 3 if raw else 2
    fig, ax = plt.subplots(n, 1, figsize=(8, 2.5 * n))
    drawn = False
    for per, col in zip(res.periods, COLORS, strict=True):
        v, tilt = value(per), per.cat("tilt")
        u, k, m = _binned(tilt, v)
        if u.size:
            drawn = True
            ax[0].plot(u + 0.5, k, "o-", color=col, ms=3, label=per.label)
            ax[-1].plot(u + 0.5, m, "o-", color=col, ms=3, label=per.label)
            if raw:
                ok = np.isfinite(v)
                ax[1].plot(v[ok], ".", color=col, ms=3, label=per.label)
    if not drawn:
        _note(ax[0], need)
    ax[0].set_ylabel("steps per 1 deg bin")
    ax[-1].set_ylabel(f"average {what}")
    ax[-1].set_xlabel("average tilt over the step, 1 deg bins (deg)")
    if raw:
        ax[1].set_ylabel(what)
        ax[1].set_xlabel("measurement")
    ax[0].set_title(title)
    for a in ax:
        a.grid(True, alpha=0.3)
        _legend(a)
    fig.tight_layout()
    return fig


def _fig20(res: TrendResult, plt: Any) -> Any:
    title = "Fig. 20: unintended yaw vs average tilt, non-TIP arcs"
    return _tilt_fig(res, plt, unintended_yaw, "unintended yaw (deg)", title, "needs yaw, roll, pitch", False)


def _fig21(res: TrendResult, plt: Any) -> Any:
    def slip(per: Period) -> np.ndarray:
        return per.cat("slip") * 100.0

    title = "Fig. 21: wheel slip vs average tilt, non-TIP arcs >= 0.35 m"
    return _tilt_fig(
        res, plt, slip, "wheel slip (%)", title, "needs slip_* or position columns, roll, pitch", True
    )


def _fig22(res: TrendResult, plt: Any) -> Any:
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    drawn = False
    for per, col in zip(res.periods, COLORS, strict=True):
        cm = per.cat("cur_mean")
        ok = np.isfinite(cm).all(axis=1) if cm.size else np.zeros(0, bool)
        kind = per.cat("kind")
        if ok.any():
            drawn = True
            v = cm[ok]
            lab = f"{per.label} (N = {int(ok.sum())} steps, {int((kind[ok] == KIND_TIP).sum())} TIP)"
            for a, y in zip(ax, (v.mean(axis=1), v.max(axis=1), v.std(axis=1, ddof=1)), strict=True):
                a.plot(y, ".", color=col, ms=4, label=lab)
                a.axhline(float(y.mean()), color=col, lw=1, ls="--")
    if not drawn:
        _note(ax[0], "no step with all six current_* columns")
    ax[0].set_ylabel("mean over wheels (A)")
    ax[1].set_ylabel("max over wheels (A)")
    ax[2].set_ylabel("SD over wheels (A)")
    ax[2].set_xlabel("drive step")
    ax[0].set_title("Fig. 22: per-step average current of the six wheels (dashed: period mean)")
    for a in ax:
        a.grid(True, alpha=0.3)
        _legend(a)
    return fig


#: name -> (caption, drawing function)
FIGURES: dict[str, tuple[str, Callable[[TrendResult, Any], Any]]] = {
    "fig14_speed_ratio": ("Fig. 14 - TRCTL speed ratio (mean, N)", _fig14),
    "fig15_path_elevation": ("Fig. 15 - path and elevation change", _fig15),
    "fig16_roll_pitch": ("Fig. 16 - roll and pitch", _fig16),
    "fig17_suspension": ("Fig. 17 - suspension angles", _fig17),
    "fig18_straight_heading_error": ("Fig. 18 - heading error mean and SD per straight arc", _fig18),
    "fig19_heading_vs_delta": ("Fig. 19 - heading error vs commanded delta heading", _fig19),
    "fig20_yaw_vs_tilt": ("Fig. 20 - unintended yaw vs average tilt (1 deg bins)", _fig20),
    "fig21_slip_vs_tilt": ("Fig. 21 - wheel slip vs average tilt (1 deg bins)", _fig21),
    "fig22_currents": ("Fig. 22 - per-step current mean, max, SD over the six wheels", _fig22),
}


def write_figures(res: TrendResult, folder: str | Path | None = None, *, dpi: int = 100) -> dict[str, bytes]:
    """Draw every figure of ``FIGURES``; returns ``{name: PNG bytes}`` and writes ``folder/name.png``
    when ``folder`` is given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out: dict[str, bytes] = {}
    d = Path(folder) if folder is not None else None
    if d is not None:
        d.mkdir(parents=True, exist_ok=True)
    for name, (_, draw) in FIGURES.items():
        fig = draw(res, plt)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
        plt.close(fig)
        out[name] = buf.getvalue()
        if d is not None:
            (d / f"{name}.png").write_bytes(out[name])
    return out
