"""Compiled engine of the core: the algorithm of ``contact._contact_numpy`` and ``rates._rates_block``
in numba, structure-of-arrays, vectorised across samples.

The numpy functions are the readable reference; ``tests/test_kernel.py`` proves both agree to 1e-12
(flags exactly) on random and bad inputs, ``tests/test_sample.py`` that the one-sample path equals the
batch path bit for bit. Everything here is in the internal (paper) frame; the public functions convert
(conventions §9), except ``sample_kernel``, which converts a reversed rover itself.

Layout. Samples go in tiles of ``TILE``. A scalar pass copies one tile's inputs into a scratch array
with one row of ``TILE`` values per quantity; then every pass is a loop over the tile with no calls and
no memory touched but the scratch array, which LLVM turns into SIMD code: the input screening (the
validity rules of ``contact.input_valid``), the per-sample trigonometry, one pass per wheel for its
chain, contact angle or rows and step-(1) candidate, the argmin over the six candidates, step (2).
Wheel loops sit outside sample loops (LLVM vectorises innermost loops only) and scratch offsets are
unsigned (numba then emits no negative-index wrap, which hides the addresses from the vectoriser). A
last scalar pass writes the outputs and takes the few samples that need the cap rules 2-4 (``_rules``)
through the sample-by-sample code. Libm's sin, cos and atan are scalar calls that block this, so
``sincos`` and ``atan`` are fdlibm's polynomials (the coefficients of glibc's and of the C yardstick's
fast build) evaluated branch-free: within 2.3e-16 of numpy's sin and cos for |x| <= 1e5 (2 ulp for
|x| <= 4; the kernels only see |x| < 2) and 2 ulp of numpy's arctan (``tests/test_kernel.py``), far
inside the 1e-12 the kernels are held to against the numpy reference.

Size: about 900 lines for one job, the compiled twin of ``contact`` and ``rates``; the passes of
both kernels share one tile scratch layout and its helpers, which stay defined once here.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from .tolerances import CAP_TOL, PSI_MAX, SINGULAR

if TYPE_CHECKING:
    from .geometry import RoverGeometry

#: Samples per tile: the scratch rows of one tile (about 100 x TILE doubles) stay in L1/L2.
TILE = 32


def _jit(f):
    return njit(cache=True, nogil=True, error_model="numpy")(f)


def _inline(f):
    # inlined in numba's IR: LLVM does not inline numba's calls by itself, and a call in a loop keeps
    # the loop scalar
    return njit(cache=True, nogil=True, error_model="numpy", inline="always")(f)


# ------------------------------------------------------------------------------------------ polynomials
_TWO_OVER_PI = 6.36619772367581382433e-01
_SHIFT = 6755399441055744.0  # 1.5 * 2**52: adding and subtracting it rounds to the nearest integer
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of pi/2: k * _PIO2_1 is exact for |k| < 2**20
_PIO2_1T = 6.07710050650619224932e-11  # pi/2 - _PIO2_1
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@_inline
def sincos(x):
    """(sin x, cos x) for finite |x| < 2**20 pi/2: Cody-Waite reduction by pi/2 and fdlibm's
    ``__kernel_sin``/``__kernel_cos``; no branches, so it vectorises."""
    k = (x * _TWO_OVER_PI + _SHIFT) - _SHIFT
    r = (x - k * _PIO2_1) - k * _PIO2_1T
    q = np.int64(k)
    z = r * r
    s = r + (z * r) * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * (z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))))
    odd = (q & 1) != 0
    s0 = c if odd else s
    c0 = s if odd else c
    sn = -s0 if (q & 2) != 0 else s0
    cn = -c0 if ((q + 1) & 2) != 0 else c0
    return sn, cn


_ATANHI = (
    4.63647609000806093515e-01,
    7.85398163397448278999e-01,
    9.82793723247329054082e-01,
    1.57079632679489655800e00,
)
_ATANLO = (
    2.26987774529616870924e-17,
    3.06161699786838301793e-17,
    1.39033110312309984516e-17,
    6.12323399573676603587e-17,
)
_AT = (
    3.33333333333329318027e-01,
    -1.99999999998764832476e-01,
    1.42857142725034663711e-01,
    -1.11111104054623557880e-01,
    9.09088713343650656196e-02,
    -7.69187620504482999495e-02,
    6.66107313738753120669e-02,
    -5.83357013379057348645e-02,
    4.97687799461593236017e-02,
    -3.65315727442169155270e-02,
    1.62858201153657823623e-02,
)
_H0, _H1, _H2, _H3 = _ATANHI
_L0, _L1, _L2, _L3 = _ATANLO
_T0, _T1, _T2, _T3, _T4, _T5, _T6, _T7, _T8, _T9, _T10 = _AT


@_inline
def atan(x):
    """fdlibm's ``atan`` (< 1 ulp) with its five argument ranges chosen by selects, not branches."""
    a = abs(x)
    t1 = a < 0.4375
    t2 = a < 0.6875
    t3 = a < 1.1875
    t4 = a < 2.4375
    num = a if t1 else (2.0 * a - 1.0 if t2 else (a - 1.0 if t3 else (a - 1.5 if t4 else -1.0)))
    den = 1.0 if t1 else (2.0 + a if t2 else (a + 1.0 if t3 else (1.0 + 1.5 * a if t4 else a)))
    hi = 0.0 if t1 else (_H0 if t2 else (_H1 if t3 else (_H2 if t4 else _H3)))
    lo = 0.0 if t1 else (_L0 if t2 else (_L1 if t3 else (_L2 if t4 else _L3)))
    t = num / den
    z = t * t
    w = z * z
    s1 = z * (_T0 + w * (_T2 + w * (_T4 + w * (_T6 + w * (_T8 + w * _T10)))))
    s2 = w * (_T1 + w * (_T3 + w * (_T5 + w * (_T7 + w * _T9))))
    return math.copysign(hi - ((t * (s1 + s2) - lo) - t), x)


