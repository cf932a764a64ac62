"""trctl geometry new/show/from-urdf/to-urdf: measured points, drawings and URDF both ways."""
# ruff: noqa: E501  (the embedded URDF is written one element a line)

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from trctl.cli import main
from trctl.core.geometry import PRESETS, RoverGeometry
from trctl.core.linkage import MeasuredPoints, geometry_from_measured, linkage_points
from trctl.io.urdf import geometry_from_urdf, load_joint_map, urdf_joint_map, write_urdf

pytest.importorskip("yourdfpy")

_FLOATS = (
    "l_fd",
    "kappa1",
    "l_db",
    "kappa2",
    "l_bm",
    "kappa3",
    "l_br",
    "kappa4",
    "R_w",
    "Y_of",
    "Y_om",
    "Y_or",
    "X_od",
    "Z_od",
    "theta_dot_max",
    "steer_limit",
    "beta_limit",
    "rho_limit",
    "rate_limit",
)


def _max_diff(a: RoverGeometry, b: RoverGeometry) -> float:
    return max(abs(getattr(a, k) - getattr(b, k)) for k in _FLOATS)


def _points_toml(axes: str = "trctl", dz: float = 0.0) -> str:
    # Curiosity's published points (shared notes), moved to an origin 1 m behind and 0.5 m above O;
    # "ros" writes them in REP 103 axes (y left, z up)
    s = np.array([1.0, 1.0, 1.0]) if axes == "trctl" else np.array([1.0, -1.0, -1.0])
    off = np.array([1.0, 0.0, 0.5])

    def p(x: float, y: float, z: float) -> str:
        v = (np.array([x, y, z]) + off) * s
        return "[" + ", ".join(repr(float(c)) for c in v) + "]"

    return f"""axes = "{axes}"
wheel_radius = 0.25
theta_dot_max = 0.16
name = "curiosity"
[points]
differential = {p(0.303, 0.0, -0.8764)}
bogie = {p(-0.451, 0.0, -0.6443)}
front_wheel = {p(1.184, -1.063, -0.25 + dz)}
middle_wheel = {p(0.0, -1.194, -0.25)}
rear_wheel = {p(-1.074, -1.063, -0.25)}
"""


@pytest.mark.parametrize("axes", ["trctl", "ros"])
def test_new_from_points_gives_the_preset_with_comments(tmp_path: Path, axes: str):
    pts = tmp_path / "points.toml"
    pts.write_text(_points_toml(axes))
    out = tmp_path / "geom.toml"
    r = CliRunner().invoke(main, ["geometry", "new", "--from-points", str(pts), "--out", str(out)])
    assert r.exit_code == 0, r.output
    g = RoverGeometry.load(out)
    assert _max_diff(g, PRESETS["curiosity"]) < 1e-12 and g.reversed is False
    text = out.read_text()
    assert "  # 1081.0 mm; rocker pivot D to front wheel centre A1" in text
    assert "x_fm = 1184.0 mm" in text and "kappa1" in text and "deg;" in text
    # never overwritten without --force
    r = CliRunner().invoke(main, ["geometry", "new", "--from-points", str(pts), "--out", str(out)])
    assert r.exit_code == 1 and "exists" in r.output


def test_points_heights_within_tolerance_are_levelled_beyond_it_refused(tmp_path: Path):
    pts = tmp_path / "p.toml"
    pts.write_text(_points_toml(dz=0.002))
    r = CliRunner().invoke(main, ["geometry", "new", "--from-points", str(pts)])
    assert r.exit_code == 0 and "set to their mean" in r.output
    pts.write_text(_points_toml(dz=0.05))
    r = CliRunner().invoke(main, ["geometry", "new", "--from-points", str(pts)])
    assert r.exit_code == 1 and "heights differ by 50.0 mm" in r.output
    assert len(r.output.strip().splitlines()) == 1
    pts.write_text(_points_toml().replace("bogie =", "bogy ="))
    r = CliRunner().invoke(main, ["geometry", "new", "--from-points", str(pts)])
    assert r.exit_code == 1 and "bogy" in r.output and "Traceback" not in r.output


def test_measured_points_of_every_preset_rebuild_it():
    for g in PRESETS.values():
        lp = linkage_points(g)
        w = lp.wheels
        mp = MeasuredPoints(
            (lp.differential[0], 0.0, lp.differential[1]),
            (lp.bogie[0], 0.0, lp.bogie[1]),
            tuple(w[0]),
            tuple(w[2]),
            tuple(w[4]),
            g.R_w,
        )
        g2, _ = geometry_from_measured(
            mp, theta_dot_max=g.theta_dot_max, rate_limit=g.rate_limit, name=g.name
        )
        assert _max_diff(g, g2) < 1e-12 and g2.reversed == g.reversed
        # the OSR's bogie is at its front: the linkage points say so in the user's frame
        if g.reversed:
            assert lp.bogie[0] > lp.differential[0] and lp.bogie_wheels == (0, 2)


