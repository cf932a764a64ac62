"""The 3D kinematic simulator: the rover settled on a terrain along a path, and its ideal signals
(paper Sec. 2.8: "settling the rover on the terrain at very short spatial intervals").

``simulate(geom, terrain, cmd, distance=...)`` moves O along the commanded path — straight, an arc
about the ICR at body (0, r), or a turn in place; forward or backward (conventions §6) — with the
double-Ackermann steering of ``trctl.planar_rates`` and at the planar baseline's speed; at every
``spacing`` (default 1 mm of O's travel; of the farthest wheel's for a turn in place) the rover is
settled (``trctl.sim.settle``: z, roll, pitch, beta, rho1, rho2 so that every wheel touches).

From the settled poses, by **4th-order central finite differences** in time (5-point stencil; two
extra poses are settled beyond each end so every output sample has its full stencil):

- the sensor signals in the core's input form (``RoverState``, user frame, conventions §4, §9):
  body rates omega = vee(R^T dR/dt), beta, beta_dot, rho, rho_dot, psi;
- the true body velocity of O in body axes, ``v_body = R^T dp/dt`` (ydot included);
- each wheel centre's velocity in its wheel frame, ``W^T dA/dt`` (its y component is sideways skid);
- two ideal no-slip drive-motor rates (conventions §8: ``R_w theta_dot = V^x + R_w zeta^y``, with
  ``zeta^y`` the wheel mount's angular velocity, from ``dR_link/dt R_link^T``, along the axle):

  (a) **geometric**: ``eta_geometric`` is the rim angle of the actual touching point, ``V^x`` the
      centre's velocity along the rim tangent there;
  (b) **paper** (Sec. 2.3): ``eta_paper = -arctan(v_z / v_x)``, the contact point where the centre's
      velocity in the wheel's x-z plane is perpendicular to AC; ``V^x = sign(v_x) |(v_x, v_z)|``.

  They agree wherever the wheel centre's velocity lies in the tangent plane's direction across the
  wheel, i.e. whenever the wheel does not skid sideways on a surface tilted across it. With
  sideways skid ``v_y`` on a surface whose normal leans sideways, the true contact moves off the
  point where ``v`` is perpendicular to AC and the two rates differ (see ``docs/validation.md``).

All computation is in the internal (paper) frame; the results are converted to the user's frame
(conventions §9) for reversed rovers.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core import frames
from ..core.ackermann import planar_internal
from ..core.contact import ContactAngles, contact_angles, contact_angles_for_velocity
from ..core.geometry import WHEEL_NAMES, RoverGeometry
from ..core.rates import WheelRates, wheel_rates, wheel_rates_for_velocity
from ..core.rotations import rotation_zyx
from ..core.state import DriveCommand, RoverState
from ..terrain import Terrain
from .settle import Rig, Settled, settle

__all__ = ["KinematicRun", "simulate", "path_poses", "fd_derivative", "ApproximationError"]

FD_ORDER = 4
FD_PAD = 2  # samples beyond each end for the 5-point stencil


def fd_derivative(f: np.ndarray, dt: float) -> np.ndarray:
    """4th-order central derivative along axis 0 of samples spaced ``dt``; returns the interior
    (``len(f) - 4`` samples, aligned with ``f[2:-2]``)."""
    return (f[:-4] - 8.0 * f[1:-3] + 8.0 * f[3:-1] - f[4:]) / (12.0 * dt)


def _vee(M: np.ndarray) -> np.ndarray:
    """Axial vector of the skew part of M (..., 3, 3)."""
    return 0.5 * np.stack(
        [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1
    )


def path_poses(
    geom: RoverGeometry, cmd: DriveCommand, k: np.ndarray, spacing: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """World (x, y, yaw) of O in the **user** frame at sample indices ``k`` (conventions §6, §10: O
    starts at the origin heading +x), the distance travelled ``s`` (of O; for a turn in place, of the
    farthest wheel) and the time ``t`` at the planar baseline's speed."""
    p = planar_internal(geom, frames.cmd_in(geom, cmd))
    s = k * spacing
    if cmd.is_turn_in_place:
        far = float(np.hypot(geom.wheel_positions[:, 0], geom.wheel_positions[:, 1]).max())
        yaw = cmd.direction * s / far
        t = s / (far * abs(p.omega_z))
        z = np.zeros_like(s)
        return z, z.copy(), yaw, s, t
    v = abs(p.xdot)  # |xdot| is the same in both frames
    t = s / v
    sgn = cmd.direction  # the user's direction: the sign of the user's xdot
    if cmd.is_straight:
        return sgn * s, np.zeros_like(s), np.zeros_like(s), s, t
    r = cmd.radius
    yaw = sgn * s / r  # omega_z = xdot / r
    return r * np.sin(yaw), r * (1.0 - np.cos(yaw)), yaw, s, t


