"""MuJoCo physics testbed: the simulated rocker-bogie rover (``Plant``) of any ``RoverGeometry``.

The plant knows nothing of TRCTL: it takes six wheel-rate commands and steering targets, steps the
physics, and returns sensors. Everything that leaves or enters it is in trctl's frames (conventions §2,
§4, §8, §10: z down); the one boundary is ``frames`` (MuJoCo sees ``(x, -y, -z)``). The model is built by
``model.build_spec`` on the ground of ``ground.patches_from_terrain``, with the parameters of
``config.PlantConfig``; samples are raw rows laid out by ``raw.RAW``.

Rolling resistance: MuJoCo's rigid contacts have none, so a wheel rolling on level ground needs no
drive torque at all and a loaded wheel's current is as low as a lifted one's (the wheelie detector
cannot tell them apart). Real wheels lose ``c_rr N`` of traction to tyre and ground deformation (the
resultant ground force acts ahead of the lowest point, ``e = c_rr R_w`` forward). The plant applies it
as the equivalent external moment ``-c_rr R_w N_i`` on each wheel about its axle, opposing its spin
(``PlantConfig.rolling_resistance``; larger on sand patches), with ``N_i`` the wheel's summed contact
normal force, refreshed every ``resistance_period`` (31 ms) and held in between. MuJoCo's native rolling
friction (``condim=6``) models the same torque but costs 2-3x the solver time and couples it with
sliding friction in one cone; the applied moment keeps the two independent, as in the offset-normal
model. With the default ``c_rr = 0.05`` a Scarecrow wheel rolling on flat ground draws ~0.4 A (the
flight average drive current was 0.35 A, paper Table 3), a lifted one the no-load 0.05 A.
"""

from __future__ import annotations

import numpy as np

from ...core import frames
from ...core.geometry import RoverGeometry
from ...core.rotations import euler_zyx, rotation_zyx
from . import _kernels as K
from .config import PlantConfig
from .frames import from_mujoco, quat_of_yaw, to_mujoco
from .ground import SurfacePatch, TerrainLike, ground_geom_names
from .model import STEERED, WHEEL_KEYS, build_spec, compile_model
from .raw import RAW, Sensors, decode_raw

