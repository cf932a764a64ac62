"""ROS 2 in and out: bags built here from known sensor logs, REP 103 axes, Twist steps, JointState out."""

from __future__ import annotations

import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from trctl.analysis.replay import SENSOR_COLUMNS, replay, synthetic_sensor_log
from trctl.cli import main
from trctl.control.controller import DriveStep
from trctl.core import frames
from trctl.core.geometry import RoverGeometry
from trctl.io.logs import read_table, write_table
from trctl.io.ros import RosMap, load_ros_map, read_bag, write_bag

pytest.importorskip("rosbags")

_CMD = [f"f_theta_dot_cmd_{w}" for w in ("lf", "rf", "lm", "rm", "lr", "rr")] + [
    f"steer_cmd_{w}" for w in ("lf", "rf", "lm", "rm", "lr", "rr")
]


def _log(geom: RoverGeometry, n: int = 200) -> dict[str, np.ndarray]:
    log = synthetic_sensor_log(geom, n=n)
    log["steer_lm"][:] = 0.0  # a rover has no middle steering joints to report
    log["steer_rm"][:] = 0.0
    return log


@pytest.mark.parametrize("rover", ["curiosity", "osr"])
@pytest.mark.parametrize("form", ["mcap", "sqlite3", "bare-mcap"])
def test_bag_replays_to_the_commands_of_the_same_log_as_csv(tmp_path: Path, rover: str, form: str):
    g = RoverGeometry.preset(rover)
    log = _log(g)
    csv = tmp_path / "log.csv"
    write_table(csv, log)
    bag = write_bag(log, tmp_path / "bag", storage="sqlite3" if form == "sqlite3" else "mcap")
    if form == "bare-mcap":
        f = tmp_path / "run.mcap"
        shutil.copy(next(bag.glob("*.mcap")), f)
        bag = f
    outs = []
    for src, name in ((csv, "a.parquet"), (bag, "b.parquet")):
        r = CliRunner().invoke(main, ["replay", str(src), "--rover", rover, "--out", str(tmp_path / name)])
        assert r.exit_code == 0, r.output
        outs.append(read_table(tmp_path / name).columns)
    a, b = outs
    assert len(a["time"]) == len(b["time"]) == 200
    assert a["f_trctl_active"].sum() > 50
    for k in _CMD + ["time", "step_id", "cmd_radius"]:
        np.testing.assert_allclose(b[k], a[k], rtol=0, atol=1e-12, err_msg=k)


def test_rep103_axes_imu_rates_attitude_and_twist_radius(tmp_path: Path):
    """Conventions §11 with numbers: ROS +y left, +z up; a left yaw rate is a negative trctl omega_z."""
    g = RoverGeometry.preset("curiosity")
    log = _log(g, n=16)
    for k, v in (
        ("omega_x", 0.1),
        ("omega_y", 0.2),
        ("omega_z", 0.3),
        ("roll", 0.05),
        ("pitch", 0.1),
        ("yaw", math.radians(30.0)),
    ):
        log[k] = np.full(16, v)
    bag = write_bag(log, tmp_path / "bag")
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as r:
        con = next(c for c in r.connections if c.topic == "/imu")
        msg = r.deserialize(next(r.messages(connections=[con]))[2], con.msgtype)
    av = msg.angular_velocity
    assert (av.x, av.y, av.z) == (0.1, -0.2, -0.3)  # y and z flip
    q = msg.orientation  # a trctl yaw of +30 deg (right) is a ROS yaw of -30 deg (left positive)
    ros_yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2))
    ros_pitch = math.asin(2 * (q.w * q.y - q.z * q.x))
    assert ros_yaw == pytest.approx(-math.radians(30.0), abs=1e-12)
    assert ros_pitch == pytest.approx(-0.1, abs=1e-12)  # ROS pitch > 0 is nose down
    cols, _ = read_bag(bag)
    for k in ("omega_x", "omega_y", "omega_z", "roll", "pitch", "yaw"):
        np.testing.assert_allclose(cols[k], log[k], atol=1e-15, rtol=0)
    # a Twist turning left (angular.z > 0) is a negative trctl radius: r = -v / w_z
    assert frames.twist_radius(0.5, 0.25) == -2.0
    L, dh = frames.twist_step(0.5, 0.25, 4.0)
    assert (L, dh) == (2.0, -1.0) and DriveStep(L, dh).command().radius == pytest.approx(-2.0)
    assert frames.twist_radius(0.0, 0.3) == 0.0 and math.isinf(frames.twist_radius(0.2, 0.0))