# ------------------------------------------------------------------------------------------ scratch rows
# One row of TILE doubles per quantity (flags as 1.0 / 0.0); per-wheel quantities take six rows.
_WX, _WY, _WZ, _BD, _RDL, _RDR = 0, 1, 2, 3, 4, 5
_CB, _SB, _CL, _SL, _CR, _SR = 6, 7, 8, 9, 10, 11  # cos/sin of beta, beta + rho_l, -beta + rho_r
_OK = 12  # wheel inputs valid (6)
_PSI = 18  # psi, 0 where invalid (6)
# contact
_V0, _VOK, _FB, _ETA, _CF = 24, 27, 28, 34, 40  # v_body (3), its validity, fallback (6), eta (6), failed (6)
# rates
_E, _EOK = 24, 30  # eta, 0 where invalid (6); its validity (6)
_P, _Q, _S, _QQ, _X, _Z, _W, _KEY, _VAL = 36, 42, 48, 54, 60, 66, 72, 78, 84  # rows, candidates (6 each)
_BK, _BX, _BZ, _BW, _BI = 90, 91, 92, 93, 94  # the chosen candidate: |key|, xdot, zdot, omega_z, index
_TD = 95  # step (2) rates at the chosen candidate (6)
_ZERO = 101  # zeros
_FAST = 102  # the chosen candidate is valid, every input too, and every rate within the cap
_ROWS = 103


@_inline
def _finite(x):
    return (x - x) == 0.0  # NaN and +-inf give NaN; cheaper than isnan + isinf in the loop


@_inline
def _put(S, u, wx, wy, wz, b, bd, rl, rr, rdl, rdr, p0, p1, p2, p3, p4, p5):
    """One sample's raw inputs into column u of the scratch rows (``_screen`` then checks them)."""
    T = TILE
    S[_WX * T + u] = wx
    S[_WY * T + u] = wy
    S[_WZ * T + u] = wz
    S[_BD * T + u] = bd
    S[_RDL * T + u] = rdl
    S[_RDR * T + u] = rdr
    S[_CB * T + u] = b
    S[_CL * T + u] = rl
    S[_CR * T + u] = rr
    S[_PSI * T + u] = p0
    S[(_PSI + 1) * T + u] = p1
    S[(_PSI + 2) * T + u] = p2
    S[(_PSI + 3) * T + u] = p3
    S[(_PSI + 4) * T + u] = p4
    S[(_PSI + 5) * T + u] = p5


