"""Sec. 5 checks of one drive: contact-angle estimates against the known terrain, and a modelled drive
torque per wheel from the motor current beside the contact angle.

The paper (Sec. 5): "driving on flat terrain should result in small and zero-mean estimated contact
angles, whereas the front left wheel driving over a hemisphere should (all else being equal) result
in a clear signature for that wheel only", and "the current, voltage, and wheel contact angle estimates
were also used to plot modeled torque on each wheel".

``contact_check(columns, terrain=...)`` summarises the estimated contact angle of each wheel over the
driving samples (rows of drive steps that are not turns in place, without ``f_contact_fail``): mean,
SD, RMS, peak |eta| and the *signature*: the peak |eta| after a ``SIGNATURE_WINDOW_S`` moving average
(2 s, well under the ~7 s a wheel takes to climb the testbed dome at 4 cm/s), which keeps a climb
that lasts and drops the sample-to-sample noise of the estimate, in
degrees. The terrain is ``"flat"``, ``("dome", wheel)`` or taken from a
``trctl simulate`` log's ``scenario`` metadata (``terrain_of``). Flat passes when every wheel's
|mean| <= ``FLAT_MEAN_TOL_DEG`` and RMS <= ``FLAT_RMS_TOL_DEG``; the dome passes when the wheel over the
dome has the largest signature and at least ``DOME_RATIO`` times the next largest (the signature on
one wheel only). Other terrains are summarised without a verdict.

``modelled_torque(columns, motor)`` (N m at the wheel, signed by the commanded wheel rate, conventions
§8): from current, ``(I - I0) kt N eta_g`` (``MotorModel``, the testbed's documented motor model by
default), or with ``voltage_*`` columns (V) the power balance ``eta_g V I / |theta_dot|`` where the
commanded rate is above ``MotorModel.min_rate``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..io.telemetry import SUFFIXES

__all__ = [
    "DOME_RATIO",
    "FLAT_MEAN_TOL_DEG",
    "FLAT_RMS_TOL_DEG",
    "SIGNATURE_WINDOW_S",
    "MotorModel",
    "contact_check",
    "driving_mask",
    "modelled_torque",
    "terrain_of",
    "torque_check",
]

FLAT_MEAN_TOL_DEG = 1.0
FLAT_RMS_TOL_DEG = 2.0
DOME_RATIO = 1.5
SIGNATURE_WINDOW_S = 2.0
_WHEELS = tuple(s.upper() for s in SUFFIXES)


@dataclass(frozen=True)
class MotorModel:
    """Drive motor: torque constant ``kt`` (N m / A at the motor), ``gear_ratio``, ``gear_efficiency``,
    ``no_load_current`` (A); ``min_rate`` (rad/s) below which the power balance is not used. Defaults:
    the physics testbed's (``trctl.sim.mujoco.plant.PlantConfig``)."""

    kt: float = 0.025
    gear_ratio: float = 1500.0
    gear_efficiency: float = 0.5
    no_load_current: float = 0.05
    min_rate: float = 0.01

    @classmethod
    def from_plant(cls, cfg: Any) -> MotorModel:
        """The model of a ``PlantConfig``."""
        return cls(kt=cfg.motor_kt, gear_ratio=cfg.gear_ratio, gear_efficiency=cfg.gear_efficiency,
                   no_load_current=cfg.no_load_current)  # fmt: skip


def _f(c: Mapping[str, np.ndarray], name: str) -> np.ndarray | None:
    return np.asarray(c[name], dtype=np.float64) if name in c else None


def driving_mask(c: Mapping[str, np.ndarray]) -> np.ndarray:
    """Rows of drive steps (``step_id >= 0``) that are not turns in place (``cmd_radius != 0``)."""
    n = len(next(iter(c.values()))) if c else 0
    m = np.ones(n, dtype=bool)
    if "step_id" in c:
        m &= np.asarray(c["step_id"]) >= 0
    if "cmd_radius" in c:
        m &= np.asarray(c["cmd_radius"], dtype=np.float64) != 0.0
    return m


def terrain_of(metadata: Mapping[str, str]) -> str | tuple[str, str] | None:
    """The terrain of a ``trctl simulate`` log from its ``scenario`` metadata: ``"flat"``, ``("dome",
    wheel)``, another terrain name, or None when unknown."""
    raw = metadata.get("scenario")
    if raw is None:
        return None
    try:
        name = json.loads(raw)
    except (ValueError, TypeError):
        name = raw
    from ..sim.scenarios import SCENARIOS

    sc = SCENARIOS.get(str(name).strip().lower())
    if sc is None:
        return None
    kind, params = sc.terrain
    if kind == "dome":
        return ("dome", str(params.get("wheel", "RF")).upper())
    return str(kind)