@dataclass(frozen=True)
class ApproximationError:
    """The price of the flat-ground approximation (Sec. 2.6, eq 10) on one run, over its smooth
    samples: the real algorithm (``contact_angles`` + ``wheel_rates`` with the true ``RoverState``)
    against the ideal rates (paper definition), both normalised so the fastest wheel is at the cap."""

    samples: int
    eta_max_deg: float
    eta_rms_deg: float
    rate_max: float  # max |error| / cap
    rate_rms: float
    worst_wheel: str


@dataclass(frozen=True)
class KinematicRun:
    """A settled run (N samples, user frame; conventions §4, §9, §10).

    - ``s`` distance travelled (m), ``t`` time (s) at the planar baseline's speed;
    - ``position`` (N, 3) world position of O; ``roll``, ``pitch``, ``yaw`` (N,) attitude (§10);
    - ``state``: the sensor signals as the core's ``RoverState``;
    - ``v_body`` (N, 3): true velocity of O in body axes;
    - ``wheel_centers`` (N, 6, 3), ``contact_points`` (N, 6, 3): world; ``wheel_velocity`` (N, 6, 3):
      each centre's velocity in its wheel frame (x rolling, y sideways, z);
    - ``skid`` (N, 6): sideways velocity (m/s, along the axle) of the contact point fixed to the wheel
      mount; ``cross_tilt`` (N, 6): sine of the surface's tilt across the wheel (unit surface normal
      along the axle). The two contact definitions differ only where both are non-zero;
    - ``eta_geometric``, ``eta_paper`` (N, 6): contact angles (rad) of definitions (a) and (b);
    - ``theta_dot_geometric``, ``theta_dot_paper`` (N, 6): ideal no-slip drive-motor rates, rad/s;
    - ``lifted`` (N, 6): wheel off the ground (a joint at its limit); its angles and rates are NaN;
    - ``converged`` (N,): the pose solve converged; ``smooth`` (N,): no contact jump (a rock edge)
      and no lift change within the finite-difference stencil, so the derivatives are valid there;
    - ``edge_distance`` (N,): travel (m) to the nearest contact jump or lift change (inf if none).
      Just after a wheel meets a rock edge the pose can change very fast (a link nearly square to the
      contact normal), so finite differences need a margin of a few cm there to reach 1e-6.
    """

    geom: RoverGeometry
    terrain: Terrain
    cmd: DriveCommand
    spacing: float
    s: np.ndarray
    t: np.ndarray
    position: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    state: RoverState
    v_body: np.ndarray
    wheel_centers: np.ndarray
    contact_points: np.ndarray
    wheel_velocity: np.ndarray
    skid: np.ndarray
    cross_tilt: np.ndarray
    eta_geometric: np.ndarray
    eta_paper: np.ndarray
    theta_dot_geometric: np.ndarray
    theta_dot_paper: np.ndarray
    lifted: np.ndarray
    converged: np.ndarray
    smooth: np.ndarray
    edge_distance: np.ndarray
    fd_order: int = FD_ORDER
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.s.shape[0]

    # ---------------------------------------------------------------- the core, fed by this run
    def core_for_velocity(self) -> tuple[ContactAngles, WheelRates]:
        """The core's Sec. 2.8 entry points fed the *true* body velocity of O."""
        ca = contact_angles_for_velocity(self.geom, self.state, self.v_body)
        return ca, wheel_rates_for_velocity(self.geom, self.state, ca.eta, self.v_body)

    def algorithm(self) -> tuple[ContactAngles, WheelRates]:
        """The real algorithm: flat-ground velocity approximation (eq 10), true sensor signals."""
        ca = contact_angles(self.geom, self.state, self.cmd)
        return ca, wheel_rates(self.geom, self.state, ca.eta, self.cmd)

    def approximation_error(self) -> ApproximationError:
        """Flat-ground approximation against the ideal rates (paper definition), see the class."""
        ca, w = self.algorithm()
        cap = self.cmd.cap(self.geom.theta_dot_max)
        ok = self.smooth & ~self.lifted.any(axis=1) & ~w.fallback
        ideal = self.theta_dot_paper[ok]
        scale = cap / np.abs(ideal).max(axis=1)
        err = np.abs(w.theta_dot[ok] - ideal * scale[:, None]) / cap
        deta = np.degrees(ca.eta[ok] - self.eta_paper[ok])
        if not ok.any():
            return ApproximationError(0, math.nan, math.nan, math.nan, math.nan, "")
        return ApproximationError(
            int(ok.sum()),
            float(np.abs(deta).max()),
            float(np.sqrt(np.mean(deta**2))),
            float(err.max()),
            float(np.sqrt(np.mean(err**2))),
            WHEEL_NAMES[int(np.unravel_index(np.argmax(err), err.shape)[1])],
        )

    # ---------------------------------------------------------------- output
    def to_table(self) -> dict[str, np.ndarray]:
        """Flat columns (one per scalar signal) for Parquet/CSV (``trctl.io.logs.write_table``)."""
        c: dict[str, np.ndarray] = {"s": self.s, "time": self.t}
        for k, a in enumerate("xyz"):
            c[f"{a}"] = self.position[:, k]
        c.update(roll=self.roll, pitch=self.pitch, yaw=self.yaw)
        st = self.state
        for k, a in enumerate("xyz"):
            c[f"omega_{a}"] = st.omega[:, k]
        c.update(beta=st.beta, beta_dot=st.beta_dot)
        for k, side in enumerate(("left", "right")):
            c[f"rho_{side}"] = st.rho[:, k]
            c[f"rho_dot_{side}"] = st.rho_dot[:, k]
        for k, a in enumerate(("xdot", "ydot", "zdot")):
            c[a] = self.v_body[:, k]
        per = {
            "psi": st.psi,
            "eta_geometric": self.eta_geometric,
            "eta_paper": self.eta_paper,
            "theta_dot_geometric": self.theta_dot_geometric,
            "theta_dot_paper": self.theta_dot_paper,
            "skid": self.skid,
            "cross_tilt": self.cross_tilt,
            "lifted": self.lifted,
        }
        for name, arr in per.items():
            for i, w in enumerate(WHEEL_NAMES):
                c[f"{name}_{w}"] = np.ascontiguousarray(arr[:, i])
        c["converged"] = self.converged
        c["smooth"] = self.smooth
        c["edge_distance"] = self.edge_distance
        return {k: np.ascontiguousarray(v) for k, v in c.items()}

    def metadata(self) -> dict[str, str]:
        from ..io.strict_json import dumps

        return {
            "rover": self.geom.name,
            "terrain": dumps(self.terrain.to_dict()),
            "radius": repr(self.cmd.radius),
            "direction": str(self.cmd.direction),
            "spacing_m": repr(self.spacing),
            "fd_order": str(self.fd_order),
        }

    def save(self, path: Any) -> Any:
        """Write ``to_table()`` with ``trctl.io.logs.write_table`` (format by extension)."""
        from ..io.logs import write_table

        return write_table(path, self.to_table(), metadata=self.metadata(), topic="kinematic")