@_jit
def _screen(S, m, lim):
    """Validity of the tile's inputs (``contact.input_valid``): per-wheel flags, and the angles the
    trigonometry pass takes (beta, beta + rho_l, -beta + rho_r, psi; 0 where invalid)."""
    T = TILE
    w = lim[4]  # |x| <= w is False for NaN: the rate bounds also reject non-finite rates
    bmax = lim[2]
    rmax = lim[3]
    for u in range(m):
        b = S[_CB * T + u]
        rl = S[_CL * T + u]
        rr = S[_CR * T + u]
        sok = (abs(S[_BD * T + u]) <= w) & (abs(S[_WX * T + u]) <= w) & (abs(S[_WY * T + u]) <= w)
        sok = sok & (abs(S[_WZ * T + u]) <= w) & (abs(b) <= bmax)
        b0 = b if sok else 0.0
        okl = _finite(rl) & (abs(rl) <= rmax)
        okr = _finite(rr) & (abs(rr) <= rmax)
        bl = okl & (abs(S[_RDL * T + u]) <= w)
        br = okr & (abs(S[_RDR * T + u]) <= w)
        S[_CB * T + u] = b0  # the trigonometry pass replaces the angles by their cosines
        S[_CL * T + u] = b0 + rl if okl else 0.0
        S[_CR * T + u] = -b0 + rr if okr else 0.0
        f = 1.0 if sok else 0.0
        fl = 1.0 if sok & bl else 0.0
        fr = 1.0 if sok & br else 0.0
        S[_OK * T + u] = f  # the wheels' flags before their steering angle is checked
        S[(_OK + 1) * T + u] = f
        S[(_OK + 2) * T + u] = fl
        S[(_OK + 3) * T + u] = fr
        S[(_OK + 4) * T + u] = fl
        S[(_OK + 5) * T + u] = fr
    for j in range(6):  # the wheel loop outside: LLVM vectorises only innermost loops
        for u in range(m):
            p = S[(_PSI + j) * T + u]
            ok = (S[(_OK + j) * T + u] != 0.0) & _finite(p) & (abs(p) < PSI_MAX)
            S[(_OK + j) * T + u] = 1.0 if ok else 0.0
            S[(_PSI + j) * T + u] = p if ok else 0.0


@_jit
def _gather(S, i0, m, omega, beta, beta_dot, rho, rho_dot, psi, lim):
    for u in range(m):
        i = np.uint64(i0 + u)
        _put(
            S,
            u,
            omega[i, 0],
            omega[i, 1],
            omega[i, 2],
            beta[i],
            beta_dot[i],
            rho[i, 0],
            rho[i, 1],
            rho_dot[i, 0],
            rho_dot[i, 1],
            psi[i, 0],
            psi[i, 1],
            psi[i, 2],
            psi[i, 3],
            psi[i, 4],
            psi[i, 5],
        )
    _screen(S, m, lim)


@_jit
def _trig(S, m):
    T = TILE
    for u in range(m):
        sb, cb = sincos(S[_CB * T + u])
        sl, cl = sincos(S[_CL * T + u])
        sr, cr = sincos(S[_CR * T + u])
        S[_CB * T + u] = cb
        S[_SB * T + u] = sb
        S[_CL * T + u] = cl
        S[_SL * T + u] = sl
        S[_CR * T + u] = cr
        S[_SR * T + u] = sr


@_inline
def _wheel_rows(j):
    """Wheel j's scratch offsets, as unsigned integers (numba then emits no negative-index wrap, and
    LLVM sees the addresses as affine in the sample): cos and sin of its link pitch (the rocker's for
    the front wheels, whose sin is then sgn * sin(beta)), its bogie rate (a zero row for the front
    wheels), its steering angle; and the side's sign and the rocker pitch's sin sign."""
    T = TILE
    left = j % 2 == 0
    sgn = 1.0 if left else -1.0
    if j >= 2:
        oc = (_CL if left else _CR) * T
        os = (_SL if left else _SR) * T
        od = (_RDL if left else _RDR) * T
        ssg = 1.0
    else:
        oc = _CB * T
        os = _SB * T
        od = _ZERO * T
        ssg = sgn
    return np.uint64(oc), np.uint64(os), np.uint64(od), np.uint64((_PSI + j) * T), sgn, ssg


@_inline
def _chain(S, u, oc, os, od, op, sgn, ssg, L0, L1, L2, L3, L4, Dx, Dz):
    """Chain of a wheel (kinematics.chain, known_motion) at column u, offsets from ``_wheel_rows``:
    position, link pitch, steering trigonometry, the velocity part known from the rates and the link's
    angular velocity y."""
    T = TILE
    v = np.uint64(u)
    cr = S[_CB * T + u]  # rocker pitch sgn*beta: cos is even, sin odd
    sr = sgn * S[_SB * T + u]
    ca = S[oc + v]
    sa = ssg * S[os + v]
    rd = S[od + v]
    sp, cp = sincos(S[op + v])
    wx = S[_WX * T + u]
    wy = S[_WY * T + u]
    wr = sgn * S[_BD * T + u]
    r2x = ca * L2 + sa * L4
    r2z = -sa * L2 + ca * L4
    r1x = cr * L0 + sr * L1 + r2x
    r1z = -sr * L0 + cr * L1 + r2z
    Ax = Dx + r1x
    Ay = L3
    Az = Dz + r1z
    Vx = wy * Az + wr * r1z + rd * r2z
    Vy = -wx * Az
    Vz = wx * Ay - wy * Ax - wr * r1x - rd * r2x
    return Ax, Ay, ca, sa, cp, sp, Vx, Vy, Vz, wx, wy + wr + rd