__all__ = ["Plant"]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (n, 3) arrays (numpy's ``cross`` costs more than the arithmetic)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """``idx`` as the slice it equals when it is a contiguous increasing run, else ``idx`` itself."""
    idx = np.asarray(idx, dtype=np.int64)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


class Plant:
    """The simulated rover. ``command(theta_dot, psi)`` sets the servo targets; ``step(n)`` advances
    ``n`` physics steps; ``sensors()`` reads a sample. ``place(x, y, yaw)`` drops the rover on the
    terrain and ``settle()`` lets it come to rest.

    ``disable_wheel(i, mode)`` models a failed drive actuator: ``"locked"`` (brake on, held at rate 0
    whatever is commanded) or ``"free"`` (no torque, the wheel free-wheels).
    """

    def __init__(
        self,
        geom: RoverGeometry,
        cfg: PlantConfig | None = None,
        patches: list[SurfacePatch] | None = None,
        *,
        seed: int = 0,
        terrain: TerrainLike | None = None,
    ) -> None:
        import mujoco

        self._mj = mujoco
        self.geom = geom.validate()
        self.cfg = (cfg or PlantConfig()).validate()
        self.spec, hdata = build_spec(self.geom, self.cfg, patches)
        self.model = compile_model(self.spec, hdata)
        self.data = mujoco.MjData(self.model)
        self.terrain = terrain
        self.rng = np.random.default_rng(seed)
        m = self.model
        names = WHEEL_KEYS

        def jid(n: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)

        self._q_drive = np.array([m.jnt_qposadr[jid(f"drive_{n}")] for n in names])
        self._v_drive = np.array([m.jnt_dofadr[jid(f"drive_{n}")] for n in names])
        self._q_rk = [m.jnt_qposadr[jid("rocker_l")], m.jnt_qposadr[jid("rocker_r")]]
        self._v_rk = [m.jnt_dofadr[jid("rocker_l")], m.jnt_dofadr[jid("rocker_r")]]
        self._q_bg = np.array([m.jnt_qposadr[jid("bogie_l")], m.jnt_qposadr[jid("bogie_r")]])
        self._v_bg = np.array([m.jnt_dofadr[jid("bogie_l")], m.jnt_dofadr[jid("bogie_r")]])
        self._steer_wheels = [i for i in STEERED if self.geom.steerable[i]]
        self._q_steer = np.array([m.jnt_qposadr[jid(f"steer_{names[i]}")] for i in self._steer_wheels])
        self._a_drive = np.arange(6)
        self._a_steer = 6 + np.arange(len(self._steer_wheels))
        self._a_int = 6 + len(self._steer_wheels) + np.arange(6)  # the servos' integral parts
        self._act_int = np.array([m.actuator_actadr[a] for a in self._a_int])
        self._kv = float(m.actuator_gainprm[0, 0])
        ki = float(m.actuator_gainprm[self._a_int[0], 0])
        # anti-windup: the integral part alone never asks for more than the torque limit
        self._lag_max = self.cfg.drive_torque_limit / ki if ki > 0 else 0.0
        self._chassis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "chassis")
        self._imu = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "imu")
        self._chassis_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "chassis")
        self._wheel_body = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"wheel_{n}") for n in names]
        )
        self.geom_wheel = np.full(m.ngeom, -1, dtype=int)  # wheel index of each geom (tyre, grousers)
        for i, b in enumerate(self._wheel_body):
            self.geom_wheel[(m.geom_bodyid == b) & (m.geom_contype > 0)] = i
        self._disabled: dict[int, str] = {}
        self._cmd_rate = np.zeros(6)
        self._bias = np.asarray(self.cfg.gyro_bias, dtype=float)
        # rolling resistance (module docstring): c_rr of each ground geom, applied moments on the wheels
        used = patches if patches is not None else [SurfacePatch("plane", friction=self.cfg.friction)]
        self._geom_crr = np.zeros(m.ngeom)
        for k, patch in enumerate(used):
            for gname in ground_geom_names(k, patch):
                gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, gname)
                self._geom_crr[gid] = (
                    self.cfg.sand_rolling_resistance if patch.soft else self.cfg.rolling_resistance
                )
        self._rr_on = bool(self._geom_crr.any())
        crr_used = np.unique(self._geom_crr[self._geom_crr > 0])
        # one surface kind (all hard or all sand): no need to find which geom each wheel touches
        self._crr_uniform = float(crr_used[0]) if crr_used.size == 1 else None
        self._rr_every = max(1, int(round(self.cfg.resistance_period / self.cfg.timestep)))
        self._rr_left = 0
        self._touch = np.array(
            [m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"touch_{n}")] for n in names]
        )
        self._rr_w0 = 0.05 * self.geom.theta_dot_max  # spin rate below which the moment ramps to 0
        self._free = np.zeros(6, dtype=bool)
        self._ang_wheels = np.array(self._steer_wheels, dtype=int)
        self._raw = np.zeros(RAW.width)
        self._ar3 = np.arange(3)
        # the kernels' view of the above (``_kernels.read_row``): joint addresses, row layout, c_rr
        self._idx = np.array(
            [*self._q_rk, self._v_rk[0], *self._q_bg, *self._v_bg, len(self._steer_wheels),
             *self._steer_wheels, *self._q_steer, *self._q_drive, *self._v_drive], dtype=np.int64,
        )  # fmt: skip
        self._lay = np.array(
            [f.start if isinstance(f, slice) else f for f in (getattr(RAW, n) for n in RAW._fields[:-1])],
            dtype=np.int64,
        )
        self._geom_wheel = self.geom_wheel.astype(np.int64)
        self._crr = np.full(6, self._crr_uniform if self._crr_uniform is not None else 0.0)
        # the actuator and activation index sets as slices where they are contiguous (cheaper to index)
        self._c_drive, self._c_int, self._c_steer, self._c_act = (
            _as_slice(a) for a in (self._a_drive, self._a_int, self._a_steer, self._act_int)
        )
        # the kernels' arguments that stay put: MjData's fixed-size buffers do not move for its life
        d = self.data
        self._rr_fixed = (
            self._geom_wheel, self._geom_crr, self._crr_uniform is None, self._crr, d.sensordata,
            self._touch, d.qvel, self._v_drive, self._rr_w0, d.xmat, self._wheel_body, self.geom.R_w,
            d.xfrc_applied,
        )  # fmt: skip
        self._read_fixed = (
            self._lay, d.qpos, d.qvel, d.qfrc_actuator, self._idx, self._free, d.cvel, d.xpos,
            d.subtree_com, d.xmat, d.cfrc_int, self._geom_wheel, self._chassis_geom, self._wheel_body,
            self._chassis, self.geom.R_w,
        )  # fmt: skip

    # ------------------------------------------------------------------ placement
    def ground_height(self, x: float, y: float) -> float:
        """Terrain elevation h (m, up) under world (x, y), by a MuJoCo ray when no terrain is given."""
        if self.terrain is not None:
            return float(np.asarray(self.terrain.height(np.array([x]), np.array([y]))).reshape(-1)[0])
        mj = self._mj
        gid = np.zeros(1, dtype=np.int32)
        top = 50.0
        dist = mj.mj_ray(self.model, self.data, to_mujoco([x, y, -top]), np.array([0.0, 0.0, -1.0]),
                         None, 1, self._chassis, gid)  # fmt: skip
        return 0.0 if dist < 0 else top - dist

    def place(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0, clearance: float = 0.01) -> None:
        """Reset and put O over world (x, y) with heading ``yaw`` (rad, §10), the wheels just above the
        highest terrain under them; all joints at 0."""
        mj = self._mj
        mj.mj_resetData(self.model, self.data)
        yaw = float(frames.yaw_in(self.geom, yaw))  # the internal model's heading (§9)
        z = np.zeros(1)
        w = self.geom.wheel_positions @ rotation_zyx(z, z, np.array([yaw]))[0].T  # level, heading yaw
        h = max(self.ground_height(x + a, y + b) for a, b in zip(w[:, 0], w[:, 1], strict=True))
        qpos = self.data.qpos
        qpos[0:3] = to_mujoco([x, y, -(h + clearance)])
        qpos[3:7] = quat_of_yaw(yaw)
        self._cmd_rate[:] = 0.0
        self.data.ctrl[:] = 0.0  # mj_resetData also zeroed the integral parts' activations
        self._rr_left = 0  # mj_resetData cleared the applied moments
        mj.mj_forward(self.model, self.data)

    def settle(self, duration: float = 2.0) -> None:
        """Let the rover come to rest with the wheels held (rate 0)."""
        self.command(np.zeros(6), None)
        self.step(int(round(duration / self.cfg.timestep)))

    # ------------------------------------------------------------------ commands
    def disable_wheel(self, wheel: int, mode: str = "locked") -> None:
        """Fail drive ``wheel`` (0..5, the user's wheel order): ``mode`` ``"locked"`` or ``"free"``."""
        if not 0 <= wheel < 6:
            raise ValueError(f"disable_wheel: wheel index must be 0..5, got {wheel}")
        if mode not in ("locked", "free"):
            raise ValueError(f"disable_wheel: mode must be 'locked' or 'free', got {mode!r}")
        self._disabled[wheel] = mode
        k = int(frames.wheel_index_out(self.geom, np.array(wheel)))  # the internal model's wheel (§9)
        if mode == "free":
            for a in (k, self._a_int[k]):  # both parts of the servo
                self.model.actuator_gainprm[a, 0] = 0.0
                self.model.actuator_biasprm[a, 0:3] = 0.0
            self._free[k] = True
        self.command(self._cmd_rate, None)

    @property
    def disabled(self) -> dict[int, str]:
        return dict(self._disabled)

    def command(self, theta_dot: np.ndarray, psi: np.ndarray | None) -> None:
        """Set the six wheel-rate targets (rad/s, §8) and, if given, the steering targets (6,) (rad,
        §4; middle entries ignored). Non-finite rates are refused (held at their previous value).

        Parameters: ``theta_dot`` — (6,) rates; ``psi`` — (6,) steering angles or None (unchanged).
        The servos' integrated targets are kept within the lag at which the integral part alone reaches
        the torque limit (anti-windup, applied once per command rather than every physics step)."""
        td = np.asarray(theta_dot, dtype=float).reshape(6)
        self._cmd_rate = np.where(np.isfinite(td), td, self._cmd_rate)  # the user's frame, a new array
        rate = self._cmd_rate
        if self._disabled:  # locked: held at rate 0; free: no torque whatever the target
            rate = rate.copy()
            for i in self._disabled:
                rate[i] = 0.0
        rate = frames.wheels_in(self.geom, rate, odd=True)
        d = self.data
        ctrl = d.ctrl
        ctrl[self._c_drive] = rate
        ctrl[self._c_int] = rate
        if self._lag_max > 0:
            q = d.qpos[self._q_drive]
            act = d.act
            act[self._c_act] = act[self._c_act].clip(q - self._lag_max, q + self._lag_max)
        if psi is not None:
            ps = frames.wheels_in(self.geom, np.asarray(psi, dtype=float).reshape(6), odd=False)
            ps = ps[self._ang_wheels]
            lim = self.geom.steer_limit
            cur = ctrl[self._c_steer]
            ctrl[self._c_steer] = np.where(np.isfinite(ps), ps.clip(-lim, lim), cur)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps, refreshing the rolling-resistance moments every
        ``resistance_period`` (module docstring)."""
        n = int(n)
        mj, m, d = self._mj, self.model, self.data
        if not self._rr_on:
            if n > 0:
                mj.mj_step(m, d, nstep=n)
            return
        while n > 0:
            if self._rr_left <= 0:
                self._update_resistance()
                self._rr_left = self._rr_every
            k = min(n, self._rr_left)
            mj.mj_step(m, d, nstep=k)
            n -= k
            self._rr_left -= k

    @property
    def time(self) -> float:
        return float(self.data.time)

    def _wheel_contacts(self):
        """(one-hot wheel matrix (6, k), contact indices, other geoms, wheel-is-geom1, efc addresses) of
        the active wheel-ground contacts, or None; and the chassis-contact flag."""
        d = self.data
        n = d.ncon
        if n == 0:
            return None, False
        con = d.contact
        gg = con.geom[:n]
        adr = con.efc_address[:n]
        w = self.geom_wheel[gg]  # (n, 2)
        chassis = bool((gg == self._chassis_geom).any())
        sel = np.flatnonzero((w.max(axis=1) >= 0) & (adr >= 0))
        if sel.size == 0:
            return None, chassis
        ws = w[sel]
        first = ws[:, 0] >= 0
        wheel = np.where(first, ws[:, 0], ws[:, 1])
        onehot = np.zeros((6, sel.size))
        onehot[wheel, np.arange(sel.size)] = 1.0
        other = np.where(first, gg[sel, 1], gg[sel, 0])
        return (onehot, sel, other, first, adr[sel]), chassis

    def _update_resistance(self) -> None:
        """Rolling resistance moments ``-c_rr R_w N_i`` about each wheel's axle, opposing its spin; ``N_i``
        from the wheel's touch sensor (summed contact normal force, computed by MuJoCo in the step)
        and ``c_rr`` of the surface under it (``_update_resistance_reference``, in numba)."""
        if self._crr_uniform is not None:  # one surface kind: c_rr as it is
            K.resistance_moments(*self._rr_fixed[3:])
            return
        d = self.data
        con = d.contact
        ground = (d.ncon, con.geom, con.efc_address, d.efc_force)
        if not K.resistance(*ground, *self._rr_fixed):  # BLAS's sums of the c_rr weights
            onehot, fn, fc = K.resistance_contacts(*ground, *self._rr_fixed[:2])
            K.crr_weighted(onehot @ fn, onehot @ fc, self._crr)
            K.resistance_moments(*self._rr_fixed[3:])

    def _update_resistance_reference(self) -> None:
        """``_update_resistance`` in numpy (the readable reference of the kernels)."""
        d = self.data
        N = d.sensordata[self._touch]
        if self._crr_uniform is None:
            c, _ = self._wheel_contacts()
            crr: np.ndarray | float = self._crr_of_wheels(c)
        else:
            crr = self._crr_uniform
        spin = np.clip(d.qvel[self._v_drive] / self._rr_w0, -1.0, 1.0)
        axle = d.xmat[self._wheel_body][:, 1::3]  # column y of each wheel's rotation: its hinge axis
        d.xfrc_applied[self._wheel_body, 3:6] = -(self.geom.R_w * crr * N * spin)[:, None] * axle

    def _crr_of_wheels(self, c) -> np.ndarray:
        if c is None:
            return np.zeros(6)
        onehot, _, other, _, adr = c
        fn = self.data.efc_force[adr]
        w = onehot @ fn
        return np.where(w > 0, (onehot @ (fn * self._geom_crr[other])) / np.where(w > 0, w, 1.0), 0.0)

    def wheel_forces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(normal, tangential, resultant) ground force on each wheel, N (see ``Sensors``); the hub
        loads follow in ``read``'s row (``RAW.hub``)."""
        r = self.read(self._raw)
        return r[RAW.normal].copy(), r[RAW.tangential].copy(), r[RAW.resultant].copy()

    def _read_forces(self, row: np.ndarray) -> None:
        d = self.data
        c, chassis = self._wheel_contacts()
        row[RAW.chassis] = float(chassis)
        b = self._wheel_body
        # wheel centre velocity and spin (world, MuJoCo axes) from the com-based velocities of the step
        cv = d.cvel[b]
        w_abs = cv[:, 0:3]
        v_c = cv[:, 3:6] + _cross(w_abs, d.xpos[b] - d.subtree_com[self._chassis])
        axle = d.xmat[b][:, 1::3]  # column y of each wheel's rotation: its hinge axis
        row[RAW.rim_speed] = (w_abs * axle).sum(axis=1) * self.geom.R_w
        self._mj.mj_rnePostConstraint(self.model, d)  # the hub load cells (``read``)
        hub = d.cfrc_int[b, 3:6]
        row[RAW.hub] = np.sqrt((hub * hub).sum(axis=1))
        if c is None:
            row[RAW.normal] = row[RAW.tangential] = row[RAW.resultant] = 0.0
            row[RAW.ground_speed] = np.nan
            return
        onehot, sel, _, first, adr = c
        # elliptic cone: (normal, t1, t2) in the contact frame, whose rows are world axes; the normal
        # points from geom1 to geom2, so a wheel that is geom1 receives minus the contact force
        f = d.efc_force[adr[:, None] + self._ar3]
        frame = d.contact.frame[sel].reshape(-1, 3, 3)
        sign = np.where(first, -1.0, 1.0)
        fs = f * sign[:, None]
        cols = np.empty((sel.size, 7))
        cols[:, 0:3] = np.einsum("ki,kij->kj", fs, frame)  # total force, world axes
        cols[:, 3:6] = fs[:, 0:1] * frame[:, 0, :]  # its normal part
        cols[:, 6] = f[:, 0]
        per = onehot @ cols  # (6, 7) sums per wheel
        tot, nvec = per[:, 0:3], per[:, 3:6]
        tang = tot - nvec
        row[RAW.normal] = per[:, 6]
        row[RAW.tangential] = np.sqrt((tang * tang).sum(axis=1))
        row[RAW.resultant] = np.sqrt((tot * tot).sum(axis=1))
        # slip truth: the wheel centre's speed along the contact tangent (rolling direction in the
        # contact plane: axle x normal), the ground being at rest; NaN for a wheel off the ground
        tdir = _cross(axle, nvec)
        tn = np.sqrt((tdir * tdir).sum(axis=1))
        ok = per[:, 6] > 1e-6
        vt = (v_c * tdir).sum(axis=1) / np.where(ok, tn, 1.0)
        row[RAW.ground_speed] = np.where(ok & (tn > 0), vt, np.nan)

    def chassis_in_contact(self) -> bool:
        d = self.data
        n = d.ncon
        if n == 0:
            return False
        return bool(
            np.any((d.contact.geom1[:n] == self._chassis_geom) | (d.contact.geom2[:n] == self._chassis_geom))
        )

    def read(self, row: np.ndarray | None = None) -> np.ndarray:
        """The raw sample (``RAW.width``,): MuJoCo-axis quantities copied straight from ``mjData`` and
        the per-wheel contact forces, written into ``row`` (a preallocated buffer row) or a new array.
        ``decode`` turns stacked rows into trctl frames in one vectorised pass. Ground truth: no noise.
        (``read_reference`` in numba.)"""
        r = np.empty(RAW.width) if row is None else row
        m, d = self.model, self.data
        # the hub load cell: the force the wheel's hub transmits (wheel-parent interaction force, which
        # includes the wheel's weight and inertia, unlike the contact resultant)
        self._mj.mj_rnePostConstraint(m, d)
        con = d.contact
        if not K.read_row(r, d.time, d.ncon, con.geom, con.efc_address, con.frame, d.efc_force,
                          *self._read_fixed):  # fmt: skip
            self.read_reference(r)
        return r

    def read_reference(self, row: np.ndarray | None = None) -> np.ndarray:
        """``read`` in numpy: the readable reference of ``_kernels.read_row``."""
        r = np.empty(RAW.width) if row is None else row
        d = self.data
        q, v = d.qpos, d.qvel
        r[RAW.t] = d.time
        r[RAW.qroot] = q[0:7]
        r[RAW.vroot] = v[0:6]
        r[RAW.beta] = q[self._q_rk[0]]
        r[RAW.rocker_right] = q[self._q_rk[1]]
        r[RAW.beta_dot] = v[self._v_rk[0]]
        r[RAW.rho] = q[self._q_bg]
        r[RAW.rho_dot] = v[self._v_bg]
        psi = r[RAW.psi]
        psi[:] = 0.0
        psi[self._ang_wheels] = q[self._q_steer]
        r[RAW.wheel_angle] = q[self._q_drive]
        r[RAW.wheel_rate] = v[self._v_drive]
        tq = d.qfrc_actuator[self._v_drive]  # both servo parts, after the joint's torque limit
        r[RAW.torque] = np.where(self._free, 0.0, tq)
        self._read_forces(r)
        return r

    def decode(self, raw: np.ndarray) -> dict[str, np.ndarray]:
        """Stacked raw samples (N, ``RAW.width``) in trctl frames (conventions §2, §4, §8, §10), keyed
        like ``Sensors`` (``omega`` without noise or bias, ``current`` from ``PlantConfig.current``)."""
        return decode_raw(raw, self.cfg, self.geom)

    def sensors(self, raw: np.ndarray | None = None) -> Sensors:
        """Read one sample (noise from the plant's seeded generator); ``raw``: a row ``read`` has just
        taken of the current state, to skip reading it again. The values of ``decode`` on the one row
        (``sensors_reference``), computed without its per-call cost on a one-row stack."""
        raw = self.read(self._raw) if raw is None else raw
        if self.geom.reversed:  # the user's frame (``raw.to_user_frame``) on decode's path
            return self.sensors_reference(raw)
        L = RAW
        v = np.empty(18)
        K.sense_row(raw[L.qroot], raw[L.vroot], self._bias, v)
        roll, pitch, yaw = euler_zyx(v[3:12].reshape(1, 3, 3))
        return self._sensors(
            raw, v[12:15], float(roll[0]), float(pitch[0]), float(yaw[0]), float(raw[L.beta]),
            raw[L.rho].copy(), raw[L.psi].copy(), v[0:3], v[15:18], self.cfg.current(raw[L.torque]),
        )  # fmt: skip

    def sensors_reference(self, raw: np.ndarray) -> Sensors:
        """``sensors`` through ``decode`` (any rover, a reversed one in its user frame)."""
        d = decode_raw(raw[None, :], self.cfg, self.geom)
        return self._sensors(
            raw, d["omega"][0] + self._bias, float(d["roll"][0]), float(d["pitch"][0]),
            float(d["yaw"][0]), float(d["beta"][0]), d["rho"][0], d["psi"][0], d["position"][0],
            d["velocity"][0], d["current"][0], d,
        )  # fmt: skip

    def _sensors(
        self, raw, omega, roll, pitch, yaw, beta, rho, psi, position, velocity, current, d=None
    ) -> Sensors:
        """The ``Sensors`` of one raw row (``d``: its decoded values, else the row's own columns),
        the noise drawn in a fixed order."""
        cfg, L = self.cfg, RAW

        def col(key: str, sl: slice) -> np.ndarray:
            return raw[sl].copy() if d is None else d[key][0]

        if cfg.angle_noise > 0:
            beta += float(self.rng.normal(0.0, cfg.angle_noise))
            rho = rho + self.rng.normal(0.0, cfg.angle_noise, 2)
            psi[self._steer_wheels] += self.rng.normal(0.0, cfg.angle_noise, len(self._steer_wheels))
        if cfg.gyro_noise > 0:
            omega = omega + self.rng.normal(0.0, cfg.gyro_noise, 3)
        return Sensors(
            t=float(raw[L.t]), omega=omega, roll=roll, pitch=pitch, yaw=yaw, beta=beta,
            beta_dot=float(raw[L.beta_dot]) if d is None else float(d["beta_dot"][0]), rho=rho,
            rho_dot=col("rho_dot", L.rho_dot), rocker_right=float(raw[L.rocker_right]), psi=psi,
            wheel_angle=col("wheel_angle", L.wheel_angle), wheel_rate=col("wheel_rate", L.wheel_rate),
            drive_torque=col("torque", L.torque), drive_current=current,
            normal_force=col("normal", L.normal), tangential_force=col("tangential", L.tangential),
            resultant_force=col("resultant", L.resultant), position=position, velocity=velocity,
            chassis_contact=bool(raw[L.chassis]), hub_force=col("hub", L.hub),
        )  # fmt: skip

    def wheel_centres(self) -> np.ndarray:
        """World positions (6, 3) of the wheel centres, trctl axes (for tests and plots)."""
        mj = self._mj
        out = np.zeros((6, 3))
        for i, n in enumerate(WHEEL_KEYS):
            b = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_BODY, f"wheel_{n}")
            out[i] = from_mujoco(self.data.xpos[b])
        return frames.wheels_axis1(self.geom, out[None])[0]
