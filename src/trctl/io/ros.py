"""ROS 2 in and out without a ROS installation (``rosbags``; conventions §11 for the axes).

**In** (``read_bag``, ``trctl replay BAG``): a rosbag2 folder (sqlite3 or mcap storage) or a ROS 2
MCAP file becomes a sensor log in ``trctl replay``'s schema, one row per 8 Hz cycle:

- ``sensor_msgs/msg/Imu`` (topic ``imu``): angular velocity -> ``omega_*`` (y and z flip), orientation
  -> ``roll``, ``pitch``, ``yaw`` (pitch and yaw flip; NaN when ``orientation_covariance[0] == -1``);
- ``sensor_msgs/msg/JointState`` (topic ``joint_states``, any number of publishers): the positions of
  the differential, bogie and steering joints -> ``differential``, ``bogie_l``/``bogie_r``,
  ``steer_*`` (middle wheels and unmapped corners 0), their velocities -> the measured rates, the drive
  joints' effort times ``current_scale`` -> ``current_*``. ``signs`` turn a joint's position into
  trctl's angle (conventions §4); ``trctl geometry to-urdf`` writes URDFs whose signs are all +1;
- the drive command: ``geometry_msgs/msg/Twist`` or ``TwistStamped`` (topic ``cmd_vel``; a Twist at
  its receive time, a TwistStamped at its stamp): a run of one constant (v, w) is one step,
  ``length = v T`` and ``delta_heading = -w T`` over the time T until the next different command
  (the last one: until the last cycle ends), ``v = 0`` a turn in place, (0, 0) no step; the
  controller's drive-step timeout follows from the step as for any other. Or a step topic (``step``),
  ``std_msgs/msg/Float64MultiArray`` with ``data = [step_id, length, delta_heading]`` in trctl's signs.

Cycles are ``t0 + k / rate_hz`` on the sensors' header stamps (the receive time where a stamp is 0),
from the first to the last sensor message; each cycle takes the latest message of each signal stamped
at or before it. A signal with no message in the last ``max_age`` seconds is NaN, which the controller
flags like any bad input; gaps and out-of-order stamps need no other handling.

**Out**: ``write_bag`` writes a sensor log as such a bag (tests; ``trctl bag``), and
``add_joint_commands`` adds to a telemetry MCAP the commanded wheel rates (``velocity`` of the drive
joints) and steering angles (``position`` of the steering joints) as ``sensor_msgs/msg/JointState``
(CDR, ``ros2msg`` schema), so ``ros2 bag play`` can publish them.

The joint names, topics and signs come from a ``[ros]`` table (``load_ros_map``); the defaults are the
topics ``/imu``, ``/joint_states``, ``/cmd_vel`` and the joint names of ``trctl geometry to-urdf``.

Size: about 600 lines for one job, ROS 2 in and out; reading and writing share the message layouts,
the joint map and the axis conversion (conventions §11), kept in one place.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..core import frames
from ..core.config import load_config
from ..core.optional import MissingExtra, require

__all__ = [
    "RosMap",
    "add_joint_commands",
    "default_ros_map",
    "is_ros_bag",
    "load_ros_map",
    "read_bag",
    "write_bag",
]

_WHEELS = ("lf", "rf", "lm", "rm", "lr", "rr")  # trctl wheel order (conventions §2)
_IMU, _JS, _TWIST, _STEP = (
    "sensor_msgs/msg/Imu",
    "sensor_msgs/msg/JointState",
    "geometry_msgs/msg/Twist",
    "std_msgs/msg/Float64MultiArray",
)
_TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
_SIGN_KEYS = ("differential", "bogies", "steering", "drives")


@dataclass(frozen=True)
class RosMap:
    """Topics, joint names and signs of a rover's ROS 2 interface (module docstring).

    ``differential``: the rocker joint whose position is beta (the left one); ``bogies``: (left, right);
    ``steering`` / ``drives``: wheel suffix (lf ... rr) -> joint name; ``signs``: +1 or -1 per group
    (``differential``, ``bogies``, ``steering``, ``drives``); ``current_scale``: amperes per unit of the
    drive joints' effort; ``rate_hz``: the control cycle; ``max_age``: seconds a sample stays valid;
    ``commands``: topic of the commanded JointState that ``add_joint_commands`` writes."""

    imu: str = "/imu"
    joint_states: str = "/joint_states"
    cmd_vel: str = "/cmd_vel"
    step: str = ""
    commands: str = "/trctl/joint_commands"
    differential: str = "left_rocker_joint"
    bogies: tuple[str, str] = ("left_bogie_joint", "right_bogie_joint")
    steering: dict[str, str] = field(
        default_factory=lambda: {w: f"{w}_steer_joint" for w in ("lf", "rf", "lr", "rr")}
    )
    drives: dict[str, str] = field(default_factory=lambda: {w: f"{w}_drive_joint" for w in _WHEELS})
    signs: dict[str, float] = field(default_factory=lambda: dict.fromkeys(_SIGN_KEYS, 1.0))
    current_scale: float = 1.0
    rate_hz: float = 8.0
    max_age: float = 0.5

    def to_dict(self) -> dict[str, Any]:
        """The ``[ros]`` table (TOML-ready)."""
        return {
            "imu": self.imu, "joint_states": self.joint_states, "cmd_vel": self.cmd_vel, "step": self.step,
            "commands": self.commands, "rate_hz": self.rate_hz, "max_age": self.max_age,
            "current_scale": self.current_scale,
            "joints": {"differential": self.differential, "bogies": list(self.bogies),
                       "steering": dict(self.steering), "drives": dict(self.drives)},
            "signs": dict(self.signs),
        }  # fmt: skip


def default_ros_map(joint_map: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The ``[ros]`` table of the default map, with the joint names of a ``[joints]`` table (the URDF
    joint map of ``trctl.io.urdf``) where one is given."""
    m = RosMap()
    if joint_map is not None:
        d = joint_map["differential"]
        m = replace(
            m,
            differential=d if isinstance(d, str) else d[0],
            bogies=(joint_map["bogies"][0], joint_map["bogies"][1]),
            steering=dict(joint_map.get("steering", {})),
            drives=dict(joint_map["drives"]),
        )
    return m.to_dict()


