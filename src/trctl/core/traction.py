"""Quasi-static contact forces of the rocker-bogie and the drive torques that realise them.

The torque-feedback variant of TRCTL (paper Sec. 7.1) needs, per wheel, the drive torque that a
well-distributed set of contact forces would ask of it. This module gives that distribution for a
rigid rover moving slowly (inertia neglected), in the spirit of the quasi-static traction optimisation
of Iagnemma and Dubowsky, written for trctl's chain (conventions §3, §5, §7):

- The ground pushes on wheel i at its contact point ``C_i = A_i + R_w z_c,i`` with
  ``F_i = T_i x_c,i - N_i z_c,i + S_i y_c,i``: a tractive force ``T_i`` along the contact tangent
  (the wheel's rolling direction tilted by ``eta_i``; > 0 pushes the wheel forward), a normal force
  ``N_i`` (> 0 presses the wheel; the contact z axis points from the wheel centre into the ground) and
  a side force ``S_i`` along the axle. Axes are those of ``bd R_eta = R_y(alpha) R_z(psi) R_y(eta)``.
- Equilibrium (9 linear equations in the 18 unknowns): force and moment of the whole rover against its
  weight ``m g`` at the centre of mass (3 + 3); each bogie free about its pivot (2); the differential
  passing no net moment, so the ground's moment about D on the left rocker equals that on the right
  (1; the rockers turn by ``+beta`` and ``-beta``, so virtual work gives ``M_L - M_R = 0``). Drive torques
  are internal to these subsystems and do not appear; link masses are lumped into ``m``.
- Of all force sets in equilibrium, the one of least weighted sum of squares (by default the summed
  squared resultant force ``sum_i |F_i|^2``) is taken: ``x = W^-1 A^T (A W^-1 A^T)^-1 b``, closed form
  and vectorised over samples. Normal
  forces may come out negative (the wheel would have to be pulled down: it is lifting) and friction
  cones are not imposed; both are reported, not hidden (``lifting``).

The desired drive torque of wheel i is ``tau_i = R_w T_i`` (N m, the sign of ``theta_dot``,
conventions §8). Gravity in body axes is ``g R_bd^T e_z`` for the attitude of conventions §10.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import frames
from .geometry import RoverGeometry
from .kinematics import ON_BOGIE, SIDE, chain, contact_axes
from .state import RoverState

__all__ = ["ContactForces", "quasi_static_forces"]

_LEFT = SIDE > 0
_BOGIE_SIDES = (ON_BOGIE & _LEFT, ON_BOGIE & ~_LEFT)


@dataclass(frozen=True)
class ContactForces:
    """Quasi-static contact forces per wheel, ``(N, 6)`` each, newtons, wheel order of conventions §2.

    ``tractive`` along the contact tangent (> 0 forward), ``normal`` (> 0 pressing), ``side`` along
    the axle; ``torque`` the drive torque ``R_w tractive`` (N m); ``resultant`` the magnitude of the
    contact force; ``lifting`` True where the normal force is negative.
    """

    tractive: np.ndarray
    normal: np.ndarray
    side: np.ndarray
    torque: np.ndarray
    resultant: np.ndarray
    lifting: np.ndarray


def _cross_rows(r: tuple[np.ndarray, ...], e: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    """Components of ``r x e`` for per-wheel vectors given as three (N, 6) arrays."""
    return (r[1] * e[2] - r[2] * e[1], r[2] * e[0] - r[0] * e[2], r[0] * e[1] - r[1] * e[0])


def quasi_static_forces(
    geom: RoverGeometry,
    state: RoverState,
    eta: np.ndarray,
    roll: np.ndarray | float,
    pitch: np.ndarray | float,
    *,
    mass: float,
    com: tuple[float, float, float] = (0.0, 0.0, 0.0),
    gravity: float = 9.81,
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> ContactForces:
    """The least-squares quasi-static contact forces of the rover (module docstring).

    Parameters: ``geom`` — the rover; ``state`` — suspension angles ``beta``, ``rho`` and steering
    ``psi`` (N samples, conventions §4; rates are not used); ``eta`` — contact angles (N, 6), rad
    (conventions §7); ``roll``, ``pitch`` — attitude, rad (conventions §10; yaw does not matter);
    ``mass`` — the whole rover, kg; ``com`` — centre of mass in body axes from O, m (user frame);
    ``gravity`` — m/s^2 (9.81 Earth, 3.71 Mars); ``weights`` — ``(w_T, w_N, w_S)`` of the objective
    ``sum_i w_T T_i^2 + w_N N_i^2 + w_S S_i^2``: equal weights minimise the summed squared resultant;
    a small ``w_N``, ``w_S`` against ``w_T`` asks for the least traction, so wheels do not fight on
    flat ground.

    >>> import numpy as np, trctl
    >>> g = trctl.RoverGeometry.preset("curiosity")
    >>> f = quasi_static_forces(g, trctl.RoverState(), np.zeros(6), 0.0, 0.0, mass=900.0, gravity=3.71)
    >>> bool(np.isclose(f.normal.sum(), 900.0 * 3.71))
    True
    """
    s = frames.state_in(geom, state)
    n = s.n
    e = frames.wheels_in(geom, np.broadcast_to(np.asarray(eta, dtype=float), (n, 6)), odd=True)
    cm = frames.vector_in(geom, np.asarray(com, dtype=float))
    ch = chain(geom, s.beta, s.rho)
    ax = contact_axes(ch, s.psi, e)
    Rw = geom.R_w
    C = (ch.Ax + Rw * ax.ez[0], ch.Ay + Rw * ax.ez[1], ch.Az + Rw * ax.ez[2])
    # the three unknown directions of every wheel's contact force, body axes
    dirs = (ax.ex, tuple(-c for c in ax.ez), ax.ey)
    A = np.zeros((n, 9, 18))
    for k, d in enumerate(dirs):
        cols = slice(6 * k, 6 * k + 6)
        m = _cross_rows(C, d)
        for row in range(3):
            A[:, row, cols] = d[row]
            A[:, 3 + row, cols] = m[row]
        # moments about the bogie pivots and the differential, about body y: r_z F_x - r_x F_z
        Bx, Bz = ch.Ax - ch.r2x, ch.Az - ch.r2z
        my_b = (C[2] - Bz) * d[0] - (C[0] - Bx) * d[2]
        for row, side in enumerate(_BOGIE_SIDES):
            A[:, 6 + row, cols] = np.where(side, my_b, 0.0)
        my_d = (C[2] - geom.Z_od) * d[0] - (C[0] - geom.X_od) * d[2]
        A[:, 8, cols] = np.where(_LEFT, my_d, -my_d)
    r_, p_ = frames.tilt_in(
        geom,
        np.broadcast_to(np.asarray(roll, dtype=float), (n,)),
        np.broadcast_to(np.asarray(pitch, dtype=float), (n,)),
    )
    w = mass * gravity * np.stack([-np.sin(p_), np.cos(p_) * np.sin(r_), np.cos(p_) * np.cos(r_)], axis=1)
    b = np.zeros((n, 9))
    b[:, 0:3] = -w
    b[:, 3:6] = -np.cross(np.broadcast_to(cm, (n, 3)), w)
    winv = np.repeat(1.0 / np.asarray(weights, dtype=float), 6)
    AW = A * winv
    lam = np.linalg.solve(AW @ np.swapaxes(A, 1, 2), b[..., None])[..., 0]
    x = np.einsum("nij,ni->nj", AW, lam)
    T, N, S = x[:, 0:6], x[:, 6:12], x[:, 12:18]
    res = np.sqrt(T * T + N * N + S * S)
    return ContactForces(
        tractive=frames.wheels_out(geom, T, odd=True),
        normal=frames.wheels_out(geom, N, odd=False),
        side=frames.wheels_out(geom, S, odd=True),
        torque=frames.wheels_out(geom, Rw * T, odd=True),
        resultant=frames.wheels_out(geom, res, odd=False),
        lifting=frames.wheels_out(geom, N < 0.0, odd=False),
    )