def test_show_prints_mm_and_degrees_and_draws(tmp_path: Path):
    png = tmp_path / "osr.png"
    r = CliRunner().invoke(main, ["geometry", "show", "osr", "--plot", str(png)])
    assert r.exit_code == 0, r.output
    assert "365.8 mm" in r.output and "30.72 deg" in r.output and "reversed" in r.output
    assert "wheel LF        (271.1, -177.0, -75.0) mm" in r.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    r = CliRunner().invoke(main, ["geometry", "show", str(tmp_path / "nope.toml")])
    assert r.exit_code == 1 and "no such geometry file" in r.output


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_urdf_round_trip_of_every_preset(tmp_path: Path, name: str):
    g = PRESETS[name]
    p = write_urdf(g, tmp_path / f"{name}.urdf", mass=20.0)
    g2, _ = geometry_from_urdf(p, urdf_joint_map(g))
    assert _max_diff(g, g2) < 1e-9
    assert (g2.reversed, g2.steerable, g2.name) == (g.reversed, g.steerable, g.name)


def test_cli_to_urdf_and_back(tmp_path: Path):
    u = tmp_path / "osr.urdf"
    r = CliRunner().invoke(main, ["geometry", "to-urdf", "osr", "--out", str(u)])
    assert r.exit_code == 0, r.output
    m = tmp_path / "osr.map.toml"
    assert "[ros]" in m.read_text() and load_joint_map(m)["bogies"] == [
        "left_bogie_joint",
        "right_bogie_joint",
    ]
    out = tmp_path / "osr.toml"
    r = CliRunner().invoke(main, ["geometry", "from-urdf", str(u), "--joints", str(m), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert _max_diff(RoverGeometry.load(out), PRESETS["osr"]) < 1e-9


_HAND_URDF = """<?xml version="1.0"?>
<robot name="handmade">
  <link name="chassis"/>
  <link name="body"/>
  <link name="diff_bar"/>
  <link name="rocker_L"/><link name="rocker_R"/>
  <link name="bogie_L"/><link name="bogie_R"/>
  <link name="hub_fl"/><link name="hub_fr"/>
  <link name="corner_fl"/><link name="corner_fr"/>
  {wheel_links}
  <!-- body frame 0.5 m above O and 0.2 m ahead of it, REP 103 axes -->
  <joint name="mount" type="fixed"><parent link="chassis"/><child link="body"/>
    <origin xyz="0.2 0 0.5" rpy="0 0 0"/></joint>
  <joint name="diff_bar_joint" type="revolute"><parent link="body"/><child link="diff_bar"/>
    <origin xyz="-0.3 0 0.1"/><axis xyz="0 0 1"/><limit lower="-0.3" upper="0.3" effort="1" velocity="1"/></joint>
  <!-- the left rocker's frame is turned by pi about z: its children are written in that frame -->
  <joint name="rocker_left" type="revolute"><parent link="body"/><child link="rocker_L"/>
    <origin xyz="{dx} 0.8 {dz}" rpy="0 0 3.141592653589793"/><axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="0.6" effort="10" velocity="3"/></joint>
  <joint name="rocker_right" type="revolute"><parent link="body"/><child link="rocker_R"/>
    <origin xyz="{dx} -0.8 {dz}"/><axis xyz="0 1 0"/><limit lower="-0.6" upper="0.6" effort="10" velocity="3"/></joint>
  <joint name="bogie_left" type="revolute"><parent link="rocker_L"/><child link="bogie_L"/>
    <origin xyz="{bxl} {byl} {bzl}"/><axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="3"/></joint>
  <joint name="bogie_right" type="revolute"><parent link="rocker_R"/><child link="bogie_R"/>
    <origin xyz="{bxr} 0 {bzr}"/><axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="3"/></joint>
  <!-- front wheels: a fixed hub, then the steering joint, then the drive -->
  <joint name="hub_fl_fix" type="fixed"><parent link="rocker_L"/><child link="hub_fl"/>
    <origin xyz="{hxl} {hyl} {hzl}"/></joint>
  <joint name="steer_fl" type="revolute"><parent link="hub_fl"/><child link="corner_fl"/>
    <origin xyz="0 0 -0.1"/><axis xyz="0 0 1"/><limit lower="-1.2" upper="1.0" effort="1" velocity="1"/></joint>
  <joint name="drive_fl" type="continuous"><parent link="corner_fl"/><child link="wheel_fl"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit effort="5" velocity="0.2"/></joint>
  <joint name="hub_fr_fix" type="fixed"><parent link="rocker_R"/><child link="hub_fr"/>
    <origin xyz="{hxr} {hyr} {hzr}"/></joint>
  <joint name="steer_fr" type="revolute"><parent link="hub_fr"/><child link="corner_fr"/>
    <origin xyz="0 0 -0.1"/><axis xyz="0 0 1"/><limit lower="-1.0" upper="1.2" effort="1" velocity="1"/></joint>
  <joint name="drive_fr" type="continuous"><parent link="corner_fr"/><child link="wheel_fr"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit effort="5" velocity="0.2"/></joint>
  {bogie_wheels}
</robot>
"""


def test_hand_written_urdf_with_another_joint_layout(tmp_path: Path):
    """Chassis frame off O, a link frame turned by pi, hubs, steering only at the front, a differential
    bar the map ignores: the geometry is that of the points the joints sit at."""
    D, B = np.array([0.303, -0.8764]), np.array([-0.451, -0.6443])  # (x, z) trctl, O frame
    A = {"f": (1.184, 1.063), "m": (0.0, 1.194), "r": (-1.074, 1.063)}  # (x, |y|)
    R = 0.25
    body = np.array([0.2, 0.0, 0.5])  # body origin in REP 103 chassis coordinates (O at ground)

    def ros(x: float, y: float, z_trctl: float) -> np.ndarray:  # O-frame trctl point -> body frame REP 103
        return np.array([x, y, -z_trctl]) - body

    Dl, Dr = ros(D[0], 0.8, D[1]), ros(D[0], -0.8, D[1])
    Bl, Br = ros(B[0], 0.8, B[1]), ros(B[0], -0.8, B[1])
    rot = np.array([-1.0, -1.0, 1.0])  # the left rocker's frame is turned by pi about z
    bl = (Bl - Dl) * rot
    hl = (ros(A["f"][0], A["f"][1], -R) + np.array([0, 0, 0.1]) - Dl) * rot
    hr = ros(A["f"][0], -A["f"][1], -R) + np.array([0, 0, 0.1]) - Dr
    wheel_links = "".join(
        f'<link name="wheel_{w}"><collision><geometry><cylinder radius="{R}" length="0.4"/></geometry>'
        f"</collision></link>"
        for w in ("fl", "fr", "ml", "mr", "rl", "rr")
    )
    bw = []
    for w, k, side, Bp in (("ml", "m", 1, Bl), ("rl", "r", 1, Bl), ("mr", "m", -1, Br), ("rr", "r", -1, Br)):
        rel = ros(A[k][0], side * A[k][1], -R) - Bp
        if side == 1:
            rel = rel * rot  # bogie_L inherits the rocker_L frame
        bw.append(
            f'<joint name="drive_{w}" type="continuous"><parent link="bogie_{"L" if side == 1 else "R"}"/>'
            f'<child link="wheel_{w}"/><origin xyz="{rel[0]:.17g} {rel[1]:.17g} {rel[2]:.17g}"/><axis xyz="0 1 0"/>'
            f'<limit effort="5" velocity="0.2"/></joint>'
        )

    def f(v: float) -> str:
        return f"{v:.17g}"

    text = _HAND_URDF.format(
        wheel_links=wheel_links,
        bogie_wheels="\n".join(bw),
        dx=f(Dl[0]),
        dz=f(Dl[2]),
        bxl=f(bl[0]),
        byl=f(bl[1]),
        bzl=f(bl[2]),
        bxr=f((Br - Dr)[0]),
        bzr=f((Br - Dr)[2]),
        hxl=f(hl[0]),
        hyl=f(hl[1]),
        hzl=f(hl[2]),
        hxr=f(hr[0]),
        hyr=f(hr[1]),
        hzr=f(hr[2]),
    )
    u = tmp_path / "hand.urdf"
    u.write_text(text)
    m = tmp_path / "map.toml"
    m.write_text("""[joints]
differential = "rocker_left"
bogies = ["bogie_left", "bogie_right"]
drives = { lf = "drive_fl", rf = "drive_fr", lm = "drive_ml", rm = "drive_mr", lr = "drive_rl", rr = "drive_rr" }
steering = { lf = "steer_fl", rf = "steer_fr" }
""")
    g, _ = geometry_from_urdf(u, load_joint_map(m))
    want = RoverGeometry.from_points(
        D=tuple(D),
        B=tuple(B),
        front=(1.184, -1.063, -R),
        middle=(0.0, -1.194, -R),
        rear=(-1.074, -1.063, -R),
        theta_dot_max=0.2,
        steer_limit=1.0,
        beta_limit=0.6,
        rho_limit=0.5,
        rate_limit=3.0,
        steerable=(True, True, False, False, False, False),
        name="handmade",
    )
    assert _max_diff(g, want) < 1e-9
    assert g.steerable == want.steerable and g.name == "handmade" and not g.reversed
    # a map naming a joint the URDF lacks, and a URDF that is not XML: one-line errors
    m.write_text(m.read_text().replace('"bogie_right"', '"bogie_rite"'))
    r = CliRunner().invoke(main, ["geometry", "from-urdf", str(u), "--joints", str(m)])
    assert r.exit_code == 1 and "bogie_rite" in r.output and len(r.output.strip().splitlines()) == 1
    u.write_text("<robot")
    with pytest.raises(ValueError, match="not a readable URDF"):
        geometry_from_urdf(u, urdf_joint_map(PRESETS["curiosity"]))


def test_missing_urdf_extra_is_one_line(monkeypatch, tmp_path: Path):
    monkeypatch.setitem(sys.modules, "yourdfpy", None)
    r = CliRunner().invoke(main, ["geometry", "to-urdf", "curiosity", "--out", str(tmp_path / "c.urdf")])
    assert r.exit_code == 1 and "pip install 'trctl[urdf]'" in r.output and "Traceback" not in r.output
    assert math.isfinite(PRESETS["curiosity"].R_w)
