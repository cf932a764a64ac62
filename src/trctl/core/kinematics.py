"""The rigid-body chain body -> rocker -> bogie -> wheel -> contact (paper Sec. 2.2-2.4), vectorised.

Everything here works in the internal (paper) frame on ``(N, 6)`` arrays, one column per wheel
(conventions §2). Rather than transcribing Appendices B and C, each wheel's contact-frame velocity is
composed numerically from the rotations of conventions §3 and the lever arms of §5; being linear in the
body motion, it is returned as per-wheel rows (paper eqs 52-63 and 78-79):

    x-row:  R_w theta_dot_i = P_i xdot + Y_i ydot + Q_i zdot + S_i omega_z + q_i
    z-row:  0 = a_i1 xdot + a_iy ydot + a_i2 zdot + a_i3 omega_z + c_i        (b_i = -c_i)

All joint axes are parallel to the body y axis, so a point on wheel i moves with
``v_O + omega x OA_i + Omega_rocker e_y x DA_i + rho_dot e_y x BA_i`` (eq 9 down the chain).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .geometry import RoverGeometry

#: +1 for wheels on the left rocker/bogie (rk1, bg1), -1 for the right (conventions §3).
SIDE = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
#: True for wheels carried by a bogie (3-6).
ON_BOGIE = np.array([False, False, True, True, True, True])


@dataclass(frozen=True)
class Links:
    """Per-wheel constant lever arms in link frames (conventions §5)."""

    Dx: float
    Dz: float
    db_x: np.ndarray  # D -> B in the rocker frame, x and z (0 for front wheels), (6,)
    db_z: np.ndarray
    dw_x: np.ndarray  # B -> A (bogie wheels) or D -> A (front wheels) in the link frame, (6,)
    dw_y: np.ndarray
    dw_z: np.ndarray


@lru_cache(maxsize=64)
def links(geom: RoverGeometry) -> Links:
    g = geom
    c, s = np.cos, np.sin
    db_x = np.where(ON_BOGIE, -g.l_db * c(g.kappa2), 0.0)
    db_z = np.where(ON_BOGIE, g.l_db * s(g.kappa2), 0.0)
    dw_x = np.array([g.l_fd * c(g.kappa1)] * 2 + [g.l_bm * c(g.kappa3)] * 2 + [-g.l_br * c(g.kappa4)] * 2)
    dw_z = np.array([g.l_fd * s(g.kappa1)] * 2 + [g.l_bm * s(g.kappa3)] * 2 + [g.l_br * s(g.kappa4)] * 2)
    dw_y = -SIDE * np.array([g.Y_of, g.Y_of, g.Y_om, g.Y_om, g.Y_or, g.Y_or])
    for a in (db_x, db_z, dw_x, dw_y, dw_z):
        a.flags.writeable = False
    return Links(g.X_od, g.Z_od, db_x, db_z, dw_x, dw_y, dw_z)


@dataclass(frozen=True)
class Chain:
    """Wheel-centre positions and lever arms for a batch of suspension configurations, ``(N, 6)``.

    ``A*``: wheel centre in body axes; ``r1*``: D -> A; ``r2*``: B -> A (equal to r1 for front
    wheels, whose rho_dot is 0); ``alpha``: pitch of the wheel's link relative to the body.
    """

    Ax: np.ndarray
    Ay: np.ndarray
    Az: np.ndarray
    r1x: np.ndarray
    r1z: np.ndarray
    r2x: np.ndarray
    r2z: np.ndarray
    alpha: np.ndarray
    calpha: np.ndarray
    salpha: np.ndarray


def link_pitch(beta: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rocker pitch and link pitch per wheel, ``(N, 6)`` each (conventions §3)."""
    b = beta[:, None]
    rocker = b * SIDE
    bogie_l = beta + rho[:, 0]
    bogie_r = -beta + rho[:, 1]
    link = np.stack([beta, -beta, bogie_l, bogie_r, bogie_l, bogie_r], axis=1)
    return rocker, link


def chain(geom: RoverGeometry, beta: np.ndarray, rho: np.ndarray) -> Chain:
    """Positions of the six wheel centres for rocker angles ``beta`` (N,) and bogie angles ``rho``
    (N, 2) (paper eqs 25-33 with the rotations read as in conventions §3)."""
    L = links(geom)
    rocker, alpha = link_pitch(beta, rho)
    cr, sr = np.cos(rocker), np.sin(rocker)
    ca, sa = np.cos(alpha), np.sin(alpha)
    # R_y(a) (x, y, z) = (c x + s z, y, -s x + c z)
    r2x = ca * L.dw_x + sa * L.dw_z
    r2z = -sa * L.dw_x + ca * L.dw_z
    r1x = cr * L.db_x + sr * L.db_z + r2x
    r1z = -sr * L.db_x + cr * L.db_z + r2z
    Ay = np.broadcast_to(L.dw_y, r1x.shape)
    return Chain(L.Dx + r1x, Ay, L.Dz + r1z, r1x, r1z, r2x, r2z, alpha, ca, sa)


