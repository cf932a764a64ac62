"""Compiled hot path of the core: the same algorithm as ``contact._contact_internal`` and
``rates._rates_block``, one sample at a time in numba-compiled loops.

The numpy modules are the readable reference (and serve the verification entry points and the
simulators); this module exists because the 8 Hz controller needs a single sample in microseconds and
batch analysis needs millions of samples per second, which elementwise numpy cannot give for ~200
operations per wheel. ``tests/test_kernel.py`` proves both paths agree to 1e-12 on random and bad
inputs. Everything here is in the internal (paper) frame; the public functions convert (§9).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .tolerances import CAP_TOL, PSI_MAX, SINGULAR

try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a declared dependency; keep the numpy path usable
    njit = None

AVAILABLE = njit is not None


def _jit(f):
    return njit(cache=True, nogil=True, error_model="numpy")(f) if AVAILABLE else f


def _inline(f):
    return njit(cache=True, nogil=True, error_model="numpy", inline="always")(f) if AVAILABLE else f


@_inline
def _finite(x: float) -> bool:
    return (x - x) == 0.0  # NaN and +-inf give NaN; cheaper than isnan + isinf in the loop


@_inline
def _sample_setup(i, omega, beta, beta_dot, rho, lim):
    """Per-sample validity and the trigonometry shared by the wheels (rocker, both bogies)."""
    b = beta[i]
    w = lim[4]  # |x| <= w is False for NaN: the rate bounds also reject non-finite rates
    ok = abs(beta_dot[i]) <= w and abs(omega[i, 0]) <= w and abs(omega[i, 1]) <= w
    ok = ok and abs(omega[i, 2]) <= w and abs(b) <= lim[2]
    if not ok:
        b = 0.0
    cb = math.cos(b)
    sb = math.sin(b)
    rl = rho[i, 0]
    rr = rho[i, 1]
    okl = _finite(rl) and abs(rl) <= lim[3]
    okr = _finite(rr) and abs(rr) <= lim[3]
    al = b + rl if okl else 0.0
    ar = -b + rr if okr else 0.0
    return ok, okl, okr, cb, sb, math.cos(al), math.sin(al), math.cos(ar), math.sin(ar)


@_inline
def _wheel_setup(i, j, omega, beta_dot, rho_dot, psi, L, lim, ok, okl, okr, cb, sb, cal, sal, car, sar):
    """Chain of wheel j in sample i (kinematics.chain, known_motion): validity, position, steering
    trigonometry, the velocity part known from the rates, and the link's angular velocity. ``L`` rows:
    db_x, db_z, dw_x, dw_y, dw_z (6 each); ``lim``: Dx, Dz, beta_limit, rho_limit, rate_limit."""
    left = j % 2 == 0
    sgn = 1.0 if left else -1.0
    p = psi[i, j]
    ok = ok and _finite(p) and abs(p) < PSI_MAX
    rd = 0.0
    # rocker pitch sgn*beta: cos is even, sin odd
    cr = cb
    sr = sgn * sb
    ca = cr
    sa = sr
    if j >= 2:
        rd = rho_dot[i, 0] if left else rho_dot[i, 1]
        ok = ok and (okl if left else okr) and abs(rd) <= lim[4]
        ca = cal if left else car
        sa = sal if left else sar
    if not ok:
        return False, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if p == 0.0:  # straight driving and the fixed middle wheels: skip the trigonometry
        cp = 1.0
        sp = 0.0
    else:
        cp = math.cos(p)
        sp = math.sin(p)
    wx = omega[i, 0]
    wy = omega[i, 1]
    wr = sgn * beta_dot[i]
    r2x = ca * L[2, j] + sa * L[4, j]
    r2z = -sa * L[2, j] + ca * L[4, j]
    r1x = cr * L[0, j] + sr * L[1, j] + r2x
    r1z = -sr * L[0, j] + cr * L[1, j] + r2z
    Ax = lim[0] + r1x
    Ay = L[3, j]
    Az = lim[1] + r1z
    Vx = wy * Az + wr * r1z + rd * r2z
    Vy = -wx * Az
    Vz = wx * Ay - wy * Ax - wr * r1x - rd * r2x
    return True, Ax, Ay, ca, sa, cp, sp, Vx, Vy, Vz, wx, wy + wr + rd


@_jit
def contact_kernel(omega, beta, beta_dot, rho, rho_dot, psi, v_body, fallback, min_speed, L, lim):
    """Eqs 16-40 per sample and wheel; returns eta (N, 6), failed (N, 6) and whether each wheel's
    inputs were valid (N, 6) (``contact.input_valid``)."""
    n = beta.shape[0]
    eta = np.empty((n, 6))
    failed = np.empty((n, 6), dtype=np.bool_)
    valid = np.empty((n, 6), dtype=np.bool_)
    for i in range(n):
        vx0 = v_body[i, 0]
        vy0 = v_body[i, 1]
        vz0 = v_body[i, 2]
        v_ok = _finite(vx0) and _finite(vy0) and _finite(vz0)
        wz = omega[i, 2]
        sok, okl, okr, cb, sb, cal, sal, car, sar = _sample_setup(i, omega, beta, beta_dot, rho, lim)
        for j in range(6):
            ok, Ax, Ay, ca, sa, cp, sp, Vx, Vy, Vz, _, _ = _wheel_setup(
                i, j, omega, beta_dot, rho_dot, psi, L, lim, sok, okl, okr, cb, sb, cal, sal, car, sar
            )
            e = fallback[i, j]
            if not _finite(e):  # a NaN fallback must not leak out as an estimate
                e = 0.0
            bad = True
            if ok and v_ok:
                Vx += vx0 - wz * Ay
                Vy += vy0 + wz * Ax
                Vz += vz0
                vxw = ca * cp * Vx + sp * Vy - sa * cp * Vz
                vzw = sa * Vx + ca * Vz
                if abs(vxw) >= min_speed:
                    ratio = vzw / vxw
                    if _finite(ratio):
                        e = -math.atan(ratio)
                        bad = False
            eta[i, j] = e
            failed[i, j] = bad
            valid[i, j] = ok
    return eta, failed, valid


@_jit
def rates_kernel(
    omega, beta, beta_dot, rho, rho_dot, psi, eta, L, lim, Rw, cap, straight, radius, direction,
    sigma, planar_td, planar_xdot, planar_wz,
):  # fmt: skip
    """Sec. 2.7 steps (1) and (2) with the cap rules of ``trctl.rates`` per sample."""
    n = beta.shape[0]
    td_out = np.empty((n, 6))
    xd_out = np.empty(n)
    zd_out = np.empty(n)
    wz_out = np.empty(n)
    k_out = np.empty(n, dtype=np.int64)
    failed = np.zeros((n, 6), dtype=np.bool_)
    fallback = np.zeros(n, dtype=np.bool_)
    scaled = np.zeros(n, dtype=np.bool_)
    P = np.empty(6)
    Q = np.empty(6)
    S = np.empty(6)
    q = np.empty(6)
    xk = np.empty(6)
    zk = np.empty(6)
    wk = np.empty(6)
    key = np.empty(6)
    valid = np.empty(6, dtype=np.bool_)
    td = np.empty(6)
    want = direction if straight else direction * (1.0 if radius > 0 else -1.0)
    sing = SINGULAR * (1.0 if straight else max(1.0, abs(radius)))
    lim_cap = cap * (1.0 + CAP_TOL)
    pk = 0
    for j in range(6):
        if abs(planar_td[j]) > abs(planar_td[pk]):
            pk = j
    for i in range(n):
        all_ok = True
        sok, okl, okr, cb, sb, cal, sal, car, sar = _sample_setup(i, omega, beta, beta_dot, rho, lim)
        for j in range(6):
            ok, Ax, Ay, ca, sa, cp, sp, Vx, Vy, Vz, wx, wly = _wheel_setup(
                i, j, omega, beta_dot, rho_dot, psi, L, lim, sok, okl, okr, cb, sb, cal, sal, car, sar
            )
            e = eta[i, j]
            if not (_finite(e) and abs(e) < math.pi / 2):
                failed[i, j] = True
                e = 0.0
            if not ok:
                failed[i, j] = True
                all_ok = False
            if e == 0.0:
                ce = 1.0
                se = 0.0
            else:
                ce = math.cos(e)
                se = math.sin(e)
            cpce = cp * ce
            cpse = cp * se
            ex0 = ca * cpce - sa * se
            ex1 = sp * ce
            ex2 = -sa * cpce - ca * se
            ey0 = -ca * sp
            ey1 = cp
            ey2 = sa * sp
            ez0 = ca * cpse + sa * ce
            ez1 = sp * se
            ez2 = -sa * cpse + ca * ce
            P[j] = ex0
            Q[j] = ex2
            S[j] = -ex0 * Ay + ex1 * Ax + Rw * ey2
            q[j] = ex0 * Vx + ex1 * Vy + ex2 * Vz + Rw * (ey0 * wx + ey1 * wly)
            a1 = ez0
            a2 = ez2
            a3 = -ez0 * Ay + ez1 * Ax
            c = ez0 * Vx + ez1 * Vy + ez2 * Vz
            rhs1 = Rw * sigma[j] * cap - q[j]
            rhs2 = -c
            if straight:
                det = P[j] * a2 - Q[j] * a1
                x = (rhs1 * a2 - Q[j] * rhs2) / det if det != 0.0 else math.nan
                z = (P[j] * rhs2 - a1 * rhs1) / det if det != 0.0 else math.nan
                w = 0.0
                kk = x
            else:
                u = P[j] * radius + S[j]
                v = a1 * radius + a3
                det = u * a2 - Q[j] * v
                w = (rhs1 * a2 - Q[j] * rhs2) / det if det != 0.0 else math.nan
                z = (u * rhs2 - v * rhs1) / det if det != 0.0 else math.nan
                x = radius * w
                kk = w
            sk = 0.0 if math.isnan(kk) else (1.0 if kk > 0 else (-1.0 if kk < 0 else 0.0))
            valid[j] = abs(det) > sing and sk == want and _finite(kk) and _finite(z) and sigma[j] != 0.0
            xk[j] = x
            zk[j] = z
            wk[j] = w
            key[j] = abs(kk)
        # the paper's choice: the slowest valid candidate (first one on ties, like np.argmin)
        best = -1
        for j in range(6):
            if valid[j] and (best < 0 or key[j] < key[best]):
                best = j
        use_planar = (not all_ok) or best < 0
        is_scaled = False
        if not use_planar:
            mx = 0.0
            for j in range(6):
                td[j] = (P[j] * xk[best] + Q[j] * zk[best] + S[j] * wk[best] + q[j]) / Rw
                mx = max(mx, abs(td[j]))
            if mx > lim_cap:  # rule 2: the slowest candidate that keeps every wheel within the cap
                fb = -1
                for k in range(6):
                    if not valid[k] or (fb >= 0 and key[k] >= key[fb]):
                        continue
                    feas = True
                    for j in range(6):
                        t = (P[j] * xk[k] + Q[j] * zk[k] + S[j] * wk[k] + q[j]) / Rw
                        if abs(t) > lim_cap:
                            feas = False
                            break
                    if feas:
                        fb = k
                if fb >= 0:
                    best = fb
                    for j in range(6):
                        td[j] = (P[j] * xk[best] + Q[j] * zk[best] + S[j] * wk[best] + q[j]) / Rw
                    xd_out[i] = xk[best]
                    zd_out[i] = zk[best]
                    wz_out[i] = wk[best]
                    k_out[i] = best
                else:  # rule 3: uniform scaling
                    f = cap / mx
                    am = 0
                    for j in range(6):
                        td[j] *= f
                        if abs(td[j]) > abs(td[am]):
                            am = j
                    xd_out[i] = xk[best] * f
                    zd_out[i] = zk[best] * f
                    wz_out[i] = wk[best] * f
                    k_out[i] = am
                    is_scaled = True
            else:
                xd_out[i] = xk[best]
                zd_out[i] = zk[best]
                wz_out[i] = wk[best]
                k_out[i] = best
            for j in range(6):
                if not _finite(td[j]):
                    use_planar = True
                    best = -1  # an overflowing motion is no candidate: flag all six below
        if best < 0 and all_ok:
            for j in range(6):
                failed[i, j] = True
        if use_planar:  # rule 4
            for j in range(6):
                td[j] = planar_td[j]
            xd_out[i] = planar_xdot
            zd_out[i] = 0.0
            wz_out[i] = planar_wz
            k_out[i] = pk
            is_scaled = False
        for j in range(6):
            td_out[i, j] = min(max(td[j], -cap), cap)
        fallback[i] = use_planar
        scaled[i] = is_scaled
    return td_out, xd_out, zd_out, wz_out, k_out, failed, fallback, scaled


@lru_cache(maxsize=64)
def link_table(geom) -> tuple[np.ndarray, np.ndarray]:
    """The constant arrays the kernels take for a geometry (see ``_wheel_setup``)."""
    from .kinematics import links

    Lk = links(geom)
    L = np.ascontiguousarray(np.stack([Lk.db_x, Lk.db_z, Lk.dw_x, Lk.dw_y, Lk.dw_z]))
    lim = np.array([Lk.Dx, Lk.Dz, geom.beta_limit, geom.rho_limit, geom.rate_limit])
    return L, lim