# ------------------------------------------------------------------------------------------ contact
@_jit
def _contact_wheels(S, m, min_speed, L, lim):
    """Eqs 16-40 for the six wheels of a tile."""
    T = TILE
    Dx, Dz = lim[0], lim[1]
    for j in range(6):
        L0, L1, L2, L3, L4 = L[0, j], L[1, j], L[2, j], L[3, j], L[4, j]
        oc, os, od, op, sgn, ssg = _wheel_rows(j)
        U = np.uint64
        ook, ofb, oeta, ocf = U((_OK + j) * T), U((_FB + j) * T), U((_ETA + j) * T), U((_CF + j) * T)
        for u in range(m):
            Ax, Ay, ca, sa, cp, sp, Vx, Vy, Vz, _, _ = _chain(
                S, u, oc, os, od, op, sgn, ssg, L0, L1, L2, L3, L4, Dx, Dz
            )
            v = np.uint64(u)
            wz = S[_WZ * T + u]
            Vx += S[_V0 * T + u] - wz * Ay
            Vy += S[(_V0 + 1) * T + u] + wz * Ax
            Vz += S[(_V0 + 2) * T + u]
            vxw = ca * cp * Vx + sp * Vy - sa * cp * Vz
            vzw = sa * Vx + ca * Vz
            ratio = vzw / vxw
            good = (S[ook + v] != 0.0) & (S[_VOK * T + u] != 0.0)
            good = good & (abs(vxw) >= min_speed) & _finite(ratio)
            e = -atan(ratio if good else 0.0)
            S[oeta + v] = e if good else S[ofb + v]
            S[ocf + v] = 0.0 if good else 1.0


@_inline
def _contact_screen(S, u, v0, v1, v2, f0, f1, f2, f3, f4, f5):
    T = TILE
    ok = _finite(v0) & _finite(v1) & _finite(v2)
    S[_V0 * T + u] = v0
    S[(_V0 + 1) * T + u] = v1
    S[(_V0 + 2) * T + u] = v2
    S[_VOK * T + u] = 1.0 if ok else 0.0
    fs = (f0, f1, f2, f3, f4, f5)
    for j in range(6):
        f = fs[j]
        S[(_FB + j) * T + u] = f if _finite(f) else 0.0  # a NaN fallback must not leak out as an estimate


@_jit
def contact_batch(
    omega, beta, beta_dot, rho, rho_dot, psi, v_body, fallback, min_speed, L, lim, eta, failed, valid
):
    """Contact angles of every sample into ``eta`` (N, 6), ``failed`` (N, 6) and, unless ``valid`` has
    no row per sample, the wheels' input validity into ``valid`` (N, 6) (``contact.input_valid``)."""
    n = beta.shape[0]
    T = TILE
    S = np.empty(_ROWS * T)
    S[_ZERO * T : (_ZERO + 1) * T] = 0.0
    for i0 in range(0, n, T):
        m = min(T, n - i0)
        _gather(S, i0, m, omega, beta, beta_dot, rho, rho_dot, psi, lim)
        for u in range(m):
            i = i0 + u
            iv = i if v_body.shape[0] > 1 else 0  # one row broadcasts over the samples
            ib = i if fallback.shape[0] > 1 else 0
            _contact_screen(
                S,
                u,
                v_body[iv, 0],
                v_body[iv, 1],
                v_body[iv, 2],
                fallback[ib, 0],
                fallback[ib, 1],
                fallback[ib, 2],
                fallback[ib, 3],
                fallback[ib, 4],
                fallback[ib, 5],
            )
        _trig(S, m)
        _contact_wheels(S, m, min_speed, L, lim)
        for u in range(m):
            i = np.uint64(i0 + u)
            for j in range(6):
                eta[i, j] = S[(_ETA + j) * T + u]
                failed[i, j] = S[(_CF + j) * T + u] != 0.0
        if valid.shape[0] == n:
            for u in range(m):
                i = np.uint64(i0 + u)
                for j in range(6):
                    valid[i, j] = S[(_OK + j) * T + u] != 0.0


