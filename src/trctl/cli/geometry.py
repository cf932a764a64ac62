"""``trctl geometry new|show|from-urdf|to-urdf``: rover geometry files from measured points or a URDF,
shown in mm and degrees with a drawing, and exported as URDF (``trctl.core.linkage``, ``trctl.io.urdf``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from .options import PRESETS

if TYPE_CHECKING:
    from ..core.geometry import RoverGeometry

__all__ = ["geometry"]


def _resolve(spec: str) -> RoverGeometry:
    """A geometry file, or a preset name when no such file exists."""
    from ..core.geometry import RoverGeometry

    try:
        if not Path(spec).exists() and spec.strip().lower() in PRESETS:
            return RoverGeometry.preset(spec)
        return RoverGeometry.load(spec)
    except ValueError as e:
        raise click.ClickException(str(e)) from None


def _write_new(path: str | None, text: str, force: bool) -> None:
    if path is None:
        click.echo(text, nl=False)
        return
    p = Path(path)
    if p.exists() and not force:
        raise click.ClickException(f"{p}: exists; choose another name or pass --force")
    try:
        p.write_text(text)
    except OSError as e:
        raise click.ClickException(f"{p}: {e.strerror or e}") from None
    click.echo(f"wrote {p}", err=True)


_OUT = click.option("--out", "out_path", type=click.Path(dir_okay=False),
                    help="Geometry TOML to write (default: print it).")  # fmt: skip
_FORCE = click.option("--force", is_flag=True, help="Overwrite an existing output file.")


@click.group("geometry", short_help="Build, show and convert rover geometry files.")
def geometry() -> None:
    """Rover geometry files (paper Table A1; conventions §5): build one from measured points or a URDF,
    show one in mm and degrees with a side and top view, export one as URDF."""


@geometry.command("new", short_help="Build a geometry file from measured points.")
@click.option("--from-points", "points_file", required=True, type=click.Path(dir_okay=False),
              help="Points TOML: [points] differential, bogie, front_wheel, middle_wheel, rear_wheel "
              "(left side, metres), wheel_radius, theta_dot_max, axes = 'trctl' or 'ros'.")  # fmt: skip
@_OUT
@_FORCE
def new(points_file: str, out_path: str | None, force: bool) -> None:
    """Build a validated geometry file from measured joint points and wheel centres.

    POINTS.toml holds, in metres in a body frame of your choice (any origin; ``axes = "trctl"``: x
    forward, y right, z down, or ``axes = "ros"``: x forward, y left, z up), the left-side rocker
    (differential) pivot, bogie pivot and wheel centres measured on flat ground, the wheel radius and
    the drive-rate cap (rad/s). A bogie pivot ahead of the rocker pivot makes a reversed rover (the
    OSR). The file written has every parameter at full precision and the derived values as comments."""
    from ..core.linkage import geometry_toml, load_points

    try:
        g, notes, data = load_points(points_file)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    for n in notes:
        click.echo(f"note: {n}", err=True)
    _write_new(out_path, geometry_toml(g, source=points_file, notes=notes, points=data.get("points")), force)


@geometry.command("show", short_help="Show a geometry in mm and degrees, with a drawing.")
@click.argument("spec", metavar="FILE|PRESET")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False),
              help="Write a PNG: side and top view of the linkage, wheel contact points.")  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print the parameters (SI units) as JSON.")
def show(spec: str, plot_path: str | None, as_json: bool) -> None:
    """Show a geometry file or preset: the paper's parameters in mm and degrees, the flat-ground wheel
    centres in the user's frame, and with ``--plot`` a side and top view of the linkage."""
    from ..core.linkage import parameter_table

    g = _resolve(spec)
    if as_json:
        from ..io.strict_json import dumps

        click.echo(dumps({"geometry": g.to_dict(), "x_fm": g.x_fm, "x_mr": g.x_mr,
                          "wheel_positions": g.user_wheel_positions}, indent=1))  # fmt: skip
    else:
        rows = parameter_table(g)
        w0, w1 = max(len(r[0]) for r in rows), max(len(r[1]) for r in rows)
        for k, v, m in rows:
            click.echo(f"{k:<{w0}}  {v:>{w1}}  {m}")
    if plot_path:
        from ..analysis.geometry_plot import plot_linkage

        try:
            plot_linkage(g, plot_path)
        except OSError as e:
            raise click.ClickException(f"{plot_path}: {e.strerror or e}") from None
        click.echo(f"wrote {plot_path}", err=True)