def load_ros_map(path: str | Path | None) -> RosMap:
    """The ``[ros]`` table of a TOML file (the defaults for ``None``); without ``[ros.joints]`` the joint
    names come from the file's ``[joints]`` table (a URDF joint map, ``trctl.io.urdf``) where it has
    one. ``ValueError`` naming the key."""
    if path is None:
        return RosMap()
    p = Path(path)
    data = load_config(p, "ROS map", syntax="toml")
    t = data.get("ros")
    urdf_joints = data.get("joints")
    if t is None and isinstance(urdf_joints, dict):
        t = {}  # a URDF joint map alone: its joint names, the default topics
    if not isinstance(t, dict):
        raise ValueError(f"{p}: missing [ros] table (topics imu, joint_states, cmd_vel; [ros.joints])")
    if "joints" not in t and isinstance(urdf_joints, dict):
        t = {**t, "joints": {k: urdf_joints[k] for k in ("differential", "bogies", "steering", "drives")
                             if k in urdf_joints}}  # fmt: skip
    try:
        return _ros_map(t)
    except (ValueError, TypeError) as e:
        raise ValueError(f"{p}: ros.{e}") from None


def _ros_map(t: Mapping[str, Any]) -> RosMap:
    base = RosMap()
    known = {"imu", "joint_states", "cmd_vel", "step", "commands", "rate_hz", "max_age", "current_scale",
             "joints", "signs"}  # fmt: skip
    unknown = sorted(set(t) - known)
    if unknown:
        raise ValueError(f"unknown key(s) {unknown}; known keys are {sorted(known)}")
    kw: dict[str, Any] = {}
    for k in ("imu", "joint_states", "cmd_vel", "step", "commands"):
        if k in t:
            if not isinstance(t[k], str):
                raise ValueError(f"{k}: a topic name, got {t[k]!r}")
            kw[k] = t[k]
    for k in ("rate_hz", "max_age", "current_scale"):
        if k in t:
            v = t[k]
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"{k}: must be a number > 0, got {v!r}")
            kw[k] = float(v)
    j = t.get("joints", {})
    if not isinstance(j, dict):
        raise ValueError("joints: a table (differential, bogies, steering, drives)")
    extra = sorted(set(j) - {"differential", "bogies", "steering", "drives"})
    if extra:
        raise ValueError(f"joints: unknown key(s) {extra}")
    if "differential" in j:
        d = j["differential"]
        d = d[0] if isinstance(d, list) and d else d
        if not isinstance(d, str):
            raise ValueError("joints.differential: a joint name")
        kw["differential"] = d
    if "bogies" in j:
        b = j["bogies"]
        if not isinstance(b, list) or len(b) != 2 or not all(isinstance(x, str) for x in b):
            raise ValueError("joints.bogies: [left, right] joint names")
        kw["bogies"] = (b[0], b[1])
    for k in ("steering", "drives"):
        if k in j:
            v = j[k]
            if (
                not isinstance(v, dict)
                or not set(v) <= set(_WHEELS)
                or not all(isinstance(x, str) for x in v.values())
            ):
                raise ValueError(f"joints.{k}: a table of wheels ({', '.join(_WHEELS)}) -> joint name")
            kw[k] = dict(v)
    s = t.get("signs", {})
    if not isinstance(s, dict) or not set(s) <= set(_SIGN_KEYS) or not all(x in (1, -1) for x in s.values()):
        raise ValueError(f"signs: a table of {', '.join(_SIGN_KEYS)} -> 1 or -1")
    kw["signs"] = {**base.signs, **{k: float(v) for k, v in s.items()}}
    return replace(base, **kw)


