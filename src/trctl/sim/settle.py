"""Settling the rover on a terrain: the 3D kinematic simulator's pose solver (paper Sec. 2.8).

Everything here works in the internal (paper) frame (conventions §2-§5, §9) and in the world frame
of conventions §10 (z down, surface ``z = -h``). A pose is the world position of O, the attitude
``wd R_bd = R_z(yaw) R_y(pitch) R_x(roll)`` and the suspension angles; x, y and yaw are given by the
path, the six unknowns ``q = (z, roll, pitch, beta, rho1, rho2)`` are solved so that every wheel
touches the terrain.

**Wheel-terrain contact.** A wheel is a disc of radius R_w in its wheel plane (the x-z plane of the
wheel frame). Its rim point at angle phi is ``A + R_w W (sin phi, 0, cos phi)`` (W the wheel frame;
phi is measured from the wheel's z axis as the contact angle eta of conventions §7). The vertical
clearance of that point above the surface is ``c(phi) = -h(P_x, P_y) - P_z``. The disc touches the
surface where ``min_phi c = 0``: at that minimum ``dc/dphi = 0``, i.e. the rim's tangent lies in the
surface's tangent plane, so the point found is the exact tangency point (not "centre = h + R_w",
which only holds on flat ground). The minimum is found globally by sampling the lower half rim
(``N_RIM`` points over [-pi/2, pi/2]) and refined by Newton steps on ``dc/dphi`` with the terrain's
analytic gradient and Hessian.

**Pose.** The six residuals ``r_i(q) = min_phi c_i(phi, q)`` are solved by Newton's method; by the
envelope theorem ``dr_i/dq = dc_i/dq`` at the minimising phi, which is analytic (rotations about
body x and y, joint rotations about body y through D and B_i). Poses are solved in batches; the
initial guesses come from a coarse pass marched along the path (each coarse pose warm-started from
the previous ones by linear extrapolation) and interpolated to the fine poses. Every converged pose
is checked against a fresh global rim search, so a contact point that jumps (a wheel meeting a rock
edge while still touching the ground) switches branch instead of penetrating.

**Lifted wheels.** Kinematically the six contacts fix the six unknowns; a wheel can only lift when a
joint reaches its limit (``geom.beta_limit`` / ``geom.rho_limit``). Then the joint is clamped, and each
wheel that joint moves is tried as the lifted one: the candidate whose lifted wheel clears the
surface (clearance >= 0) and whose other wheels all touch is kept (the lowest such body, as gravity
would choose). A wheelie caused by load transfer is a dynamic effect and is not modelled here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.geometry import RoverGeometry
from ..core.rotations import rotate_y, rotation_zyx
from ..terrain import Terrain

__all__ = ["Settled", "Rig", "settle"]

N_RIM = 49  #: rim samples over the lower half wheel for the global contact search
_SIDE = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
_ON_BOGIE = np.array([False, False, True, True, True, True])
_RHO_OF = np.array([0, 1, 0, 1, 0, 1])  # which rho (left 0, right 1) moves each bogie wheel
_TOL_R = 1e-13  # m: contact residual
_TOL_Q = 1e-12  # m or rad: last Newton step
_MAX_STEP = np.array([0.05, 0.1, 0.1, 0.1, 0.1, 0.1])  # per-iteration step bound (m, rad)


def _ey_cross(v: np.ndarray) -> np.ndarray:
    """e_y x v."""
    return np.stack([v[..., 2], np.zeros_like(v[..., 0]), -v[..., 0]], axis=-1)


def _mv(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R (N, 3, 3) applied to v (N, ..., 3)."""
    n = v.shape[0]
    return np.matmul(v.reshape(n, -1, 3), R.transpose(0, 2, 1)).reshape(v.shape)