# ------------------------------------------------------------------------------------------ rates
@_jit
def _rates_wheels(S, m, L, lim, Rw, cap, straight, radius, want, sing, sigma):
    """Rows (kinematics.rows) and the step-(1) candidate of each wheel (Sec. 2.7), for one tile."""
    T = TILE
    Dx, Dz = lim[0], lim[1]
    for j in range(6):
        sig = sigma[j]
        rc = Rw * sig * cap
        L0, L1, L2, L3, L4 = L[0, j], L[1, j], L[2, j], L[3, j], L[4, j]
        oc, os, od, op, sgn, ssg = _wheel_rows(j)
        U = np.uint64
        oe, oP, oQ, oS, oq = (
            U((_E + j) * T),
            U((_P + j) * T),
            U((_Q + j) * T),
            U((_S + j) * T),
            U((_QQ + j) * T),
        )
        oX, oZ, oW, oK, oV = (
            U((_X + j) * T),
            U((_Z + j) * T),
            U((_W + j) * T),
            U((_KEY + j) * T),
            U((_VAL + j) * T),
        )
        for u in range(m):
            Ax, Ay, ca, sa, cp, sp, Vx, Vy, Vz, wx, wly = _chain(
                S, u, oc, os, od, op, sgn, ssg, L0, L1, L2, L3, L4, Dx, Dz
            )
            v = np.uint64(u)
            se, ce = sincos(S[oe + v])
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
            P = ex0
            Q = ex2
            Sv = -ex0 * Ay + ex1 * Ax + Rw * ey2
            q = ex0 * Vx + ex1 * Vy + ex2 * Vz + Rw * (ey0 * wx + ey1 * wly)
            a1 = ez0
            a2 = ez2
            a3 = -ez0 * Ay + ez1 * Ax
            c = ez0 * Vx + ez1 * Vy + ez2 * Vz
            rhs1 = rc - q
            rhs2 = -c
            uu = P if straight else P * radius + Sv
            vv = a1 if straight else a1 * radius + a3
            det = uu * a2 - Q * vv
            inv = 1.0 / det  # one division for both unknowns
            kk = (rhs1 * a2 - Q * rhs2) * inv
            z = (uu * rhs2 - vv * rhs1) * inv
            ok = (abs(det) > sing) & (kk * want > 0.0) & _finite(kk) & _finite(z) & (sig != 0.0)
            S[oP + v] = P
            S[oQ + v] = Q
            S[oS + v] = Sv
            S[oq + v] = q
            S[oX + v] = kk if straight else radius * kk
            S[oZ + v] = z
            S[oW + v] = 0.0 if straight else kk
            S[oK + v] = abs(kk)
            S[oV + v] = 1.0 if ok else 0.0


@_jit
def _choose(S, m, Rw, cap):
    """The paper's choice, the slowest valid candidate (first on ties, like np.argmin), step (2) at it,
    and whether that needs none of rules 2-4 (``_FAST``)."""
    T = TILE
    for u in range(m):
        S[_BK * T + u] = np.inf
        S[_BI * T + u] = -1.0
        S[_BX * T + u] = 0.0
        S[_BZ * T + u] = 0.0
        S[_BW * T + u] = 0.0
    for j in range(6):
        for u in range(m):
            k = S[(_KEY + j) * T + u]
            take = (S[(_VAL + j) * T + u] != 0.0) & (k < S[_BK * T + u])
            S[_BK * T + u] = k if take else S[_BK * T + u]
            S[_BI * T + u] = float(j) if take else S[_BI * T + u]
            S[_BX * T + u] = S[(_X + j) * T + u] if take else S[_BX * T + u]
            S[_BZ * T + u] = S[(_Z + j) * T + u] if take else S[_BZ * T + u]
            S[_BW * T + u] = S[(_W + j) * T + u] if take else S[_BW * T + u]
    for j in range(6):
        for u in range(m):
            S[(_TD + j) * T + u] = (
                S[(_P + j) * T + u] * S[_BX * T + u]
                + S[(_Q + j) * T + u] * S[_BZ * T + u]
                + S[(_S + j) * T + u] * S[_BW * T + u]
                + S[(_QQ + j) * T + u]
            ) / Rw
    lim_cap = cap * (1.0 + CAP_TOL)
    for u in range(m):
        S[_FAST * T + u] = 1.0 if S[_BI * T + u] >= 0.0 else 0.0
    for j in range(6):
        for u in range(m):
            ok = (S[_FAST * T + u] != 0.0) & (S[(_OK + j) * T + u] != 0.0)
            ok = ok & (abs(S[(_TD + j) * T + u]) <= lim_cap)  # False for NaN
            S[_FAST * T + u] = 1.0 if ok else 0.0


@_inline
def _rates_put(S, u, e0, e1, e2, e3, e4, e5):
    T = TILE
    S[_E * T + u] = e0
    S[(_E + 1) * T + u] = e1
    S[(_E + 2) * T + u] = e2
    S[(_E + 3) * T + u] = e3
    S[(_E + 4) * T + u] = e4
    S[(_E + 5) * T + u] = e5


@_jit
def _rates_screen(S, m):
    """Contact angles that are not finite or not within (-pi/2, pi/2) are flagged and taken as 0."""
    T = TILE
    for j in range(6):
        for u in range(m):
            e = S[(_E + j) * T + u]
            ok = _finite(e) & (abs(e) < math.pi / 2)
            S[(_E + j) * T + u] = e if ok else 0.0
            S[(_EOK + j) * T + u] = 1.0 if ok else 0.0