def _rosbags() -> tuple[Any, Any]:
    try:
        hl, tsys = require("rosbags.highlevel"), require("rosbags.typesys")
    except MissingExtra as e:
        raise ValueError(str(e)) from None
    return hl.AnyReader, tsys.get_typestore(tsys.Stores.ROS2_HUMBLE)


def is_ros_bag(path: str | Path) -> bool:
    """True for a rosbag2 folder (``metadata.yaml`` inside) or an MCAP file with a ``ros2msg`` schema."""
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").exists()
    if p.suffix.lower() != ".mcap" or not p.is_file():
        return False
    try:
        from mcap.reader import make_reader

        with p.open("rb") as f:
            summary = make_reader(f).get_summary()
        return summary is not None and any(s.encoding.startswith("ros2") for s in summary.schemas.values())
    except Exception:  # an unreadable MCAP is not a bag; the table reader reports it
        return False


# ---------------------------------------------------------------------------------------- reading
@dataclass
class _Series:
    """Stamps (ns) and values of one signal, in arrival order."""

    t: list[int] = field(default_factory=list)
    v: list[Any] = field(default_factory=list)

    def at(self, grid: np.ndarray, max_age_ns: int, width: int) -> np.ndarray:
        """The latest value stamped at or before each grid time, NaN when none or older than max_age."""
        out = np.full((grid.size, width), np.nan)
        if not self.t:
            return out
        t = np.asarray(self.t, dtype=np.int64)
        order = np.argsort(t, kind="stable")
        t = t[order]
        v = np.asarray(self.v, dtype=float).reshape(len(self.t), width)[order]
        i = np.searchsorted(t, grid, side="right") - 1
        ok = (i >= 0) & (grid - t[np.maximum(i, 0)] <= max_age_ns)
        out[ok] = v[i[ok]]
        return out