@geometry.command("from-urdf", short_help="Build a geometry file from a URDF and a joint map.")
@click.argument("urdf_path", metavar="ROVER.urdf", type=click.Path(dir_okay=False))
@click.option("--joints", "map_path", required=True, type=click.Path(dir_okay=False),
              help="Joint map TOML: [joints] differential, bogies, drives, steering.")  # fmt: skip
@_OUT
@_FORCE
def from_urdf(urdf_path: str, map_path: str, out_path: str | None, force: bool) -> None:
    """Build a validated geometry file from a URDF (REP 103 axes) at its zero configuration.

    The joint map names the rocker (differential) joint, the two bogie joints, the six drive joints
    (wheel centres; their velocity limit is the rate cap unless the map gives theta_dot_max) and the
    steering joints; the wheel radius comes from the drive link's cylinder unless the map gives
    wheel_radius. Needs the 'urdf' extra (yourdfpy)."""
    from ..core.linkage import geometry_toml
    from ..io.urdf import geometry_from_urdf, load_joint_map

    try:
        g, notes = geometry_from_urdf(urdf_path, load_joint_map(map_path))
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    for n in notes:
        click.echo(f"note: {n}", err=True)
    _write_new(out_path, geometry_toml(g, source=f"{urdf_path} (joint map {map_path})", notes=notes), force)


@geometry.command("to-urdf", short_help="Export a geometry as a URDF and its joint map.")
@click.argument("spec", metavar="FILE|PRESET")
@click.option("--out", "out_path", required=True, type=click.Path(dir_okay=False), help="URDF file to write.")
@click.option("--map", "map_path", type=click.Path(dir_okay=False),
              help="Joint map to write beside it ([joints] for from-urdf, [ros] for replay --ros-map); "
              "default OUT with .map.toml.")  # fmt: skip
@click.option(
    "--mass", type=click.FloatRange(min=0, min_open=True), help="Total mass (kg) for nominal inertials."
)
@_FORCE
def to_urdf(spec: str, out_path: str, map_path: str | None, mass: float | None, force: bool) -> None:
    """Export a geometry file or preset as a kinematic URDF (REP 103 axes, base_link on the ground under
    the middle wheels; positive joint positions are positive trctl angles, conventions §4 and §11) and
    the joint map that reads it back (``trctl geometry from-urdf``) and names its joints for ``trctl
    replay --ros-map``. Needs the 'urdf' extra (yourdfpy)."""
    import tomli_w

    from ..io.ros import default_ros_map
    from ..io.urdf import urdf_joint_map, write_urdf

    g = _resolve(spec)
    out = Path(out_path)
    mp = Path(map_path) if map_path else out.with_suffix(".map.toml")
    for p in (out, mp):
        if p.exists() and not force:
            raise click.ClickException(f"{p}: exists; choose another name or pass --force")
    try:
        write_urdf(g, out, mass=mass)
        jm = urdf_joint_map(g)
        text = (
            f"# Joint map of {out.name} (trctl geometry to-urdf {spec}).\n"
            "# [joints]: trctl geometry from-urdf --joints; [ros]: trctl replay --ros-map.\n"
            + tomli_w.dumps({"joints": jm, "ros": default_ros_map(jm)})
        )
        mp.write_text(text)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    except OSError as e:
        raise click.ClickException(f"{e.filename}: {e.strerror or e}") from None
    click.echo(f"wrote {out} and {mp}")