@dataclass(frozen=True)
class Rig:
    """The rover's link constants, internal frame (conventions §5), and the steering angles."""

    Rw: float
    D: np.ndarray  # (3,) rocker pivot in body axes
    db: np.ndarray  # (6, 3) D -> B in rocker axes (0 for front wheels)
    off: np.ndarray  # (6, 3) pivot -> wheel centre in link axes (D for front, B for bogie wheels)
    cpsi: np.ndarray  # (6,)
    spsi: np.ndarray

    @classmethod
    def of(cls, geom: RoverGeometry, psi_internal: np.ndarray) -> Rig:
        g = geom
        c, s = math.cos, math.sin
        dbv = np.array([-g.l_db * c(g.kappa2), 0.0, g.l_db * s(g.kappa2)])
        db = np.where(_ON_BOGIE[:, None], dbv, 0.0)
        f = (g.l_fd * c(g.kappa1), g.l_fd * s(g.kappa1))
        m = (g.l_bm * c(g.kappa3), g.l_bm * s(g.kappa3))
        r = (-g.l_br * c(g.kappa4), g.l_br * s(g.kappa4))
        off = np.array([
            [f[0], -g.Y_of, f[1]], [f[0], g.Y_of, f[1]],
            [m[0], -g.Y_om, m[1]], [m[0], g.Y_om, m[1]],
            [r[0], -g.Y_or, r[1]], [r[0], g.Y_or, r[1]],
        ])  # fmt: skip
        psi = np.asarray(psi_internal, dtype=float)
        return cls(g.R_w, np.array([g.X_od, 0.0, g.Z_od]), db, off, np.cos(psi), np.sin(psi))

    def links(self, beta: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, ...]:
        """Rocker angle (N, 6), link pitch alpha (N, 6), pivot of each wheel's link P (N, 6, 3: D for
        front wheels, B_i for bogie wheels) and wheel centre A (N, 6, 3), body axes (§3, §5)."""
        ar = beta[:, None] * _SIDE
        alpha = ar + np.where(_ON_BOGIE, rho[:, _RHO_OF], 0.0)
        ca, sa = np.cos(alpha), np.sin(alpha)
        B = self.D + rotate_y(np.cos(ar), np.sin(ar), np.broadcast_to(self.db, (*ar.shape, 3)))
        A = B + rotate_y(ca, sa, np.broadcast_to(self.off, (*ar.shape, 3)))
        return ar, alpha, ca, sa, B, A

    def rim(self, ca: np.ndarray, sa: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unit rim direction ``W (sin phi, 0, cos phi)`` and its phi-derivative in body axes; phi is
        (N, 6) or (N, 6, M); ca, sa (N, 6)."""
        extra = phi.ndim - 2
        ca = ca.reshape(*ca.shape, *([1] * extra))
        sa = sa.reshape(*sa.shape, *([1] * extra))
        cp = self.cpsi.reshape(6, *([1] * extra))
        sp = self.spsi.reshape(6, *([1] * extra))
        cf, sf = np.cos(phi), np.sin(phi)
        u = np.stack([cp * sf, sp * sf, cf], axis=-1)
        du = np.stack([cp * cf, sp * cf, -sf], axis=-1)
        return rotate_y(ca, sa, u), rotate_y(ca, sa, du)


@dataclass(frozen=True)
class Settled:
    """Solved poses (internal frame): ``q`` (N, 6) = (z, roll, pitch, beta, rho1, rho2); ``phi``
    (N, 6) rim angle of each wheel's contact point (its geometric contact angle, conventions §7);
    ``clearance`` (N, 6) (0 for touching wheels); ``lifted`` (N, 6); ``converged`` (N,);
    ``iterations`` (N,)."""

    q: np.ndarray
    phi: np.ndarray
    clearance: np.ndarray
    lifted: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray


class _Problem:
    """The residuals and Jacobians of a batch of poses with fixed (x, y, yaw)."""

    def __init__(self, rig: Rig, terrain: Terrain, x: np.ndarray, y: np.ndarray, yaw: np.ndarray):
        self.rig, self.t = rig, terrain
        self.x, self.y, self.yaw = x, y, yaw
        self.cy, self.sy = np.cos(yaw), np.sin(yaw)

    def sub(self, idx: np.ndarray) -> _Problem:
        return _Problem(self.rig, self.t, self.x[idx], self.y[idx], self.yaw[idx])

    def frame(self, q: np.ndarray) -> tuple[np.ndarray, ...]:
        R = rotation_zyx(q[:, 1], q[:, 2], self.yaw)
        p = np.stack([self.x, self.y, q[:, 0]], axis=-1)
        return (R, p, *self.rig.links(q[:, 3], q[:, 4:6]))

    def clearance(self, fr: tuple[np.ndarray, ...], phi: np.ndarray) -> np.ndarray:
        """c(phi) for phi (N, 6) or (N, 6, M)."""
        R, p, _, _, ca, sa, _, A = fr
        u, _ = self.rig.rim(ca, sa, phi)
        extra = phi.ndim - 2
        Ab = A.reshape(A.shape[0], 6, *([1] * extra), 3)
        P = p.reshape(p.shape[0], 1, *([1] * extra), 3) + _mv(R, Ab + self.rig.Rw * u)
        return -self.t.height(P[..., 0], P[..., 1]) - P[..., 2]

    def global_phi(self, fr: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Rim sample of least clearance per wheel, parabola-refined: (phi, its sampled clearance)."""
        grid = np.linspace(-math.pi / 2, math.pi / 2, N_RIM)
        n = fr[0].shape[0]
        c = self.clearance(fr, np.broadcast_to(grid, (n, 6, N_RIM)))
        k = np.clip(np.argmin(c, axis=2), 1, N_RIM - 2)
        c0 = np.take_along_axis(c, (k - 1)[..., None], 2)[..., 0]
        c1 = np.take_along_axis(c, k[..., None], 2)[..., 0]
        c2 = np.take_along_axis(c, (k + 1)[..., None], 2)[..., 0]
        den = c0 - 2 * c1 + c2
        step = grid[1] - grid[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            off = np.where(den > 0, 0.5 * (c0 - c2) / den, 0.0)
        return grid[k] + np.clip(off, -1.0, 1.0) * step, np.minimum(np.minimum(c0, c1), c2)

    def refine_phi(self, fr: tuple[np.ndarray, ...], phi: np.ndarray, steps: int = 2) -> np.ndarray:
        """Newton steps on dc/dphi = 0 (analytic terrain gradient and Hessian)."""
        R, p, _, _, ca, sa, _, A = fr
        Rw = self.rig.Rw
        for _ in range(steps):
            u, du = self.rig.rim(ca, sa, phi)
            P = p[:, None, :] + _mv(R, A + Rw * u)
            d1 = Rw * _mv(R, du)  # dP/dphi
            d2 = -Rw * _mv(R, u)  # d2P/dphi2
            hx, hy = self.t.gradient(P[..., 0], P[..., 1])
            hxx, hxy, hyy = self.t.hessian(P[..., 0], P[..., 1])
            g = -(hx * d1[..., 0] + hy * d1[..., 1] + d1[..., 2])
            gg = -(hx * d2[..., 0] + hy * d2[..., 1] + d2[..., 2]) - (
                hxx * d1[..., 0] ** 2 + 2 * hxy * d1[..., 0] * d1[..., 1] + hyy * d1[..., 1] ** 2
            )
            with np.errstate(divide="ignore", invalid="ignore"):
                dphi = np.where(gg > 1e-12, -g / gg, -np.sign(g) * 0.02)
            phi = np.clip(phi + np.clip(dphi, -0.1, 0.1), -math.pi / 2, math.pi / 2)
        return phi

    def residual_jacobian(self, fr: tuple[np.ndarray, ...], phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """r (N, 6) and J (N, 6 wheels, 6 unknowns) at the current rim angles (envelope theorem)."""
        R, p, ar, _, ca, sa, B, A = fr
        rig = self.rig
        u, _ = rig.rim(ca, sa, phi)
        b = A + rig.Rw * u  # contact point, body axes
        P = p[:, None, :] + _mv(R, b)
        hx, hy = self.t.gradient(P[..., 0], P[..., 1])
        r = -self.t.height(P[..., 0], P[..., 1]) - P[..., 2]

        def dc(dP: np.ndarray) -> np.ndarray:
            return -(hx * dP[..., 0] + hy * dP[..., 1] + dP[..., 2])

        n = r.shape[0]
        J = np.empty((n, 6, 6))
        J[:, :, 0] = -1.0
        # d/droll: R (e_x x b); d/dpitch: R_z R_y (e_y x R_x b)
        exb = np.stack([np.zeros_like(b[..., 0]), -b[..., 2], b[..., 1]], axis=-1)
        J[:, :, 1] = dc(_mv(R, exb))
        cr, sr = np.cos(self._roll), np.sin(self._roll)
        Rxb = np.stack(
            [
                b[..., 0],
                cr[:, None] * b[..., 1] - sr[:, None] * b[..., 2],
                sr[:, None] * b[..., 1] + cr[:, None] * b[..., 2],
            ],
            axis=-1,
        )
        Rzy = rotation_zyx(np.zeros(n), self._pitch, self.yaw)
        J[:, :, 2] = dc(_mv(Rzy, _ey_cross(Rxb)))
        J[:, :, 3] = dc(_mv(R, _SIDE[:, None] * _ey_cross(b - rig.D)))
        d_rho = _mv(R, _ey_cross(b - B)) * _ON_BOGIE[:, None]
        J[:, :, 4] = np.where(_RHO_OF == 0, dc(d_rho), 0.0)
        J[:, :, 5] = np.where(_RHO_OF == 1, dc(d_rho), 0.0)
        return r, J

    def set_attitude(self, q: np.ndarray) -> None:
        self._roll, self._pitch = q[:, 1], q[:, 2]


def _solve(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(J, -r[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return -np.einsum("nij,nj->ni", np.linalg.pinv(J), r)


def _newton(
    pb: _Problem,
    q: np.ndarray,
    phi: np.ndarray | None,
    max_iter: int,
    clamps: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...] = (),
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Batch Newton from ``q``; each clamp ``(wheel (N,), joint (N,), value (N,))`` replaces that
    wheel's contact equation by ``q[joint] = value`` (a joint at its limit, that wheel lifted).
    Returns q, phi, converged (N,), iterations (N,)."""
    q = q.copy()
    n = q.shape[0]
    rows = np.arange(n)
    for _, j, v in clamps:
        q[rows, j] = v
    fr = pb.frame(q)
    if phi is None:
        phi, _ = pb.global_phi(fr)
    phi = pb.refine_phi(fr, phi, steps=3)
    conv = np.zeros(n, dtype=bool)
    iters = np.zeros(n, dtype=int)
    act = rows  # only the poses still iterating are computed
    for _round in range(4):  # a final global rim check may switch a contact branch and go again
        for _ in range(max_iter):
            if act.size == 0:
                break
            pa = pb.sub(act)
            qa = q[act]
            pa.set_attitude(qa)
            ra, Ja = pa.residual_jacobian(pa.frame(qa), phi[act])
            ia = np.arange(act.size)
            for w, j, v in clamps:
                ra[ia, w[act]] = qa[ia, j[act]] - v[act]
                Ja[ia, w[act], :] = 0.0
                Ja[ia, w[act], j[act]] = 1.0
            dq = _solve(Ja, ra)
            dq = np.where(np.isfinite(dq), dq, 0.0)
            scale = np.max(np.abs(dq) / _MAX_STEP, axis=1)
            dq /= np.maximum(scale, 1.0)[:, None]
            done = (np.abs(ra).max(axis=1) < _TOL_R) & (np.abs(dq).max(axis=1) < _TOL_Q)
            conv[act[done]] = True
            act = act[~done]
            iters[act] += 1
            q[act] = qa[~done] + dq[~done]
            if act.size:
                pa = pb.sub(act)
                phi[act] = pa.refine_phi(pa.frame(q[act]), phi[act], steps=2)
        # global check: a lower rim point elsewhere means the contact jumped to another branch
        fr = pb.frame(q)
        gphi, _ = pb.global_phi(fr)
        gphi = pb.refine_phi(fr, gphi, steps=3)
        switch = pb.clearance(fr, gphi) < pb.clearance(fr, phi) - 1e-12
        for w, _, _ in clamps:
            switch[rows, w] = False
        sw = switch.any(axis=1)
        if not sw.any():
            break
        phi = np.where(switch, gphi, phi)
        conv &= ~sw
        act = np.flatnonzero(sw)
    return q, phi, conv, iters


def _initial_guess(pb: _Problem, rig: Rig) -> np.ndarray:
    """Plane fit of the terrain under the six flat-ground contact points: z, roll, pitch; joints 0."""
    n = pb.x.shape[0]
    _, _, _, _, _, A = rig.links(np.zeros(n), np.zeros((n, 2)))
    bx, by = A[..., 0], A[..., 1]
    wx = pb.x[:, None] + pb.cy[:, None] * bx - pb.sy[:, None] * by
    wy = pb.y[:, None] + pb.sy[:, None] * bx + pb.cy[:, None] * by
    h = pb.t.height(wx, wy)
    M = np.stack([np.ones_like(bx), bx, by], axis=-1)  # h ~ a + b x_body + c y_body
    coef = np.linalg.lstsq(M[0], h.T, rcond=None)[0].T if n else np.zeros((0, 3))
    q = np.zeros((n, 6))
    q[:, 0] = -coef[:, 0]
    q[:, 2] = np.arctan(coef[:, 1])  # rises ahead: nose up (§10)
    q[:, 1] = -np.arctan(coef[:, 2] * np.cos(q[:, 2]))  # rises to the right: roll < 0 (§10)
    return q


def _violations(geom: RoverGeometry, q: np.ndarray) -> np.ndarray:
    """(N, 3) signed violations of (beta, rho1, rho2): +1 / -1 past the upper / lower limit, else 0."""
    lim = np.array([geom.beta_limit, geom.rho_limit, geom.rho_limit])
    a = q[:, 3:6]
    return np.where(a > lim * (1 + 1e-12), 1, np.where(a < -lim * (1 + 1e-12), -1, 0))


#: wheels that each joint (beta, rho1, rho2) can lift when it is clamped at its limit
_LIFTABLE = ((0, 1, 2, 3, 4, 5), (2, 4), (3, 5))


def _apply_limits(
    geom: RoverGeometry, pb: _Problem, q: np.ndarray, phi: np.ndarray, conv: np.ndarray, max_iter: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Clamp the joints past their limits and lift one wheel per clamped joint (module docstring).

    Poses are grouped by their set of violated joints; every combination of one liftable wheel per
    clamped joint is solved as a batch and the valid candidate (lifted wheels clear, the others
    touching, no other limit passed) with the lowest body is kept. A pose whose candidates all pass
    another limit has that joint clamped too, and is tried again (at most three joints)."""
    import itertools

    lim = np.array([geom.beta_limit, geom.rho_limit, geom.rho_limit])
    q, phi, conv = q.copy(), phi.copy(), conv.copy()
    lifted = np.zeros(q.shape, dtype=bool)
    active = _violations(geom, q)
    todo = np.flatnonzero(active.any(axis=1))
    for _ in range(3):
        if todo.size == 0:
            break
        retry: list[int] = []
        pats = {tuple(r) for r in active[todo]}
        for pat in pats:
            idx = todo[(active[todo] == np.array(pat)).all(axis=1)]
            joints = [j for j in range(3) if pat[j] != 0]
            sub = pb.sub(idx)
            best_q = np.full((idx.size, 6), np.nan)
            best_phi = np.full((idx.size, 6), np.nan)
            best_lift = np.zeros((idx.size, 6), dtype=bool)
            found = np.zeros(idx.size, dtype=bool)
            worse = np.zeros((idx.size, 3), dtype=int)
            for combo in itertools.product(*[_LIFTABLE[j] for j in joints]):
                if len(set(combo)) < len(combo):
                    continue
                cl = tuple(
                    (np.full(idx.size, w), np.full(idx.size, 3 + j), np.full(idx.size, pat[j] * lim[j]))
                    for w, j in zip(combo, joints, strict=True)
                )
                qk, phik, ck, _ = _newton(sub, q[idx], phi[idx], max_iter, cl)
                fr = sub.frame(qk)
                gphi, _ = sub.global_phi(fr)
                clear = sub.clearance(fr, sub.refine_phi(fr, gphi, steps=3))
                v2 = _violations(geom, qk)
                v2[:, joints] = 0
                ok = ck & (clear[:, list(combo)] >= -1e-9).all(axis=1) & ~v2.any(axis=1)
                worse |= np.where((ck & ~v2.any(axis=1))[:, None], 0, v2)
                better = ok & (~found | (qk[:, 0] > best_q[:, 0]))
                best_q[better], best_phi[better] = qk[better], phik[better]
                best_lift[better] = False
                for w in combo:
                    best_lift[better, w] = True
                found |= ok
            q[idx[found]], phi[idx[found]] = best_q[found], best_phi[found]
            lifted[idx[found]] = best_lift[found]
            conv[idx[found]] = True
            conv[idx[~found]] = False
            more = ~found & worse.any(axis=1)
            active[idx[more]] = np.where(active[idx[more]] != 0, active[idx[more]], worse[more])
            retry.extend(idx[more].tolist())
        todo = np.array(sorted(retry), dtype=int)
    return q, phi, conv, lifted


def settle(
    geom: RoverGeometry,
    terrain: Terrain,
    psi_internal: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    yaw: np.ndarray,
    *,
    coarse_every: int = 16,
    max_iter: int = 40,
    batch: int = 4096,
) -> Settled:
    """Settle the rover at poses (x, y, yaw) (N,) (world, internal frame yaw), module docstring."""
    rig = Rig.of(geom, psi_internal)
    x, y, yaw = (np.ascontiguousarray(a, dtype=float) for a in (x, y, yaw))
    n = x.size
    pb = _Problem(rig, terrain, x, y, yaw)
    # 1. coarse poses in one batch from plane-fit guesses; those that fail are marched from their
    #    predecessor (warm start, linear extrapolation)
    ci = np.unique(np.r_[np.arange(0, n, max(1, coarse_every)), n - 1])
    pc = pb.sub(ci)
    qc, _, cc, _ = _newton(pc, _initial_guess(pc, rig), None, max_iter)
    for j in np.flatnonzero(~cc):
        if j == 0:
            continue
        q0 = qc[j - 1 : j]
        if j >= 2 and cc[j - 1] and cc[j - 2]:
            q0 = q0 + (qc[j - 1 : j] - qc[j - 2 : j - 1]) * (ci[j] - ci[j - 1]) / (ci[j - 1] - ci[j - 2])
        qj, _, cj, _ = _newton(pb.sub(ci[j : j + 1]), q0, None, max_iter)
        if not cj[0]:
            qj, _, cj, _ = _newton(pb.sub(ci[j : j + 1]), qc[j - 1 : j], None, 4 * max_iter)
        qc[j], cc[j] = qj[0], cj[0]
    # 2. all poses in batches from the interpolated coarse solutions
    qi = np.stack([np.interp(np.arange(n), ci, qc[:, k]) for k in range(6)], axis=1)
    q = np.empty((n, 6))
    phi = np.empty((n, 6))
    conv = np.zeros(n, dtype=bool)
    iters = np.zeros(n, dtype=int)
    for a in range(0, n, batch):
        s = np.arange(a, min(n, a + batch))
        q[s], phi[s], conv[s], iters[s] = _newton(pb.sub(s), qi[s], None, max_iter)
    # 3. stragglers: march them one by one from their converged predecessor
    for i in np.flatnonzero(~conv):
        prev = q[i - 1 : i] if i > 0 and conv[i - 1] else qi[i : i + 1]
        qq, pp, cc, it = _newton(pb.sub(np.array([i])), prev, None, 4 * max_iter)
        q[i], phi[i], conv[i], iters[i] = qq[0], pp[0], cc[0], it[0]
    q, phi, conv, lifted = _apply_limits(geom, pb, q, phi, conv, max_iter)
    clearance = np.where(lifted, pb.clearance(pb.frame(q), phi), 0.0)
    return Settled(q, phi, clearance, lifted, conv, iters)