_STAMPED = "geometry_msgs/msg/TwistStamped"


def _hand_bag(
    tmp_path: Path, twists, js_hz: float = 50.0, t_end: float = 6.0, gap=None, cmd_type="twist"
) -> Path:
    """A bag the way a ROS rover records it: 50 Hz joint states and IMU, cmd_vel at 10 Hz."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    m = RosMap()
    names = [m.differential, *m.bogies, *m.steering.values(), *m.drives.values()]
    p = tmp_path / "hand"
    with Writer(p, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cj = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=ts)
        ci = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=ts)
        ct = w.add_connection(
            "/cmd_vel", _STAMPED if cmd_type == "stamped" else "geometry_msgs/msg/Twist", typestore=ts
        )
        msgs = []
        for k in range(int(t_end * js_hz) + 1):
            t = 1_000_000_000 + round(k * 1e9 / js_hz)
            if gap is not None and gap[0] <= (t - 1e9) / 1e9 < gap[1]:
                continue
            h = T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9), frame_id=""
            )
            pos = np.zeros(len(names))
            pos[0] = 0.001 * k  # differential ramps: the sample a cycle takes is visible
            js = T["sensor_msgs/msg/JointState"](
                header=h, name=names, position=pos, velocity=np.zeros(0), effort=np.full(len(names), 0.4)
            )
            msgs.append((t, cj, ts.serialize_cdr(js, "sensor_msgs/msg/JointState")))
            V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
            imu = T["sensor_msgs/msg/Imu"](
                header=h,
                orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.zeros(9),
                angular_velocity=V3(x=0.0, y=0.0, z=0.0),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=V3(x=0.0, y=0.0, z=9.8),
                linear_acceleration_covariance=np.zeros(9),
            )
            msgs.append((t, ci, ts.serialize_cdr(imu, "sensor_msgs/msg/Imu")))
        for t_s, v, wz in twists:
            tn = 1_000_000_000 + round(t_s * 1e9)
            tw = T["geometry_msgs/msg/Twist"](
                linear=T["geometry_msgs/msg/Vector3"](x=v, y=0.0, z=0.0),
                angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=wz),
            )
            if cmd_type == "stamped":
                stamp = T["builtin_interfaces/msg/Time"](sec=tn // 10**9, nanosec=tn % 10**9)
                tw = T[_STAMPED](header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""), twist=tw)
                msgs.append((tn + 7_000_000, ct, ts.serialize_cdr(tw, _STAMPED)))  # received 7 ms late
            else:
                msgs.append((tn, ct, ts.serialize_cdr(tw, "geometry_msgs/msg/Twist")))
        for t, c, raw in sorted(msgs, key=lambda x: x[0]):
            w.write(c, t, raw)
    return p


@pytest.mark.parametrize("cmd_type", ["twist", "stamped"])
def test_twist_stream_to_steps_and_8hz_alignment(tmp_path: Path, cmd_type: str):
    # 0-2 s: 0.1 m/s straight (repeated at 10 Hz: one step); 2-3 s: turn left in place at 0.5 rad/s;
    # 3-4 s: stopped; 4-6 s: an arc; the bag ends at 6 s
    tw = [(k / 10, 0.1, 0.0) for k in range(20)] + [(2.0 + k / 10, 0.0, 0.5) for k in range(10)]
    tw += [(3.0, 0.0, 0.0), (4.0, 0.2, -0.1)]
    cols, _ = read_bag(_hand_bag(tmp_path, tw, cmd_type=cmd_type))
    assert set(SENSOR_COLUMNS) <= set(cols)
    t = cols["time"] - 1.0
    assert t[0] == 0.0 and np.allclose(np.diff(t), 0.125) and t.size == 49
    sid, L, dh = cols["step_id"], cols["step_length"], cols["step_delta_heading"]
    at = {
        s: np.flatnonzero(np.isclose(t, s))[0] for s in (0.0, 1.875, 2.0, 2.875, 3.0, 3.875, 4.0, 5.875, 6.0)
    }
    assert (sid[at[0.0]], L[at[0.0]], dh[at[0.0]]) == (0, pytest.approx(0.2), 0.0)  # v T = 0.1 * 2 s
    assert sid[at[1.875]] == 0
    assert (sid[at[2.0]], L[at[2.0]], dh[at[2.0]]) == (1, 0.0, pytest.approx(-0.5))  # turn in place, left
    assert sid[at[2.875]] == 1 and sid[at[3.0]] == -1 and sid[at[3.875]] == -1
    # the last command runs to the end of the last cycle: 6.125 - 4 s
    assert (sid[at[4.0]], L[at[4.0]], dh[at[4.0]]) == (2, pytest.approx(0.425), pytest.approx(0.2125))
    # each 8 Hz cycle takes the latest 50 Hz sample at or before it: differential 0.001 per 20 ms sample
    np.testing.assert_allclose(cols["differential"], 0.001 * np.floor(t * 50 + 1e-9), atol=1e-12)
    assert np.allclose(cols["current_lf"], 0.4) and np.all(cols["steer_lm"] == 0.0)


def test_gap_in_the_joint_states_is_flagged_by_the_controller(tmp_path: Path):
    cols, _ = read_bag(_hand_bag(tmp_path, [(0.0, 0.1, 0.0)], gap=(2.0, 3.5)))
    t = cols["time"] - 1.0
    stale = (t >= 2.0 + 0.5) & (t < 3.5)  # older than max_age (0.5 s): NaN
    assert np.isnan(cols["differential"][stale]).all() and np.isfinite(cols["differential"][~stale]).all()
    res = replay(cols, RoverGeometry.preset("curiosity"))
    fault = res.columns["f_input_fault"]
    assert fault[stale].all() and not fault[t < 2.0].any()
    for k in _CMD:
        assert np.isfinite(res.columns[k]).all()


def test_ros_out_joint_states_and_telemetry_read_back_independently(tmp_path: Path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    g = RoverGeometry.preset("osr")
    csv = tmp_path / "log.csv"
    write_table(csv, _log(g))
    out = tmp_path / "x.mcap"
    r = CliRunner().invoke(main, ["replay", str(csv), "--rover", "osr", "--out", str(out), "--ros"])
    assert r.exit_code == 0, r.output
    tel = read_table(out).columns  # trctl's own reader still finds the telemetry
    assert out.stat().st_mode & 0o777 == (tmp_path / "log.csv").stat().st_mode & 0o777
    js, rows = [], []
    with out.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        enc = {c.topic: (c.message_encoding, summary.schemas[c.schema_id]) for c in summary.channels.values()}
        assert enc["/trctl/joint_commands"][0] == "cdr"
        assert enc["/trctl/joint_commands"][1].encoding == "ros2msg"
        assert enc["/trctl/joint_commands"][1].name == "sensor_msgs/msg/JointState"
        assert enc["telemetry"][0] == "cdr" and enc["telemetry"][1].encoding == "ros2msg"
        assert "float64 f_theta_dot_cmd_lf" in enc["telemetry"][1].data.decode()
        for _schema, _channel, message, decoded in reader.iter_decoded_messages(
            topics=["/trctl/joint_commands"]
        ):
            js.append((message.log_time, decoded))
    with out.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for *_, decoded in reader.iter_decoded_messages(topics=["telemetry"]):
            rows.append({"f_theta_dot_cmd_lf": decoded.f_theta_dot_cmd_lf})
    assert len(js) == len(rows) == len(tel["time"]) == 200
    names = js[0][1].name
    assert names[:4] == ["lf_steer_joint", "rf_steer_joint", "lr_steer_joint", "rr_steer_joint"]
    vel = np.array([d.velocity[4:] for _, d in js])
    pos = np.array([d.position[:4] for _, d in js])
    want_v = np.column_stack([tel[f"f_theta_dot_cmd_{w}"] for w in ("lf", "rf", "lm", "rm", "lr", "rr")])
    want_p = np.column_stack([tel[f"steer_cmd_{w}"] for w in ("lf", "rf", "lr", "rr")])
    np.testing.assert_array_equal(vel, want_v)
    np.testing.assert_array_equal(pos, want_p)
    assert [t for t, _ in js] == [round(x * 1e9) for x in tel["time"]]
    assert js[10][1].header.stamp.sec * 10**9 + js[10][1].header.stamp.nanosec == round(tel["time"][10] * 1e9)
    assert [row["f_theta_dot_cmd_lf"] for row in rows] == tel["f_theta_dot_cmd_lf"].tolist()
    # --ros needs an .mcap output
    r = CliRunner().invoke(main, ["replay", str(csv), "--out", str(tmp_path / "x.parquet"), "--ros"])
    assert r.exit_code == 1 and ".mcap" in r.output


def test_bag_verb_and_errors_are_one_line(tmp_path: Path, monkeypatch):
    g = RoverGeometry.preset("curiosity")
    src = tmp_path / "s.parquet"
    write_table(src, _log(g, 40))
    r = CliRunner().invoke(main, ["bag", str(src), "--out", str(tmp_path / "b"), "--storage", "sqlite3"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "b" / "metadata.yaml").exists()
    r = CliRunner().invoke(main, ["bag", str(src), "--out", str(tmp_path / "b")])
    assert r.exit_code == 1 and "never overwritten" in r.output
    bad = tmp_path / "map.toml"
    bad.write_text('[ros]\nimu = "/imu"\nsigns = { bogies = 2 }\n')
    with pytest.raises(ValueError, match="signs"):
        load_ros_map(bad)
    other = tmp_path / "other.toml"
    other.write_text('[ros]\nimu = "/sensors/imu"\njoint_states = "/js"\n')
    r = CliRunner().invoke(
        main, ["replay", str(tmp_path / "b"), "--out", str(tmp_path / "o.parquet"), "--ros-map", str(other)]
    )
    assert r.exit_code == 1 and "no /sensors/imu or /js topic" in r.output
    assert len(r.output.strip().splitlines()) == 1
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "metadata.yaml").write_text("rosbag2_bagfile_information: [")
    r = CliRunner().invoke(main, ["replay", str(tmp_path / "junk"), "--out", str(tmp_path / "o.parquet")])
    assert r.exit_code == 1 and "Traceback" not in r.output and not (tmp_path / "o.parquet").exists()
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    r = CliRunner().invoke(main, ["replay", str(tmp_path / "b"), "--out", str(tmp_path / "o.parquet")])
    assert r.exit_code == 1 and "pip install 'trctl[ros]'" in r.output


def test_foxglove_layout_panels_name_real_fields():
    from trctl.io.telemetry import FIELDS

    doc = json.loads((Path(__file__).resolve().parents[1] / "docs" / "foxglove-layout.json").read_text())
    cfg = doc["configById"]

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(doc["layout"])) == sorted(cfg)
    known = {f.name for f in FIELDS} | {"sim_x", "sim_y", "sim_z"}
    titles = " ".join(c["foxglovePanelTitle"] for c in cfg.values())
    for fig in ("Fig. 14", "Fig. 15", "Fig. 16", "Fig. 17", "Fig. 18"):
        assert fig in titles
    for c in cfg.values():
        for p in [*c.get("paths", []), *([c["xAxisPath"]] if "xAxisPath" in c else [])]:
            topic, _, fld = p["value"].partition(".")
            if topic == "telemetry":
                assert fld in known, p["value"]
            else:
                assert topic == RosMap().commands and fld.startswith("velocity["), p["value"]


def test_telemetry_mcap_schema_is_one_foxglove_reads(tmp_path: Path):
    """Foxglove decodes a ``cdr`` channel from its ``ros2msg`` schema (mcap-support's ros2msg parser):
    each field line is one ROS 2 type and a valid field name; trctl's telemetry uses float64, int64 and
    bool only, and a standard decoder (mcap_ros2) reads the messages back."""
    import re

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    g = RoverGeometry.preset("curiosity")
    out = tmp_path / "t.mcap"
    cols = replay(_log(g, 16), g).columns
    write_table(out, cols, topic="telemetry")
    with out.open("rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        (schema,) = r.get_summary().schemas.values()
        msgs = [m for *_, m in r.iter_decoded_messages(topics=["telemetry"])]
    assert schema.encoding == "ros2msg"
    fields = [ln.split("#")[0].split() for ln in schema.data.decode().splitlines()]
    fields = [f for f in fields if f]
    assert all(len(f) == 2 and f[0] in {"float64", "int64", "bool"} for f in fields)
    assert all(re.fullmatch(r"[a-z][a-z0-9_]*", f[1]) for f in fields)
    assert len(msgs) == 16 and msgs[3].f_theta_dot_cmd_lf == cols["f_theta_dot_cmd_lf"][3]


def test_step_topic_instead_of_twist(tmp_path: Path):
    """A step topic (Float64MultiArray [step_id, length, delta_heading], trctl signs) holds each step."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    src = write_bag(_log(RoverGeometry.preset("curiosity"), 24), tmp_path / "b", storage="sqlite3")
    cols0, _ = read_bag(src)
    p = tmp_path / "with_steps"
    arr = "std_msgs/msg/Float64MultiArray"
    from rosbags.highlevel import AnyReader

    with AnyReader([src]) as r, Writer(p, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {c.topic: w.add_connection(c.topic, c.msgtype, typestore=ts) for c in r.connections}
        cs = w.add_connection("/trctl/step", arr, typestore=ts)
        for c, t, raw in r.messages():
            w.write(conns[c.topic], t, raw)
        lay = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
        for t, d in (
            (0, [7.0, 1.5, 0.2]),
            (1_000_000_000, [-1.0, 0.0, 0.0]),
            (2_000_000_000, [8.0, 0.0, -0.5]),
        ):
            w.write(cs, t, ts.serialize_cdr(T[arr](layout=lay, data=np.array(d)), arr))
    m = tmp_path / "map.toml"
    m.write_text('[ros]\nstep = "/trctl/step"\n')
    cols, _ = read_bag(p, load_ros_map(m))
    t = cols["time"]
    assert (cols["step_id"][t < 1.0] == 7).all() and (cols["step_length"][t < 1.0] == 1.5).all()
    assert (cols["step_id"][(t >= 1.0) & (t < 2.0)] == -1).all()
    assert (cols["step_id"][t >= 2.0] == 8).all() and (cols["step_delta_heading"][t >= 2.0] == -0.5).all()
    np.testing.assert_array_equal(cols["differential"], cols0["differential"])


def test_a_urdf_joint_map_names_the_ros_joints(tmp_path: Path):
    m = tmp_path / "map.toml"
    m.write_text("""[joints]
differential = ["rk_l", "rk_r"]
bogies = ["bg_l", "bg_r"]
drives = { lf = "a", rf = "b", lm = "c", rm = "d", lr = "e", rr = "f" }
steering = { lf = "s1", rf = "s2" }
""")
    rm = load_ros_map(m)
    assert (rm.differential, rm.bogies, rm.steering["rf"], rm.drives["rr"]) == (
        "rk_l",
        ("bg_l", "bg_r"),
        "s2",
        "f",
    )
    assert rm.imu == "/imu" and set(rm.steering) == {"lf", "rf"}
    m.write_text(m.read_text() + '[ros]\nimu = "/x/imu"\n')
    rm = load_ros_map(m)
    assert rm.imu == "/x/imu" and rm.differential == "rk_l"