def joint_rates(beta_dot: np.ndarray, rho_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rocker rate and bogie-relative rate acting on each wheel's link, ``(N, 6)`` each (§4)."""
    rocker = beta_dot[:, None] * SIDE
    rd = np.stack(
        [np.zeros_like(beta_dot), np.zeros_like(beta_dot), rho_dot[:, 0], rho_dot[:, 1],
         rho_dot[:, 0], rho_dot[:, 1]], axis=1,
    )  # fmt: skip
    return rocker, rd


@dataclass(frozen=True)
class Axes:
    """Body-frame components of a frame's x, y, z axes per wheel, each a tuple of three (N, 6)."""

    ex: tuple[np.ndarray, np.ndarray, np.ndarray]
    ey: tuple[np.ndarray, np.ndarray, np.ndarray]
    ez: tuple[np.ndarray, np.ndarray, np.ndarray]


def contact_axes(ch: Chain, psi: np.ndarray, eta: np.ndarray | None) -> Axes:
    """Axes of ``bd R_eta = R_y(alpha) R_z(psi) R_y(eta)`` (conventions §3); eta None = wheel frame."""
    ca, sa = ch.calpha, ch.salpha
    cp, sp = np.cos(psi), np.sin(psi)
    if eta is None:
        ce, se = 1.0, 0.0
    else:
        ce, se = np.cos(eta), np.sin(eta)
    cpce = cp * ce
    ex = (ca * cpce - sa * se, sp * ce, -sa * cpce - ca * se)
    ey = (-ca * sp, cp, sa * sp)
    cpse = cp * se
    ez = (ca * cpse + sa * ce, sp * se, -sa * cpse + ca * ce)
    return Axes(ex, ey, ez)


@dataclass(frozen=True)
class Motion:
    """Part of each wheel centre's body-frame velocity that does not depend on the unknown body
    motion (xdot, ydot, zdot, omega_z): attitude rates omega_x, omega_y and the suspension rates.
    Also the link's angular velocity about body x and y (its z rate is omega_z)."""

    Vx: np.ndarray
    Vy: np.ndarray
    Vz: np.ndarray
    wx: np.ndarray
    wy: np.ndarray


def known_motion(
    ch: Chain, omega_x: np.ndarray, omega_y: np.ndarray, beta_dot: np.ndarray, rho_dot: np.ndarray
) -> Motion:
    """Eqs 43-51 without the unknown terms (eq 9 down the chain; all joint axes are body y)."""
    wr, rd = joint_rates(beta_dot, rho_dot)
    wx = omega_x[:, None]
    wy = omega_y[:, None]
    # omega x A with omega = (wx, wy, 0), and e_y x r = (r_z, 0, -r_x) for the joints
    Vx = wy * ch.Az + wr * ch.r1z + rd * ch.r2z
    Vy = -wx * ch.Az
    Vz = wx * ch.Ay - wy * ch.Ax - wr * ch.r1x - rd * ch.r2x
    return Motion(Vx, Vy, Vz, np.broadcast_to(wx, Vx.shape), wy + wr + rd)


@dataclass(frozen=True)
class Rows:
    """Per-wheel linear rows in the unknowns (xdot, ydot, zdot, omega_z), ``(N, 6)`` each."""

    P: np.ndarray
    Y: np.ndarray
    Q: np.ndarray
    S: np.ndarray
    q: np.ndarray
    a1: np.ndarray
    ay: np.ndarray
    a2: np.ndarray
    a3: np.ndarray
    c: np.ndarray

    def rate_times_rw(
        self, xdot: np.ndarray, ydot: np.ndarray, zdot: np.ndarray, omega_z: np.ndarray
    ) -> np.ndarray:
        """R_w theta_dot for given body motion, each argument (N,) or broadcastable to (N, 6)."""
        return self.P * xdot + self.Y * ydot + self.Q * zdot + self.S * omega_z + self.q


def rows(geom: RoverGeometry, ch: Chain, m: Motion, psi: np.ndarray, eta: np.ndarray) -> Rows:
    """The x-row (no-slip rolling, conventions §8) and z-row (eq 78) of every wheel."""
    ax = contact_axes(ch, psi, eta)
    (ex0, ex1, ex2), (ey0, ey1, ey2), (ez0, ez1, ez2) = ax.ex, ax.ey, ax.ez
    # omega_z e_z x A = omega_z (-A_y, A_x, 0)
    Rw = geom.R_w
    S = -ex0 * ch.Ay + ex1 * ch.Ax + Rw * ey2
    q = ex0 * m.Vx + ex1 * m.Vy + ex2 * m.Vz + Rw * (ey0 * m.wx + ey1 * m.wy)
    a3 = -ez0 * ch.Ay + ez1 * ch.Ax
    c = ez0 * m.Vx + ez1 * m.Vy + ez2 * m.Vz
    return Rows(ex0, ex1, ex2, S, q, ez0, ez1, ez2, a3, c)


def wheel_velocity(
    ch: Chain, m: Motion, v_body: np.ndarray, omega_z: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body-frame velocity of each wheel centre for a known ``v_body`` (N, 3) and ``omega_z`` (N,)."""
    wz = omega_z[:, None]
    return (
        m.Vx + v_body[:, 0:1] - wz * ch.Ay,
        m.Vy + v_body[:, 1:2] + wz * ch.Ax,
        m.Vz + v_body[:, 2:3],
    )
