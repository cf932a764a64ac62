"""The MuJoCo model of a rocker-bogie rover, built with MuJoCo's model-editing API (``mujoco.MjSpec``).

``build_spec`` turns any ``RoverGeometry`` (conventions §5) and ``PlantConfig`` into a spec on the ground
``patches``; ``compile_model`` compiles it and loads the height fields. Positions follow conventions §5,
converted to MuJoCo axes by ``frames`` (conventions §10). Angles in the spec are radians.

- a free-floating chassis whose frame origin is the body origin O (conventions §2);
- two rockers hinged at D about body y; the differential is an equality coupling
  ``q_right = -q_left``, with both hinge axes along MuJoCo -y so that ``q_left = beta`` (§4: +beta
  raises LF) and ``q_right = -beta`` (§3: ``R_y(-beta)``);
- two passive bogies hinged at B_i about body y (``q = rho_i``, +rho raises the middle wheel);
- four steered corner wheels on hinges about MuJoCo -z (``q = psi``, +psi steers right) with
  position servos; fixed middle wheels;
- six wheel hinges about MuJoCo +y (``q_dot = theta_dot``, §8: positive rolls forward) driven by
  velocity servos with a torque limit; wheel mass, inertia and a reflected motor inertia (armature).

Physics: implicit-in-velocity integration (``implicitfast``) so the stiff velocity servos are stable at
a 3.9 ms step (1/256 s: whole steps per 8 Hz cycle); elliptic friction cones, whose contact forces are
read directly from the solver.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...core.geometry import RoverGeometry
from .config import PlantConfig
from .ground import SurfacePatch, add_ground

__all__ = ["WHEEL_KEYS", "STEERED", "ROVER_CONTYPE", "ROVER_CONAFFINITY", "build_spec", "compile_model"]

#: Name suffixes of the six wheels' bodies, joints, geoms and actuators, in trctl's wheel order.
WHEEL_KEYS = ("lf", "rf", "lm", "rm", "lr", "rr")
#: Steerable corner wheels, in the order of the steering actuators.
STEERED = (0, 1, 4, 5)
#: The rover's collision geoms touch the ground's (``ground.GROUND_CONTYPE``) and not each other.
ROVER_CONTYPE, ROVER_CONAFFINITY = 2, 1

_GREY, _LINK = [0.3, 0.3, 0.3, 1.0], [0.9, 0.9, 0.9, 1.0]


def _box_inertia(m: float, sx: float, sy: float, sz: float) -> list[float]:
    return [m * (sy * sy + sz * sz) / 12, m * (sx * sx + sz * sz) / 12, m * (sx * sx + sy * sy) / 12]


def _inertial(body: Any, mass: float, inertia: list[float], pos: Any = (0.0, 0.0, 0.0)) -> None:
    body.mass, body.inertia, body.ipos = mass, list(inertia), list(pos)
    body.explicitinertial = True


def _visual(body: Any, fromto: list[float], radius: float, rgba: list[float]) -> None:
    """A link drawn as a capsule that takes part in no collision."""
    import mujoco

    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=fromto, size=[radius, 0.0, 0.0], contype=0,
                  conaffinity=0, rgba=rgba)  # fmt: skip


def check_servo(geom: RoverGeometry, cfg: PlantConfig) -> float:
    """The drive servo gain ``cfg.drive_kv`` (N m s / rad), refusing a plant that would limit-cycle.

    Parameters: ``geom`` — the rover (wheel radius, rate cap); ``cfg`` — the plant. See
    ``PlantConfig.drive_kv``: a lifted wheel cycles between the torque limits unless ``kv dt / I < 2``.
    """
    Iw_axle = cfg.wheel_mass * geom.R_w * geom.R_w * 0.7  # thin-rimmed wheel
    kv = cfg.drive_kv(geom.theta_dot_max)
    if kv * cfg.timestep / (Iw_axle + cfg.wheel_armature) >= 2.0:
        raise ValueError(
            f"PlantConfig: drive servo kv {kv:.4g} N m s/rad with a {cfg.timestep} s step and "
            f"{Iw_axle + cfg.wheel_armature:.4g} kg m^2 of wheel inertia would limit-cycle at the torque "
            "limit (kv dt / I >= 2): raise wheel_armature or drive_rate_error, or shorten the timestep"
        )
    return kv


def build_spec(
    geom: RoverGeometry, cfg: PlantConfig | None = None, patches: list[SurfacePatch] | None = None
) -> tuple[Any, list[np.ndarray]]:
    """The ``mujoco.MjSpec`` of rover ``geom`` with parameters ``cfg`` on ground ``patches``.

    Parameters: ``geom`` — the rover (conventions §5; a reversed rover, §9, is built in its internal
    frame, which ``Plant`` places turned by pi and converts at its boundary); ``cfg`` — the
    plant (default ``PlantConfig()``); ``patches`` — the ground (default a flat plane of
    ``cfg.friction``). Returns the spec and the height-field data for ``compile_model``.
    """
    import mujoco

    cfg = (cfg or PlantConfig()).validate()
    k5 = cfg.size_scale**5  # link inertias (kg m^2) and steering damping scale as mass x length^2
    patches = patches if patches is not None else [SurfacePatch("plane", friction=cfg.friction)]
    g = geom
    c, s = math.cos, math.sin
    G = mujoco.mjtGeom
    Rw, hw = g.R_w, 0.5 * cfg.wheel_width
    n_links = 6 * cfg.wheel_mass + 4 * cfg.steer_mass + 2 * (cfg.rocker_mass + cfg.bogie_mass)
    m_chassis = cfg.mass - n_links
    sx, sy, sz = cfg.chassis_size
    zc = cfg.chassis_bottom + 0.5 * sz
    kv = check_servo(g, cfg)
    Iw_axle = cfg.wheel_mass * Rw * Rw * 0.7
    Iw_rad = cfg.wheel_mass * (3 * Rw * Rw + cfg.wheel_width**2) / 12
    y_piv = max(g.Y_om - 2.0 * hw, 0.5 * g.Y_om)  # rocker pivots outboard, inside the wheels (cosmetic)
    cyl_x = [math.pi / 2, 0.0, 0.0]  # a cylinder's axis (its z) along the wheel's hinge, MuJoCo y

    spec = mujoco.MjSpec()
    spec.modelname = f"trctl_{g.name}_{cfg.name}"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    opt = spec.option
    opt.timestep = cfg.timestep
    opt.gravity = [0.0, 0.0, -cfg.gravity]
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = cfg.impratio
    spec.memory = 32 << 20
    wb = spec.worldbody
    wb.add_light(pos=[0.0, 0.0, 8.0], dir=[0.0, 0.0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    hdata = add_ground(spec, patches, cfg)

    def rover_contact(el: Any) -> None:
        """The rover's side of a contact (``PlantConfig`` contact fields); the ground's geoms have the
        higher ``priority`` (``ground.GROUND_PRIORITY``), so a contact uses the ground's values."""
        el.contype, el.conaffinity, el.condim, el.priority = ROVER_CONTYPE, ROVER_CONAFFINITY, 3, 0
        el.friction = [cfg.friction, 0.005, 0.0001]
        el.solref = list(cfg.solref)
        el.solimp = [*cfg.solimp, 0.5, 2.0]

    def euler(el: Any, e: list[float]) -> None:
        el.alt.type = mujoco.mjtOrientation.mjORIENTATION_EULER
        el.alt.euler = e

    def wheel(parent: Any, i: int) -> None:
        n = WHEEL_KEYS[i]
        b = parent.add_body(name=f"wheel_{n}")
        _inertial(b, cfg.wheel_mass, [Iw_rad, Iw_axle, Iw_rad])
        j = b.add_joint(name=f"drive_{n}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0],
                        armature=cfg.wheel_armature, damping=0.0)  # fmt: skip
        # the motor's torque limit holds for the sum of the servo's proportional and integral parts
        j.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.actfrcrange = [-cfg.drive_torque_limit, cfg.drive_torque_limit]
        t = b.add_geom(name=f"tyre_{n}", type=G.mjGEOM_CYLINDER, size=[Rw, hw, 0.0], rgba=_GREY)
        euler(t, cyl_x)
        rover_contact(t)
        for k in range(cfg.grousers):
            # a thin box standing on the rim, across the tread: height grouser_height, pitch 2 pi / n
            a = 2.0 * math.pi * k / cfg.grousers
            r = Rw + 0.5 * cfg.grouser_height
            size = [0.5 * cfg.grouser_thickness, hw, 0.5 * cfg.grouser_height]
            gr = b.add_geom(name=f"grouser_{n}_{k}", type=G.mjGEOM_BOX, size=size,
                            pos=[r * math.sin(a), 0.0, r * math.cos(a)], rgba=_GREY)  # fmt: skip
            euler(gr, [0.0, a, 0.0])
            rover_contact(gr)
        b.add_site(name=f"hub_{n}", size=[0.02, 0.0, 0.0])
        # the volume in which the touch sensor sums this wheel's contact normal forces
        ts = b.add_site(name=f"touch_{n}", type=G.mjGEOM_CYLINDER, size=[Rw + 0.05, hw + 0.05, 0.0],
                        rgba=[0.0, 0.0, 0.0, 0.0])  # fmt: skip
        euler(ts, cyl_x)

    def corner(parent: Any, i: int, pos_mj: np.ndarray) -> None:
        n = WHEEL_KEYS[i]
        b = parent.add_body(name=f"corner_{n}", pos=list(pos_mj))
        if g.steerable[i]:
            _inertial(b, cfg.steer_mass, [0.05 * k5] * 3, (0.0, 0.0, Rw))
            b.add_joint(name=f"steer_{n}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, -1.0],
                        range=[-g.steer_limit, g.steer_limit], damping=20.0 * k5)  # fmt: skip
            _visual(b, [0.0, 0.0, 0.02, 0.0, 0.0, Rw + 0.1], 0.03, [0.8, 0.8, 0.8, 1.0])
        wheel(b, i)

    def side(left: bool) -> None:
        sg = 1.0 if left else -1.0  # MuJoCo +y is the rover's left (trctl y < 0)
        L = "l" if left else "r"
        iF, iM, iR = (0, 2, 4) if left else (1, 3, 5)
        D = np.array([g.X_od, sg * y_piv, -g.Z_od])
        # trctl link-frame vectors (conventions §5) in MuJoCo axes: z flips, y handled by sg
        DA = np.array([g.l_fd * c(g.kappa1), sg * (g.Y_of - y_piv), -g.l_fd * s(g.kappa1)])
        DB = np.array([-g.l_db * c(g.kappa2), 0.0, -g.l_db * s(g.kappa2)])
        BA3 = np.array([g.l_bm * c(g.kappa3), sg * (g.Y_om - y_piv), -g.l_bm * s(g.kappa3)])
        BA5 = np.array([-g.l_br * c(g.kappa4), sg * (g.Y_or - y_piv), -g.l_br * s(g.kappa4)])
        xz = np.array([1.0, 0.0, 1.0])
        rk = chassis.add_body(name=f"rocker_{L}", pos=list(D))
        _inertial(rk, cfg.rocker_mass, [0.8 * k5, 0.8 * k5, 0.1 * k5], 0.4 * DA)
        rk.add_joint(name=f"rocker_{L}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, -1.0, 0.0],
                     range=[-g.beta_limit, g.beta_limit], damping=cfg.suspension_damping,
                     frictionloss=cfg.suspension_frictionloss)  # fmt: skip
        _visual(rk, [0.0, 0.0, 0.0, *(DA * xz)], 0.04, _LINK)
        _visual(rk, [0.0, 0.0, 0.0, *DB], 0.04, _LINK)
        corner(rk, iF, DA)
        bg = rk.add_body(name=f"bogie_{L}", pos=list(DB))
        _inertial(bg, cfg.bogie_mass, [0.4 * k5, 0.4 * k5, 0.05 * k5])
        bg.add_joint(name=f"bogie_{L}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, -1.0, 0.0],
                     range=[-g.rho_limit, g.rho_limit], damping=cfg.suspension_damping,
                     frictionloss=cfg.suspension_frictionloss)  # fmt: skip
        _visual(bg, [*(BA3 * xz), *(BA5 * xz)], 0.035, _LINK)
        corner(bg, iM, BA3)
        corner(bg, iR, BA5)

    chassis = wb.add_body(name="chassis")
    chassis.add_freejoint(name="root")
    _inertial(chassis, m_chassis, _box_inertia(m_chassis, sx, sy, sz), (cfg.chassis_com_x, 0.0, zc))
    box = chassis.add_geom(name="chassis", type=G.mjGEOM_BOX, size=[0.5 * sx, 0.5 * sy, 0.5 * sz],
                           pos=[0.0, 0.0, zc], rgba=[0.85, 0.85, 0.8, 1.0])  # fmt: skip
    rover_contact(box)
    chassis.add_site(name="imu", pos=[0.0, 0.0, zc], size=[0.03, 0.0, 0.0])
    side(True)
    side(False)

    eq = spec.add_equality(name="differential", type=mujoco.mjtEq.mjEQ_JOINT, name1="rocker_r",
                           name2="rocker_l", solref=[2 * cfg.timestep, 1.0])  # fmt: skip
    eq.data[0:5] = [0.0, -1.0, 0.0, 0.0, 0.0]  # q_right = -q_left
    eq.solimp = [0.99, 0.999, 0.001, 0.5, 2.0]
    for n in WHEEL_KEYS:
        a = spec.add_actuator(name=f"drive_{n}", target=f"drive_{n}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_velocity(kv=kv)
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-cfg.drive_torque_limit, cfg.drive_torque_limit]
    for i in STEERED:
        if g.steerable[i]:
            n = WHEEL_KEYS[i]
            a = spec.add_actuator(name=f"steer_{n}", target=f"steer_{n}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.set_to_position(kp=cfg.steer_kp, kv=0.2 * cfg.steer_kp)
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.forcerange = [-cfg.steer_torque_limit, cfg.steer_torque_limit]
    ki = cfg.drive_ki(g.theta_dot_max)
    for n in WHEEL_KEYS:
        # the servo's integral part: activation act' = ctrl (the integrated rate command, a wheel angle
        # target), torque ki (act - q) = ki * integral of the rate error
        a = spec.add_actuator(name=f"drive_i_{n}", target=f"drive_{n}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.dyntype = mujoco.mjtDyn.mjDYN_INTEGRATOR
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.gainprm[0] = ki
        a.biasprm[0:3] = [0.0, -ki, 0.0]
    for n in WHEEL_KEYS:
        spec.add_sensor(name=f"touch_{n}", type=mujoco.mjtSensor.mjSENS_TOUCH,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"touch_{n}")  # fmt: skip
    return spec, hdata


def compile_model(spec: Any, hdata: list[np.ndarray]) -> Any:
    """Compile ``spec`` into a ``mujoco.MjModel`` and load its height fields ``hdata``.

    Parameters: ``spec`` — from ``build_spec``; ``hdata`` — its height-field data, in order.
    """
    model = spec.compile()
    for k, d in enumerate(hdata):
        a = model.hfield_adr[k]
        model.hfield_data[a : a + d.size] = d
    return model