def _stamp_ns(msg: Any, log_ns: int) -> int:
    h = getattr(msg, "header", None)
    if h is None:
        return log_ns
    ns = int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec)
    return ns if ns > 0 else log_ns


def read_bag(path: str | Path, ros_map: RosMap | None = None) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """A sensor log (``trctl replay``'s columns, user frame) and metadata from a ROS 2 bag (module
    docstring). Raises ``ValueError`` with a one-line message for a missing extra, an unreadable bag,
    missing topics or no sensor messages."""
    m = ros_map or RosMap()
    AnyReader, typestore = _rosbags()
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{p}: no such bag")
    series: dict[str, _Series] = {}
    cmds: list[tuple[int, float, float]] = []
    steps: list[tuple[int, float, float, float]] = []
    cmd_topic = m.step or m.cmd_vel
    want = {m.imu, m.joint_states, cmd_topic}
    try:
        with AnyReader([p], default_typestore=typestore) as r:
            conns = [c for c in r.connections if c.topic in want]
            found = {c.topic: c.msgtype for c in conns}
            expect = {m.imu: _IMU, m.joint_states: _JS, cmd_topic: _STEP if m.step else _TWIST}
            for topic, ty in expect.items():
                ok = (ty, _TWIST_STAMPED) if ty == _TWIST else (ty,)
                if topic in found and found[topic] not in ok:
                    raise ValueError(f"topic {topic} carries {found[topic]}, expected {' or '.join(ok)}")
            if m.imu not in found and m.joint_states not in found:
                have = sorted({c.topic for c in r.connections})
                raise ValueError(f"no {m.imu} or {m.joint_states} topic (the bag has {have}; see --ros-map)")
            for c, log_ns, raw in r.messages(connections=conns):
                msg = r.deserialize(raw, c.msgtype)
                if c.topic == m.imu:
                    ts = _stamp_ns(msg, log_ns)
                    av = msg.angular_velocity
                    _push(series, "gyro", ts, frames.ros_vector_in(np.array([av.x, av.y, av.z])))
                    o = msg.orientation
                    if msg.orientation_covariance[0] == -1.0:
                        att = np.full(3, np.nan)
                    else:
                        att = np.array([a[0] for a in frames.ros_attitude_in(np.array([o.x, o.y, o.z, o.w]))])
                    _push(series, "attitude", ts, att)
                elif c.topic == m.joint_states:
                    ts = _stamp_ns(msg, log_ns)
                    pos, vel, eff = msg.position, msg.velocity, msg.effort
                    for k, name in enumerate(msg.name):
                        if k < len(pos):
                            _push(series, f"pos:{name}", ts, [pos[k]])
                        if k < len(vel):
                            _push(series, f"vel:{name}", ts, [vel[k]])
                        if k < len(eff):
                            _push(series, f"eff:{name}", ts, [eff[k]])
                elif m.step:
                    d = list(msg.data)
                    if len(d) != 3:
                        raise ValueError(f"{m.step}: expected data [step_id, length, delta_heading], got {d}")
                    steps.append((log_ns, float(d[0]), float(d[1]), float(d[2])))
                else:
                    tw = msg.twist if c.msgtype == _TWIST_STAMPED else msg
                    t_cmd = _stamp_ns(msg, log_ns)  # TwistStamped: its stamp; Twist: receive time
                    cmds.append((t_cmd, float(tw.linear.x), float(tw.angular.z)))
    except ValueError as e:
        raise ValueError(f"{p}: {e}") from None
    except Exception as e:  # rosbags raises its own errors for corrupt or unsupported bags
        raise ValueError(f"{p}: not a readable ROS 2 bag ({type(e).__name__}: {_one_line(e)})") from None
    sensor_t = [
        t for k in ("gyro", *(s for s in series if s.startswith("pos:"))) if k in series for t in series[k].t
    ]
    if not sensor_t:
        raise ValueError(f"{p}: no IMU or joint-state messages on {m.imu} / {m.joint_states}")
    period = round(1e9 / m.rate_hz)
    t0, t1 = min(sensor_t), max(sensor_t)
    grid = t0 + period * np.arange((t1 - t0) // period + 1, dtype=np.int64)
    age = round(m.max_age * 1e9)
    n = grid.size
    cols: dict[str, np.ndarray] = {"time": grid / 1e9}

    def get(key: str, width: int = 1) -> np.ndarray:
        s = series.get(key, _Series())
        a = s.at(grid, age, width)
        return a[:, 0] if width == 1 else a

    gyro, att = get("gyro", 3), get("attitude", 3)
    cols["omega_x"], cols["omega_y"], cols["omega_z"] = gyro[:, 0], gyro[:, 1], gyro[:, 2]
    cols["roll"], cols["pitch"], cols["yaw"] = att[:, 0], att[:, 1], att[:, 2]
    sg = m.signs
    cols["differential"] = sg["differential"] * get(f"pos:{m.differential}")
    cols["bogie_l"] = sg["bogies"] * get(f"pos:{m.bogies[0]}")
    cols["bogie_r"] = sg["bogies"] * get(f"pos:{m.bogies[1]}")
    for w in _WHEELS:
        j = m.steering.get(w)
        cols[f"steer_{w}"] = sg["steering"] * get(f"pos:{j}") if j else np.zeros(n)
    for w in _WHEELS:
        j = m.drives.get(w)
        cols[f"current_{w}"] = m.current_scale * get(f"eff:{j}") if j else np.full(n, np.nan)
    if steps:
        sid, length, dh = _held(steps, grid)
    else:
        sid, length, dh = _twist_steps(cmds, grid, period)
    cols["step_id"], cols["step_length"], cols["step_delta_heading"] = sid, length, dh
    for key, name in (("differential_rate", m.differential), ("bogie_l_rate", m.bogies[0]),
                      ("bogie_r_rate", m.bogies[1])):  # fmt: skip
        if f"vel:{name}" in series:
            s = sg["differential"] if key == "differential_rate" else sg["bogies"]
            cols[key] = s * get(f"vel:{name}")
    meta = {"source": str(p), "ros_imu": m.imu, "ros_joint_states": m.joint_states, "ros_command": cmd_topic}
    return cols, meta


def _push(series: dict[str, _Series], key: str, t: int, v: Any) -> None:
    s = series.setdefault(key, _Series())
    s.t.append(t)
    s.v.append(v)


def _held(steps: Sequence[tuple[int, float, float, float]], grid: np.ndarray) -> tuple[np.ndarray, ...]:
    """Step topic: each message holds until the next one (by receive time)."""
    st = sorted(steps, key=lambda s: s[0])
    t = np.array([s[0] for s in st], dtype=np.int64)
    i = np.searchsorted(t, grid, side="right") - 1
    sid = np.full(grid.size, -1, dtype=np.int64)
    length = np.zeros(grid.size)
    dh = np.zeros(grid.size)
    ok = i >= 0
    vals = np.array([s[1:] for s in st])
    sid[ok] = np.where(np.isfinite(vals[i[ok], 0]), vals[i[ok], 0], -1).astype(np.int64)
    length[ok], dh[ok] = vals[i[ok], 1], vals[i[ok], 2]
    return sid, length, dh


def _twist_steps(
    cmds: Sequence[tuple[int, float, float]], grid: np.ndarray, period: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Twist stream -> steps (module docstring; conventions §11)."""
    n = grid.size
    sid = np.full(n, -1, dtype=np.int64)
    length = np.zeros(n)
    dh = np.zeros(n)
    runs: list[tuple[int, float, float]] = []
    for t, v, w in sorted(cmds, key=lambda c: c[0]):
        if not runs or (v, w) != runs[-1][1:]:
            runs.append((t, v, w))
    end = int(grid[-1]) + period if n else 0
    k = 0
    for j, (t, v, w) in enumerate(runs):
        t_next = runs[j + 1][0] if j + 1 < len(runs) else max(end, t)
        if v == 0.0 and w == 0.0:
            continue
        if not (math.isfinite(v) and math.isfinite(w)):
            L, d = math.nan, math.nan  # the controller rejects it, flagged
        else:
            L, d = frames.twist_step(v, w, (t_next - t) / 1e9)
        sel = (grid >= t) & (grid < t_next)
        sid[sel], length[sel], dh[sel] = k, L, d
        k += 1
    return sid, length, dh


def _one_line(e: BaseException) -> str:
    s = str(e).strip().splitlines()
    return s[0] if s else type(e).__name__


# ---------------------------------------------------------------------------------------- writing
def _writer() -> tuple[Any, Any, Any]:
    try:
        rb, tsys = require("rosbags.rosbag2"), require("rosbags.typesys")
    except MissingExtra as e:
        raise ValueError(str(e)) from None
    return rb.Writer, rb.StoragePlugin, tsys.get_typestore(tsys.Stores.ROS2_HUMBLE)


def _time(ts: Any, ns: int) -> Any:
    return ts.types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def write_bag(
    columns: Mapping[str, np.ndarray],
    path: str | Path,
    ros_map: RosMap | None = None,
    *,
    storage: str = "mcap",
) -> Path:
    """Write a sensor log (``trctl replay``'s columns) as a rosbag2 folder (``storage``: ``mcap`` or
    ``sqlite3``): one Imu and one JointState message per row, stamped with its ``time``, and the steps as
    a Twist stream (each run of rows with one step: v = L / T, w = -delta_heading / T over its duration
    T; rows without a step: a zero Twist). The folder must not exist. Returns its path."""
    Writer, StoragePlugin, ts = _writer()
    m = ros_map or RosMap()
    p = Path(path)
    if p.exists():
        raise ValueError(f"{p}: exists; a bag is never overwritten")
    if storage not in ("mcap", "sqlite3"):
        raise ValueError(f"storage: 'mcap' or 'sqlite3', got {storage!r}")
    c = {k: np.asarray(v) for k, v in columns.items()}
    t = np.asarray(c["time"], dtype=float)
    n = t.size
    if n == 0:
        raise ValueError("sensor log has no rows")
    ns = np.round(t * 1e9).astype(np.int64)
    T = ts.types
    Imu, JS, Twist = T[_IMU], T[_JS], T[_TWIST]
    V3, Q, H = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"], T["std_msgs/msg/Header"]
    gyro = frames.ros_vector_out(np.column_stack([c["omega_x"], c["omega_y"], c["omega_z"]]))
    quat = frames.ros_attitude_out(c["roll"], c["pitch"], c["yaw"])
    sg = m.signs
    names = [m.differential, m.bogies[0], m.bogies[1]]
    pos = [sg["differential"] * c["differential"], sg["bogies"] * c["bogie_l"], sg["bogies"] * c["bogie_r"]]
    rates = [c.get("differential_rate"), c.get("bogie_l_rate"), c.get("bogie_r_rate")]
    vel = [
        np.full(n, np.nan) if r is None else r * s
        for r, s in zip(rates, (sg["differential"], sg["bogies"], sg["bogies"]), strict=True)
    ]
    eff = [np.zeros(n)] * 3
    for w in _WHEELS:
        if w in m.steering:
            names.append(m.steering[w])
            pos.append(sg["steering"] * c[f"steer_{w}"])
            vel.append(np.full(n, np.nan))
            eff.append(np.zeros(n))
    for w in _WHEELS:
        if w in m.drives:
            names.append(m.drives[w])
            pos.append(np.zeros(n))
            vel.append(np.full(n, np.nan))
            eff.append(np.asarray(c[f"current_{w}"], dtype=float) / m.current_scale)
    P, Vl, E = np.column_stack(pos), np.column_stack(vel), np.column_stack(eff)
    twists = _steps_to_twists(c, ns)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    cov = np.zeros(9)
    try:
        with Writer(p, version=9, storage_plugin=plugin) as wr:
            ci = wr.add_connection(m.imu, _IMU, typestore=ts)
            cj = wr.add_connection(m.joint_states, _JS, typestore=ts)
            ct = wr.add_connection(m.cmd_vel, _TWIST, typestore=ts)
            tw = iter(twists)
            nxt = next(tw, None)
            for i in range(n):
                while nxt is not None and nxt[0] <= ns[i]:
                    wr.write(ct, int(nxt[0]), ts.serialize_cdr(Twist(linear=V3(x=nxt[1], y=0.0, z=0.0),
                             angular=V3(x=0.0, y=0.0, z=nxt[2])), _TWIST))  # fmt: skip
                    nxt = next(tw, None)
                h = H(stamp=_time(ts, int(ns[i])), frame_id="base_link")
                q, om = quat[i], gyro[i]
                imu = Imu(header=h, orientation=Q(x=q[0], y=q[1], z=q[2], w=q[3]),
                          orientation_covariance=cov, angular_velocity=V3(x=om[0], y=om[1], z=om[2]),
                          angular_velocity_covariance=cov, linear_acceleration=V3(x=0.0, y=0.0, z=0.0),
                          linear_acceleration_covariance=np.full(9, 0.0))  # fmt: skip
                wr.write(ci, int(ns[i]), ts.serialize_cdr(imu, _IMU))
                js = JS(header=H(stamp=_time(ts, int(ns[i])), frame_id=""), name=names, position=P[i].copy(),
                        velocity=Vl[i].copy(), effort=E[i].copy())  # fmt: skip
                wr.write(cj, int(ns[i]), ts.serialize_cdr(js, _JS))
            while nxt is not None:
                wr.write(ct, int(nxt[0]), ts.serialize_cdr(Twist(linear=V3(x=nxt[1], y=0.0, z=0.0),
                         angular=V3(x=0.0, y=0.0, z=nxt[2])), _TWIST))  # fmt: skip
                nxt = next(tw, None)
    except Exception as e:
        raise ValueError(f"{p}: cannot write the bag ({type(e).__name__}: {_one_line(e)})") from None
    return p


def _steps_to_twists(c: Mapping[str, np.ndarray], ns: np.ndarray) -> list[tuple[int, float, float]]:
    """(log time ns, v, w) of the Twist stream of a sensor log's steps; a zero Twist ends the last step."""
    sid = np.asarray(c["step_id"], dtype=float)
    L = np.asarray(c["step_length"], dtype=float)
    dh = np.asarray(c["step_delta_heading"], dtype=float)
    n = ns.size
    period = int(np.median(np.diff(ns))) if n > 1 else 125_000_000
    on = np.isfinite(sid) & (sid >= 0)
    key = np.column_stack([np.where(on, sid, -1.0), np.where(on, L, 0.0), np.where(on, dh, 0.0)])
    starts = [0] + [i for i in range(1, n) if not np.array_equal(key[i], key[i - 1], equal_nan=True)]
    out: list[tuple[int, float, float]] = []
    for j, a in enumerate(starts):
        t_end = int(ns[starts[j + 1]]) if j + 1 < len(starts) else int(ns[-1]) + period
        if not on[a]:
            out.append((int(ns[a]), 0.0, 0.0))
            continue
        v, w = frames.step_twist(float(L[a]), float(dh[a]), (t_end - int(ns[a])) / 1e9)
        out.append((int(ns[a]), v, w))
    if out and (out[-1][1], out[-1][2]) != (0.0, 0.0):
        out.append((int(ns[-1]) + period, 0.0, 0.0))
    return out


def add_joint_commands(
    mcap_path: str | Path, telemetry: Mapping[str, np.ndarray], ros_map: RosMap | None = None
) -> int:
    """Add the commanded wheel rates (``velocity`` of the drive joints, rad/s, ``f_theta_dot_cmd_*``)
    and steering angles (``position`` of the steering joints, rad, ``steer_cmd_*``) of a telemetry table
    to the MCAP file at ``mcap_path`` as ``sensor_msgs/msg/JointState`` on ``ros_map.commands`` (CDR
    with a ``ros2msg`` schema, stamped with the telemetry's ``time``); the file is rewritten atomically
    with everything it held. Joint positions follow ``ros_map.signs``. Returns the number of messages."""
    from mcap.reader import make_reader
    from mcap.writer import Writer as McapWriter

    _, _, ts = _writer()
    m = ros_map or RosMap()
    p = Path(mcap_path)
    c = {k: np.asarray(v) for k, v in telemetry.items()}
    n = len(c["time"])
    t = np.asarray(c["time"], dtype=float)
    ok_t = np.isfinite(t) & (t >= 0)
    ns = np.where(ok_t, np.round(np.where(ok_t, t, 0.0) * 1e9), 0).astype(np.int64)
    ns = np.maximum.accumulate(ns)  # log times never go back (a bad time repeats the last good one)
    JS, H = ts.types[_JS], ts.types["std_msgs/msg/Header"]
    names: list[str] = []
    pos: list[np.ndarray] = []
    vel: list[np.ndarray] = []
    for w in _WHEELS:
        if w in m.steering:
            names.append(m.steering[w])
            pos.append(m.signs["steering"] * np.asarray(c[f"steer_cmd_{w}"], dtype=float))
            vel.append(np.full(n, np.nan))
    for w in _WHEELS:
        if w in m.drives:
            names.append(m.drives[w])
            pos.append(np.full(n, np.nan))
            vel.append(m.signs["drives"] * np.asarray(c[f"f_theta_dot_cmd_{w}"], dtype=float))
    P, V = np.column_stack(pos), np.column_stack(vel)
    msgdef = ts.generate_msgdef(_JS, ros_version=2)[0]
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as out, p.open("rb") as src:
            reader = make_reader(src)
            header = reader.get_header()
            mw = McapWriter(out)
            mw.start(profile=header.profile or "ros2", library=header.library)
            schema_ids: dict[int, int] = {}
            chan_ids: dict[int, int] = {}
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if channel.id not in chan_ids:
                    if schema is not None and schema.id not in schema_ids:
                        schema_ids[schema.id] = mw.register_schema(schema.name, schema.encoding, schema.data)
                    chan_ids[channel.id] = mw.register_channel(
                        channel.topic, channel.message_encoding,
                        schema_ids[schema.id] if schema is not None else 0, dict(channel.metadata),
                    )  # fmt: skip
                mw.add_message(chan_ids[channel.id], message.log_time, message.data, message.publish_time,
                              message.sequence)  # fmt: skip
            for md in reader.iter_metadata():
                mw.add_metadata(md.name, dict(md.metadata))
            sid = mw.register_schema(_JS, "ros2msg", msgdef.encode())
            cid = mw.register_channel(m.commands, "cdr", sid, {})
            for i in range(n):
                h = H(stamp=_time(ts, int(ns[i])), frame_id="")
                msg = JS(header=h, name=names, position=P[i].copy(), velocity=V[i].copy(), effort=np.zeros(0))
                mw.add_message(cid, int(ns[i]), bytes(ts.serialize_cdr(msg, _JS)), int(ns[i]), i)
            mw.finish()
        os.chmod(tmp, p.stat().st_mode & 0o777)  # mkstemp makes it 0600; keep the telemetry's mode
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return n