@_jit
def _rules(S, u, Rw, cap, planar_td, planar_xdot, planar_wz, pk, td):
    """Rules 2-4 of ``trctl.core.rates`` for column u, sample by sample; returns (xdot, zdot, omega_z,
    limiting wheel, all six failed, fallback, scaled) and leaves the rates in ``td``."""
    T = TILE
    lim_cap = cap * (1.0 + CAP_TOL)
    all_ok = True
    for j in range(6):
        all_ok = all_ok and S[(_OK + j) * T + u] != 0.0
    best = int(S[_BI * T + u])
    use_planar = (not all_ok) or best < 0
    is_scaled = False
    xd = zd = wz = 0.0
    k = best
    if not use_planar:
        mx = 0.0
        for j in range(6):
            td[j] = S[(_TD + j) * T + u]
            mx = max(mx, abs(td[j]))
        xd = S[_BX * T + u]
        zd = S[_BZ * T + u]
        wz = S[_BW * T + u]
        if mx > lim_cap:  # rule 2: the slowest candidate that keeps every wheel within the cap
            fb = -1
            for c in range(6):
                if S[(_VAL + c) * T + u] == 0.0:
                    continue
                if fb >= 0 and S[(_KEY + c) * T + u] >= S[(_KEY + fb) * T + u]:
                    continue
                xc = S[(_X + c) * T + u]
                zc = S[(_Z + c) * T + u]
                wc = S[(_W + c) * T + u]
                feas = True
                for j in range(6):
                    t = (
                        S[(_P + j) * T + u] * xc
                        + S[(_Q + j) * T + u] * zc
                        + S[(_S + j) * T + u] * wc
                        + S[(_QQ + j) * T + u]
                    ) / Rw
                    if abs(t) > lim_cap:
                        feas = False
                        break
                if feas:
                    fb = c
            if fb >= 0:
                best = fb
                xd = S[(_X + fb) * T + u]
                zd = S[(_Z + fb) * T + u]
                wz = S[(_W + fb) * T + u]
                for j in range(6):
                    td[j] = (
                        S[(_P + j) * T + u] * xd
                        + S[(_Q + j) * T + u] * zd
                        + S[(_S + j) * T + u] * wz
                        + S[(_QQ + j) * T + u]
                    ) / Rw
                k = best
            else:  # rule 3: uniform scaling
                f = cap / mx
                am = 0
                for j in range(6):
                    td[j] *= f
                    if abs(td[j]) > abs(td[am]):
                        am = j
                xd *= f
                zd *= f
                wz *= f
                k = am
                is_scaled = True
        for j in range(6):
            if not _finite(td[j]):
                use_planar = True
                best = -1  # an overflowing motion is no candidate: flag all six below
    all_failed = best < 0 and all_ok
    if use_planar:  # rule 4
        for j in range(6):
            td[j] = planar_td[j]
        xd = planar_xdot
        zd = 0.0
        wz = planar_wz
        k = pk
        is_scaled = False
    return xd, zd, wz, k, all_failed, use_planar, is_scaled


@_inline
def _planar_index(planar_td):
    pk = 0
    for j in range(6):
        if abs(planar_td[j]) > abs(planar_td[pk]):
            pk = j
    return pk


@_inline
def _rates_out(S, u, Rw, cap, planar_td, planar_xdot, planar_wz, pk, td):
    """Column u's result: the chosen candidate where it is within the cap, else ``_rules``; clipped."""
    T = TILE
    for j in range(6):
        td[j] = S[(_TD + j) * T + u]
    if S[_FAST * T + u] != 0.0:
        res = (S[_BX * T + u], S[_BZ * T + u], S[_BW * T + u], int(S[_BI * T + u]), False, False, False)
    else:
        res = _rules(S, u, Rw, cap, planar_td, planar_xdot, planar_wz, pk, td)
    for j in range(6):
        td[j] = min(max(td[j], -cap), cap)
    return res


