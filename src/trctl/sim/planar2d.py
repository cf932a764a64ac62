"""The 2D kinematic simulator: the rover in its side plane on a terrain curve (paper Sec. 2.8, Fig. 6).

On a y-invariant terrain ``h(x)`` (a profile, a bump, step or ramp across the whole path, flat, a
slope driven straight up or down) both sides see the same curve, so the rover stays level across:
roll = 0, beta = 0, rho1 = rho2 = rho. The unknowns per pose are O's height z, the pitch theta, rho and
the three contact abscissae u_i of the side's wheels; each wheel centre must lie on the curve's
offset at R_w, ``C(u) = (u, -h(u)) + R_w (-h'(u), -1) / sqrt(1 + h'^2)`` (x forward, z down), which
is where a disc touches a curve. Newton's method solves the six equations with the analytic ``h'`` and
``h''`` of the terrain.

The ideal rates come "from the equation of the terrain curve": the contact angle is the curve's
slope angle at the contact minus the link pitch, ``eta = atan(h'(u)) - alpha`` (conventions §7), and
the no-slip rate is ``R_w theta_dot = V . t + R_w alpha_dot`` (§8) with ``t = (1, -h'(u)) / sqrt(1 +
h'^2)`` the curve's tangent and ``V`` the wheel centre's velocity (4th-order central differences of
the solved poses, as in the 3D simulator). Straight driving only (forward or backward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core import frames
from ..core.ackermann import planar_internal
from ..core.geometry import RoverGeometry
from ..core.state import DriveCommand, RoverState
from ..terrain import Terrain
from .kinematic import FD_PAD, fd_derivative, path_poses
from .settle import Rig

__all__ = ["PlanarRun", "simulate_2d"]

_SIDE_WHEELS = np.array([0, 2, 4])  # internal LF, LM, LR; the right side mirrors them


@dataclass(frozen=True)
class PlanarRun:
    """A 2D run (N samples, user frame): ``s``, ``t``; O's world ``x``, ``z``; ``pitch``; ``rho`` (both
    bogies); ``state`` (``RoverState``: omega = (0, pitch rate, 0), beta = 0, rho, rho_dot); ``v_body``
    (N, 3); ``eta`` and ``theta_dot`` (N, 6), identical on the left and right; ``converged`` (N,)."""

    geom: RoverGeometry
    terrain: Terrain
    cmd: DriveCommand
    spacing: float
    s: np.ndarray
    t: np.ndarray
    x: np.ndarray
    z: np.ndarray
    pitch: np.ndarray
    rho: np.ndarray
    state: RoverState
    v_body: np.ndarray
    eta: np.ndarray
    theta_dot: np.ndarray
    converged: np.ndarray


class _Along:
    """A terrain seen along one axis (the 2D solver's view): height, gradient and Hessian."""

    def height(self, u: np.ndarray, y: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def gradient(self, u: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def hessian(self, u: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError


def _offset(terrain: Terrain | _Along, u: np.ndarray, Rw: float) -> tuple[np.ndarray, ...]:
    """Offset-curve point C(u) (x, z down), dC/du, and h'(u)."""
    zero = np.zeros_like(u)
    h = terrain.height(u, zero)
    hp = terrain.gradient(u, zero)[0]
    hpp = terrain.hessian(u, zero)[0]
    N = np.sqrt(1.0 + hp * hp)
    Cx = u - Rw * hp / N
    Cz = -h - Rw / N
    k = Rw * hpp / N**3
    return Cx, Cz, 1.0 - k, -hp + k * hp, hp


def simulate_2d(
    geom: RoverGeometry,
    terrain: Terrain,
    cmd: DriveCommand | None = None,
    *,
    distance: float = 2.0,
    spacing: float = 1e-3,
    max_iter: int = 50,
) -> PlanarRun:
    """Drive straight over a y-invariant ``terrain`` (module docstring); ``ValueError`` otherwise."""
    cmd = DriveCommand() if cmd is None else cmd
    if not cmd.is_straight:
        raise ValueError("simulate_2d: the side-plane simulator drives straight only (use simulate for arcs)")
    if not terrain.y_invariant:
        raise ValueError("simulate_2d: the terrain must not depend on y (a profile, full-width strip, ...)")
    if not (math.isfinite(spacing) and 0 < spacing <= 0.05):
        raise ValueError(f"spacing: must lie in (0, 0.05] m, got {spacing!r}")
    if not (math.isfinite(distance) and distance >= spacing):
        raise ValueError(f"distance: must be finite and >= spacing, got {distance!r}")
    n = int(math.floor(distance / spacing + 1e-9)) + 1
    k = np.arange(-FD_PAD, n + FD_PAD, dtype=float)
    xu, _, _, s, t = path_poses(geom, cmd, k, spacing)
    rev = geom.reversed
    xo = -xu if rev else xu  # internal x axis points the other way for a reversed rover (§9)
    xo_world = xu
    rig = Rig.of(geom, np.zeros(6))
    Rw = geom.R_w
    m = xo.size
    # unknowns: z, pitch, rho, u_f, u_m, u_r (internal frame; u in internal x, world x = -u if rev)
    sgn = -1.0 if rev else 1.0

    class _T(_Along):  # the terrain along internal x
        def height(self, u, y):
            return terrain.height(sgn * u, y)

        def gradient(self, u, y):
            return sgn * terrain.gradient(sgn * u, y)[0], np.zeros_like(u)

        def hessian(self, u, y):
            z = np.zeros_like(u)
            return terrain.hessian(sgn * u, y)[0], z, z

    tr = _T()
    _, _, _, _, _, A0 = rig.links(np.zeros(m), np.zeros((m, 2)))
    X = np.zeros((m, 6))
    h0 = tr.height(xo, np.zeros(m))
    X[:, 0] = -h0
    X[:, 3:6] = xo[:, None] + A0[:, _SIDE_WHEELS, 0]
    conv = np.zeros(m, dtype=bool)
    for _ in range(max_iter):
        z, th, rho = X[:, 0], X[:, 1], X[:, 2]
        _, alpha, ca, sa, B, A = rig.links(np.zeros(m), np.stack([rho, rho], 1))
        A, B = A[:, _SIDE_WHEELS], B[:, _SIDE_WHEELS]
        c, s_ = np.cos(th)[:, None], np.sin(th)[:, None]
        Ax = xo[:, None] + c * A[..., 0] + s_ * A[..., 2]
        Az = z[:, None] - s_ * A[..., 0] + c * A[..., 2]
        Cx, Cz, dCx, dCz, _ = _offset(tr, X[:, 3:6], Rw)
        r = np.concatenate([Ax - Cx, Az - Cz], axis=1)  # (m, 6)
        J = np.zeros((m, 6, 6))
        J[:, 3:6, 0] = 1.0
        J[:, 0:3, 1] = -s_ * A[..., 0] + c * A[..., 2]
        J[:, 3:6, 1] = -c * A[..., 0] - s_ * A[..., 2]
        # bogie rotation: e_y x (A - B) in body axes, rotated by the pitch
        dbx, dbz = (A - B)[..., 2], -(A - B)[..., 0]
        on_bogie = np.array([0.0, 1.0, 1.0])
        J[:, 0:3, 2] = (c * dbx + s_ * dbz) * on_bogie
        J[:, 3:6, 2] = (-s_ * dbx + c * dbz) * on_bogie
        for j in range(3):
            J[:, j, 3 + j] = -dCx[:, j]
            J[:, 3 + j, 3 + j] = -dCz[:, j]
        dX = np.linalg.solve(J, -r[..., None])[..., 0]
        dX = np.where(np.isfinite(dX), dX, 0.0)
        scale = np.max(np.abs(dX) / np.array([0.05, 0.1, 0.1, 0.05, 0.05, 0.05]), axis=1)
        dX /= np.maximum(scale, 1.0)[:, None]
        conv = (np.abs(r).max(axis=1) < 1e-13) & (np.abs(dX).max(axis=1) < 1e-12)
        X += np.where(conv[:, None], 0.0, dX)
        if conv.all():
            break
    z, th, rho = X[:, 0], X[:, 1], X[:, 2]
    _, alpha, _, _, _, A = rig.links(np.zeros(m), np.stack([rho, rho], 1))
    A = A[:, _SIDE_WHEELS]
    alpha = alpha[:, _SIDE_WHEELS] + th[:, None]
    c, s_ = np.cos(th)[:, None], np.sin(th)[:, None]
    Ax = xo[:, None] + c * A[..., 0] + s_ * A[..., 2]
    Az = z[:, None] - s_ * A[..., 0] + c * A[..., 2]
    _, _, _, _, hp = _offset(tr, X[:, 3:6], Rw)
    dt = float(t[1] - t[0])
    sl = slice(FD_PAD, -FD_PAD)
    vx, vz = fd_derivative(Ax, dt), fd_derivative(Az, dt)
    N = np.sqrt(1.0 + hp[sl] ** 2)
    Vt = (vx - vz * hp[sl]) / N  # along t = (1, -h') / N (x forward, z down)
    td3 = Vt / Rw + fd_derivative(alpha, dt)
    eta3 = np.arctan(hp[sl]) - alpha[sl]
    cols = np.array([0, 0, 1, 1, 2, 2])  # both sides alike
    td = td3[:, cols]
    eta = eta3[:, cols]
    thd = fd_derivative(th, dt)
    rd = fd_derivative(rho, dt)
    vxo = fd_derivative(xo, dt)
    vzo = fd_derivative(z, dt)
    cth, sth = np.cos(th[sl]), np.sin(th[sl])
    v_body = np.stack([cth * vxo - sth * vzo, np.zeros_like(vxo), sth * vxo + cth * vzo], axis=1)
    nn = vxo.size
    psi = planar_internal(geom, frames.cmd_in(geom, cmd)).psi
    st = RoverState(
        omega=np.stack([np.zeros(nn), thd, np.zeros(nn)], 1), beta=np.zeros(nn), beta_dot=np.zeros(nn),
        rho=np.stack([rho[sl]] * 2, 1), rho_dot=np.stack([rd, rd], 1), psi=np.broadcast_to(psi, (nn, 6)),
    )  # fmt: skip
    return PlanarRun(
        geom=geom,
        terrain=terrain,
        cmd=cmd,
        spacing=spacing,
        s=s[sl].copy(),
        t=t[sl].copy(),
        x=xo_world[sl].copy(),
        z=z[sl].copy(),
        pitch=np.array(frames.attitude_out(geom, 0.0, th[sl], 0.0)[1]),
        rho=frames.state_in(geom, st).rho[:, 0].copy(),
        state=frames.state_in(geom, st),
        v_body=frames.vector_out(geom, v_body),
        eta=frames.wheels_out(geom, eta, odd=True),
        theta_dot=frames.wheels_out(geom, td, odd=True),
        converged=conv[sl].copy(),
    )