def contact_check(
    c: Mapping[str, np.ndarray], *, terrain: str | tuple[str, str] | None = None
) -> dict[str, Any]:
    """Contact-angle summary and verdict (module docstring); JSON-ready."""
    m = driving_mask(c)
    t = _f(c, "time")
    dt = 0.125
    if t is not None:
        dd = np.diff(t[np.isfinite(t)])
        dd = dd[dd > 0]
        dt = float(np.median(dd)) if dd.size else dt
    win = max(1, round(SIGNATURE_WINDOW_S / dt))
    wheels: dict[str, Any] = {}
    for s, w in zip(SUFFIXES, _WHEELS, strict=True):
        eta = _f(c, f"f_contact_angle_{s}")
        if eta is None:
            wheels[w] = None
            continue
        ok = m & np.isfinite(eta)
        if f"f_contact_fail_{s}" in c:
            ok &= ~np.asarray(c[f"f_contact_fail_{s}"], dtype=bool)
        e = np.degrees(eta[ok])
        wheels[w] = {
            "n": int(e.size),
            "mean_deg": float(e.mean()) if e.size else None,
            "sd_deg": float(e.std(ddof=1)) if e.size > 1 else None,
            "rms_deg": float(np.sqrt(np.mean(e * e))) if e.size else None,
            "max_abs_deg": float(np.abs(e).max()) if e.size else None,
            "signature_deg": _signature(e, win),
        }
    terr = terrain if isinstance(terrain, str) or terrain is None else list(terrain)
    out: dict[str, Any] = {"terrain": terr, "wheels": wheels, "verdict": None, "reason": ""}
    have = {w: v for w, v in wheels.items() if v and v["rms_deg"] is not None}
    if not have:
        out["reason"] = "no contact-angle samples while driving"
        return out
    if terrain == "flat":
        bad = [
            w
            for w, v in have.items()
            if abs(v["mean_deg"]) > FLAT_MEAN_TOL_DEG or v["rms_deg"] > FLAT_RMS_TOL_DEG
        ]
        out["verdict"] = not bad
        out["reason"] = (
            f"flat: every wheel |mean| <= {FLAT_MEAN_TOL_DEG} deg and RMS <= {FLAT_RMS_TOL_DEG} deg"
            if not bad
            else f"flat, but {', '.join(bad)} exceed |mean| {FLAT_MEAN_TOL_DEG} or RMS {FLAT_RMS_TOL_DEG} deg"
        )
    elif isinstance(terrain, tuple) and terrain[0] == "dome":
        target = terrain[1]
        order = sorted(have, key=lambda w: have[w]["signature_deg"], reverse=True)
        top, nxt = order[0], (order[1] if len(order) > 1 else None)
        sig = {w: have[w]["signature_deg"] for w in have}
        ratio = sig[top] / sig[nxt] if nxt and sig[nxt] > 0 else math.inf
        out["signature_wheel"], out["signature_ratio"] = top, ratio if math.isfinite(ratio) else None
        out["verdict"] = bool(top == target and ratio >= DOME_RATIO)
        out["reason"] = (
            f"dome under {target}: largest contact-angle signature on {top}, {ratio:.2f}x the next ({nxt}); "
            f"pass needs {target} first and >= {DOME_RATIO}x"
        )
    else:
        out["reason"] = "terrain unknown or without an expected signature: summary only"
    return out


def _signature(e: np.ndarray, win: int) -> float | None:
    """Peak |moving average| of ``e`` over ``win`` samples (shorter series: their mean)."""
    if not e.size:
        return None
    w = min(win, e.size)
    avg = np.convolve(e, np.ones(w) / w, mode="valid")
    return float(np.abs(avg).max())


def modelled_torque(c: Mapping[str, np.ndarray], motor: MotorModel | None = None) -> dict[str, np.ndarray]:
    """Per wheel (Table 3 names) the modelled drive torque (N m), NaN where its columns are missing."""
    mm = motor or MotorModel()
    n = len(next(iter(c.values()))) if c else 0
    out: dict[str, np.ndarray] = {}
    for s, w in zip(SUFFIXES, _WHEELS, strict=True):
        cur = _f(c, f"current_{s}")
        if cur is None:
            out[w] = np.full(n, np.nan)
            continue
        rate = _f(c, f"f_theta_dot_cmd_{s}")
        sign = np.sign(rate) if rate is not None else np.ones(n)
        tau = np.maximum(np.abs(cur) - mm.no_load_current, 0.0) * mm.kt * mm.gear_ratio * mm.gear_efficiency
        volt = _f(c, f"voltage_{s}")
        if volt is not None and rate is not None:
            fast = np.abs(rate) > mm.min_rate
            with np.errstate(invalid="ignore", divide="ignore"):
                tp = mm.gear_efficiency * np.abs(volt * cur) / np.abs(rate)
            tau = np.where(fast & np.isfinite(tp), tp, tau)
        out[w] = sign * tau
    return out


def torque_check(c: Mapping[str, np.ndarray], motor: MotorModel | None = None) -> dict[str, Any]:
    """Per wheel: correlation of the modelled torque with the contact angle over the driving samples
    (the paper's "correspondence between the shape of the contact angle estimate curves and the drive
    torque curves"), and, where the log carries the testbed's true ``drive_torque_*``, the mean
    absolute error of the modelled |torque| against it (N m)."""
    m = driving_mask(c)
    tau = modelled_torque(c, motor)
    out: dict[str, Any] = {}
    for s, w in zip(SUFFIXES, _WHEELS, strict=True):
        eta = _f(c, f"f_contact_angle_{s}")
        t = tau[w]
        e: dict[str, Any] = {"mean_abs_torque_Nm": None, "corr_with_contact_angle": None,
                             "mae_vs_true_Nm": None, "mean_abs_true_Nm": None}  # fmt: skip
        ok = m & np.isfinite(t)
        if ok.any():
            e["mean_abs_torque_Nm"] = float(np.abs(t[ok]).mean())
        if eta is not None:
            k = ok & np.isfinite(eta)
            if k.sum() > 2 and np.std(t[k]) > 0 and np.std(eta[k]) > 0:
                e["corr_with_contact_angle"] = float(np.corrcoef(t[k], eta[k])[0, 1])
        true = _f(c, f"drive_torque_{s}")
        if true is not None:
            k = ok & np.isfinite(true)
            if k.any():
                e["mae_vs_true_Nm"] = float(np.abs(np.abs(t[k]) - np.abs(true[k])).mean())
                e["mean_abs_true_Nm"] = float(np.abs(true[k]).mean())
        out[w] = e
    return out