def _jumps(phi: np.ndarray, lifted: np.ndarray, spacing: float, Rw: float) -> np.ndarray:
    """(N,) True where a contact jumps between samples k and k+1 (or a wheel lifts/lands)."""
    thr = 10.0 * spacing / Rw + 1e-6  # a rolling contact moves ~ds/(R_w + radius) per sample
    d = np.abs(np.diff(np.where(lifted, 0.0, phi), axis=0)) > thr
    d |= np.diff(lifted.astype(int), axis=0) != 0
    return np.asarray(d.any(axis=1))


def simulate(
    geom: RoverGeometry,
    terrain: Terrain,
    cmd: DriveCommand | None = None,
    *,
    distance: float = 2.0,
    angle: float | None = None,
    spacing: float = 1e-3,
    start: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> KinematicRun:
    """Settle the rover along ``cmd``'s path over ``terrain`` and derive its ideal signals.

    ``distance``: travel of O (m) for straight and arcs; ``angle``: yaw (rad, > 0) for a turn in
    place (``distance`` then is the farthest wheel's arc). ``spacing``: sample interval (m of travel).
    ``start``: world (x, y, yaw) of O at the start (conventions §10; default the origin, heading +x).
    Raises ``ValueError`` for bad arguments; a pose that cannot be solved is flagged (``converged``),
    never returned as if valid.
    """
    cmd = DriveCommand() if cmd is None else cmd
    if not isinstance(terrain, Terrain):
        raise ValueError(f"terrain: expected a trctl.terrain.Terrain, got {type(terrain).__name__}")
    if not (isinstance(spacing, (int, float)) and math.isfinite(spacing) and 0 < spacing <= 0.05):
        raise ValueError(f"spacing: must lie in (0, 0.05] m, got {spacing!r}")
    if cmd.is_turn_in_place and angle is not None:
        if not (math.isfinite(angle) and angle > 0):
            raise ValueError(f"angle: must be finite and > 0 rad, got {angle!r}")
        far = float(np.hypot(geom.wheel_positions[:, 0], geom.wheel_positions[:, 1]).max())
        distance = angle * far
    if not (math.isfinite(distance) and distance > 0):
        raise ValueError(f"distance: must be finite and > 0 m, got {distance!r}")
    n = int(math.floor(distance / spacing + 1e-9)) + 1
    if n < 2:
        raise ValueError(f"distance: {distance} m is shorter than one spacing ({spacing} m)")
    k = np.arange(-FD_PAD, n + FD_PAD, dtype=float)
    x, y, yaw_u, s, t = path_poses(geom, cmd, k, spacing)
    x0, y0, yaw0 = (float(v) for v in start)
    if not all(map(math.isfinite, (x0, y0, yaw0))):
        raise ValueError(f"start: must be a finite (x, y, yaw), got {start!r}")
    if (x0, y0, yaw0) != (0.0, 0.0, 0.0):
        c, sn = math.cos(yaw0), math.sin(yaw0)
        x, y, yaw_u = x0 + c * x - sn * y, y0 + sn * x + c * y, yaw_u + yaw0
    ci = frames.cmd_in(geom, cmd)
    planar = planar_internal(geom, ci)
    psi_i = planar.psi
    yaw_i = frames.yaw_in(geom, yaw_u)
    res = settle(geom, terrain, psi_i, x, y, yaw_i)
    dt = float(t[1] - t[0])
    return _signals(geom, terrain, cmd, spacing, res, x, y, yaw_i, psi_i, s, t, dt)


def _signals(
    geom: RoverGeometry,
    terrain: Terrain,
    cmd: DriveCommand,
    spacing: float,
    res: Settled,
    x: np.ndarray,
    y: np.ndarray,
    yaw_i: np.ndarray,
    psi_i: np.ndarray,
    s: np.ndarray,
    t: np.ndarray,
    dt: float,
) -> KinematicRun:
    q = res.q
    rig = Rig.of(geom, psi_i)
    R = rotation_zyx(q[:, 1], q[:, 2], yaw_i)
    p = np.stack([x, y, q[:, 0]], axis=-1)
    _, alpha, ca, sa, _, A = rig.links(q[:, 3], q[:, 4:6])
    Aw = p[:, None, :] + np.einsum("nij,nwj->nwi", R, A)
    # link frames in world: R R_y(alpha); wheel frames: R R_y(alpha) R_z(psi)
    Ry = np.zeros((*alpha.shape, 3, 3))
    Ry[..., 0, 0], Ry[..., 0, 2], Ry[..., 1, 1], Ry[..., 2, 0], Ry[..., 2, 2] = ca, sa, 1.0, -sa, ca
    RL = np.einsum("nij,nwjk->nwik", R, Ry)
    Rz = np.zeros((6, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = (
        rig.cpsi,
        -rig.spsi,
        rig.spsi,
        rig.cpsi,
        1.0,
    )
    W = np.einsum("nwij,wjk->nwik", RL, Rz)
    u, _ = rig.rim(ca, sa, res.phi)
    C = Aw + rig.Rw * np.einsum("nij,nwj->nwi", R, u)

    sl = slice(FD_PAD, -FD_PAD)
    dR = fd_derivative(R, dt)
    omega = _vee(np.einsum("nji,njk->nik", R[sl], dR))  # R^T dR = [omega]x, body axes
    v_body = np.einsum("nji,nj->ni", R[sl], fd_derivative(p, dt))
    beta_dot = fd_derivative(q[:, 3], dt)
    rho_dot = fd_derivative(q[:, 4:6], dt)
    Wc = W[sl]
    v_w = np.einsum("nwji,nwj->nwi", Wc, fd_derivative(Aw, dt))  # centre velocity in wheel axes
    Om = _vee(np.einsum("nwij,nwkj->nwik", fd_derivative(RL, dt), RL[sl]))  # dR_L R_L^T = [Omega]x, world
    zeta_y = np.einsum("nwi,nwi->nw", Om, Wc[..., :, 1])  # along the axle (wheel y)
    Rw = geom.R_w
    ey_w = Wc[..., :, 1]
    u_w = np.einsum("nij,nwj->nwi", R[sl], u[sl])  # rim direction A -> C, world
    skid = v_w[..., 1] + Rw * np.einsum("nwi,nwi->nw", np.cross(Om, u_w), ey_w)
    Cs = C[sl]
    hx, hy = terrain.gradient(Cs[..., 0], Cs[..., 1])
    nrm = np.stack([hx, hy, np.ones_like(hx)], -1) / np.sqrt(1 + hx * hx + hy * hy)[..., None]
    cross_tilt = np.einsum("nwi,nwi->nw", nrm, ey_w)
    lifted = res.lifted[sl]
    phi = res.phi[sl]
    vx, vz = v_w[..., 0], v_w[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        eta_p = -np.arctan(vz / vx)  # eq 40 (conventions §7)
    Vx_p = np.sign(vx) * np.hypot(vx, vz)
    Vx_g = vx * np.cos(phi) - vz * np.sin(phi)  # along the rim tangent R_y(phi) e_x (§3)
    nan = np.where(lifted, np.nan, 1.0)
    td_p = (Vx_p / Rw + zeta_y) * nan
    td_g = (Vx_g / Rw + zeta_y) * nan
    eta_p = eta_p * nan
    eta_g = phi * nan

    jump = _jumps(res.phi, res.lifted, spacing, Rw)  # between padded samples k, k+1
    bad = ~res.converged
    # sample k (padded index) is smooth if no jump and all poses converged within k-2..k+2
    npad = q.shape[0]
    near = np.zeros(npad, dtype=bool)
    for d in range(-2, 2):  # jump between j and j+1 touches the stencils of j-1 .. j+2
        idx = np.arange(npad - 1) + d + 1
        m = (idx >= 0) & (idx < npad)
        near[idx[m]] |= jump[m]
    for d in range(-2, 3):
        idx = np.arange(npad) + d
        m = (idx >= 0) & (idx < npad)
        near[idx[m]] |= bad[m]
    smooth = ~near[sl]
    sj = 0.5 * (s[:-1] + s[1:])[jump]  # where each jump happens
    edge = np.full(s[sl].shape, np.inf)
    for a in range(0, sj.size, 256):  # blocks keep the (N, jumps) temporary small
        edge = np.minimum(edge, np.abs(s[sl][:, None] - sj[None, a : a + 256]).min(axis=1))

    st_i = RoverState(
        omega=omega, beta=q[sl, 3], beta_dot=beta_dot, rho=q[sl, 4:6], rho_dot=rho_dot,
        psi=np.broadcast_to(psi_i, (omega.shape[0], 6)),
    )  # fmt: skip
    wheels = functools.partial(frames.wheels_axis1, geom)  # user wheel order (§9)
    roll_u, pitch_u, yaw_u = frames.attitude_out(geom, q[sl, 1], q[sl, 2], yaw_i[sl])
    return KinematicRun(
        geom=geom,
        terrain=terrain,
        cmd=cmd,
        spacing=spacing,
        s=s[sl].copy(),
        t=t[sl].copy(),
        position=p[sl].copy(),
        roll=np.array(roll_u),
        pitch=np.array(pitch_u),
        yaw=np.array(yaw_u),
        state=frames.state_in(geom, st_i),  # its own inverse (§9)
        v_body=frames.vector_out(geom, v_body),
        wheel_centers=wheels(Aw[sl]),
        contact_points=wheels(C[sl]),
        wheel_velocity=frames.vector_out(geom, wheels(v_w)),
        skid=wheels(np.where(lifted, np.nan, skid), odd=True),  # lateral: y flips with the frame
        cross_tilt=wheels(np.where(lifted, np.nan, cross_tilt), odd=True),
        eta_geometric=frames.wheels_out(geom, eta_g, odd=True),
        eta_paper=frames.wheels_out(geom, eta_p, odd=True),
        theta_dot_geometric=frames.wheels_out(geom, td_g, odd=True),
        theta_dot_paper=frames.wheels_out(geom, td_p, odd=True),
        lifted=wheels(lifted),
        converged=res.converged[sl].copy(),
        smooth=smooth,
        edge_distance=edge,
        info={"iterations_max": int(res.iterations.max()), "clearance_max": float(np.nanmax(res.clearance))},
    )