@_jit
def rates_batch(
    omega,
    beta,
    beta_dot,
    rho,
    rho_dot,
    psi,
    eta,
    L,
    lim,
    Rw,
    cap,
    straight,
    radius,
    direction,
    sigma,
    planar_td,
    planar_xdot,
    planar_wz,
    td_out,
    xd_out,
    zd_out,
    wz_out,
    k_out,
    failed,
    fallback,
    scaled,
):
    """Sec. 2.7 steps (1) and (2) with the cap rules of ``trctl.core.rates``, every sample, into the
    ``*_out`` arrays and ``failed`` (N, 6), ``fallback``, ``scaled`` (N,)."""
    n = beta.shape[0]
    T = TILE
    S = np.empty(_ROWS * T)
    S[_ZERO * T : (_ZERO + 1) * T] = 0.0
    td = np.empty(6)
    want = direction if straight else direction * (1.0 if radius > 0 else -1.0)
    sing = SINGULAR * (1.0 if straight else max(1.0, abs(radius)))
    pk = _planar_index(planar_td)
    for i0 in range(0, n, T):
        m = min(T, n - i0)
        _gather(S, i0, m, omega, beta, beta_dot, rho, rho_dot, psi, lim)
        for u in range(m):
            i = i0 + u if eta.shape[0] > 1 else 0  # one row broadcasts over the samples
            _rates_put(S, u, eta[i, 0], eta[i, 1], eta[i, 2], eta[i, 3], eta[i, 4], eta[i, 5])
        _rates_screen(S, m)
        _trig(S, m)
        _rates_wheels(S, m, L, lim, Rw, cap, straight, radius, want, sing, sigma)
        _choose(S, m, Rw, cap)
        for u in range(m):
            i = np.uint64(i0 + u)
            xd, zd, wz, k, all_failed, fb, sc = _rates_out(
                S, u, Rw, cap, planar_td, planar_xdot, planar_wz, pk, td
            )
            for j in range(6):
                td_out[i, j] = td[j]
                bad = (S[(_OK + j) * T + u] == 0.0) | (S[(_EOK + j) * T + u] == 0.0)
                failed[i, j] = bad | all_failed
            xd_out[i] = xd
            zd_out[i] = zd
            wz_out[i] = wz
            k_out[i] = k
            fallback[i] = fb
            scaled[i] = sc


# ------------------------------------------------------------------------------------------ one sample
#: ``sample_kernel`` inputs ``x``: omega (3), beta, beta_dot, rho (2), rho_dot (2), psi (6), fallback (6).
SAMPLE_IN = 21
#: ``sample_kernel`` constants ``par``: planar xdot, planar omega_z, flat-ground xdot of O, min_speed, R_w,
#: cap, straight, radius, direction, mode (0 idle, 1 contact angles and planar rates, 2 both steps),
#: reversed.
SAMPLE_PAR = 11
#: ``sample_kernel`` outputs: ``f`` eta (6), theta_dot (6), xdot, zdot, omega_z, limiting wheel;
#: ``b`` contact failed (6), inputs valid (6), rate failed (6), fallback, scaled.
SAMPLE_F, SAMPLE_B = 16, 20


@_jit
def sample_kernel(x, par, L, lim, sigma, planar_td, f, b):
    """Contact angles and wheel rates of one sample through the same passes as the batch kernels (so
    the results are the same bits), user frame in and out: a reversed rover (conventions §9) is turned
    here, exactly as ``frames`` turns the batch arrays."""
    T = TILE
    S = np.empty(_ROWS * T)
    S[_ZERO * T : (_ZERO + 1) * T] = 0.0
    pxd, pwz, v0, min_speed, Rw, cap = par[0], par[1], par[2], par[3], par[4], par[5]
    straight = par[6] != 0.0
    radius, direction, mode, rev = par[7], par[8], int(par[9]), par[10] != 0.0
    if rev:  # omega * (-1, -1, 1), rho and rho_dot -(right, left), psi and fallback in wheel order 5..0
        _put(
            S,
            0,
            -x[0],
            -x[1],
            x[2],
            x[3],
            x[4],
            -x[6],
            -x[5],
            -x[8],
            -x[7],
            x[14],
            x[13],
            x[12],
            x[11],
            x[10],
            x[9],
        )
        _contact_screen(S, 0, v0, 0.0, 0.0, -x[20], -x[19], -x[18], -x[17], -x[16], -x[15])
    else:
        _put(
            S,
            0,
            x[0],
            x[1],
            x[2],
            x[3],
            x[4],
            x[5],
            x[6],
            x[7],
            x[8],
            x[9],
            x[10],
            x[11],
            x[12],
            x[13],
            x[14],
        )
        _contact_screen(S, 0, v0, 0.0, 0.0, x[15], x[16], x[17], x[18], x[19], x[20])
    _screen(S, 1, lim)
    _trig(S, 1)
    _contact_wheels(S, 1, min_speed, L, lim)
    eta = np.empty(6)
    for j in range(6):
        eta[j] = S[(_ETA + j) * T]
        jo = 5 - j if rev else j
        b[6 + jo] = S[(_OK + j) * T] != 0.0
    if mode == 0:  # not driving: the caller's fallback (non-finite as 0), no estimate, no rates
        for j in range(6):
            fj = x[15 + j]
            f[j] = fj if _finite(fj) else 0.0
            f[6 + j] = 0.0
            b[j] = False
            b[12 + j] = False
        f[12] = f[13] = f[14] = 0.0
        f[15] = -1.0
        b[18] = True
        b[19] = False
        return
    for j in range(6):
        jo = 5 - j if rev else j
        f[jo] = -eta[j] if rev else eta[j]
        b[jo] = S[(_CF + j) * T] != 0.0
    td = np.empty(6)
    if mode == 1:
        k = _planar_index(planar_td)
        for j in range(6):
            td[j] = planar_td[j]
            b[12 + j] = False
        xd, zd, wz, fb, sc = pxd, 0.0, pwz, True, False
    else:
        _rates_put(S, 0, eta[0], eta[1], eta[2], eta[3], eta[4], eta[5])
        _rates_screen(S, 1)
        want = direction if straight else direction * (1.0 if radius > 0 else -1.0)
        sing = SINGULAR * (1.0 if straight else max(1.0, abs(radius)))
        _rates_wheels(S, 1, L, lim, Rw, cap, straight, radius, want, sing, sigma)
        _choose(S, 1, Rw, cap)
        xd, zd, wz, k, all_failed, fb, sc = _rates_out(
            S, 0, Rw, cap, planar_td, pxd, pwz, _planar_index(planar_td), td
        )
        for j in range(6):
            jo = 5 - j if rev else j
            b[12 + jo] = (S[(_OK + j) * T] == 0.0) | (S[(_EOK + j) * T] == 0.0) | all_failed
    for j in range(6):
        jo = 5 - j if rev else j
        f[6 + jo] = -td[j] if rev else td[j]
    f[12] = -xd if rev else xd
    f[13] = zd
    f[14] = wz
    f[15] = float(5 - k if (rev and k >= 0) else k)
    b[18] = fb
    b[19] = sc


# ------------------------------------------------------------------------------------------ typed entries
def _ro(a: np.ndarray) -> np.ndarray:
    """``a`` as a read-only C-contiguous float array: every call then has the same numba types, so each
    kernel is compiled (and cached) once."""
    a = np.ascontiguousarray(a, dtype=float)
    if a.flags.writeable:
        a = a.view()
        a.flags.writeable = False
    return a


def contact_into(
    state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    v_body: np.ndarray,
    fallback: np.ndarray,
    min_speed: float,
    L: np.ndarray,
    lim: np.ndarray,
    eta: np.ndarray,
    failed: np.ndarray,
    valid: np.ndarray,
) -> None:
    """Contact angles (internal frame) into ``eta``, ``failed``, ``valid`` (N, 6; a (0, 6) ``valid``
    skips it). ``state``: omega, beta, beta_dot, rho, rho_dot, psi as ``RoverState`` holds them;
    ``v_body`` (N, 3) or (1, 3); ``fallback`` (N, 6) or (1, 6)."""
    contact_batch(
        *(_ro(a) for a in state), _ro(v_body), _ro(fallback), float(min_speed), L, lim, eta, failed, valid
    )


def rates_into(
    state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    eta: np.ndarray,
    L: np.ndarray,
    lim: np.ndarray,
    command: tuple[float, float, bool, float, float],
    sigma: np.ndarray,
    planar: tuple[np.ndarray, float, float],
    out: tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
    ],
) -> None:
    """Wheel rates (internal frame) into ``out`` (theta_dot, xdot, zdot, omega_z, limiting wheel,
    failed, fallback, scaled; ``WheelRates``' shapes). ``eta`` (N, 6) or (1, 6); ``command``: R_w, cap,
    straight, radius (0 straight), direction; ``planar``: the planar theta_dot (6,), xdot, omega_z."""
    Rw, cap, straight, radius, direction = command
    rates_batch(
        *(_ro(a) for a in state),
        _ro(eta),
        L,
        lim,
        float(Rw),
        float(cap),
        bool(straight),
        float(radius),
        float(direction),
        _ro(sigma),
        _ro(planar[0]),
        float(planar[1]),
        float(planar[2]),
        *out,
    )


# ------------------------------------------------------------------------------------------ constants
@lru_cache(maxsize=64)
def link_table(geom: RoverGeometry) -> tuple[np.ndarray, np.ndarray]:
    """The constant arrays the kernels take for a geometry (see ``_chain``): ``L`` rows db_x, db_z,
    dw_x, dw_y, dw_z (6 each); ``lim``: Dx, Dz, beta_limit, rho_limit, rate_limit."""
    from .kinematics import links

    Lk = links(geom)
    L = np.ascontiguousarray(np.stack([Lk.db_x, Lk.db_z, Lk.dw_x, Lk.dw_y, Lk.dw_z]))
    lim = np.array([Lk.Dx, Lk.Dz, geom.beta_limit, geom.rho_limit, geom.rate_limit])
    L.flags.writeable = False
    lim.flags.writeable = False
    return L, lim
