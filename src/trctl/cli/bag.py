"""``trctl bag SENSOR_LOG --out DIR``: a sensor log as a ROS 2 bag (``trctl.io.ros.write_bag``)."""

from __future__ import annotations

import click

__all__ = ["bag"]


@click.command("bag", short_help="Write a sensor log as a ROS 2 bag.")
@click.argument("input_path", metavar="SENSOR_LOG", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="rosbag2 folder to create (must not exist).")  # fmt: skip
@click.option("--ros-map", "ros_map_file", type=click.Path(dir_okay=False),
              help="TOML with a [ros] table: topics, joint names, signs (trctl replay --help).")  # fmt: skip
@click.option("--storage", default="mcap", show_default=True, type=click.Choice(["mcap", "sqlite3"]))
def bag(input_path: str, out_dir: str, ros_map_file: str | None, storage: str) -> None:
    """Write a sensor log (trctl replay's columns, e.g. the one trctl simulate writes) as a rosbag2
    folder: sensor_msgs/msg/Imu and sensor_msgs/msg/JointState per row, the steps as a
    geometry_msgs/msg/Twist stream, in REP 103 axes (conventions §11). trctl replay reads it back to
    the same commands. Needs the 'ros' extra (rosbags)."""
    from ..io.logs import LogError, read_table
    from ..io.ros import load_ros_map, write_bag

    try:
        table = read_table(input_path)
        p = write_bag(table.columns, out_dir, load_ros_map(ros_map_file), storage=storage)
    except (LogError, ValueError, KeyError) as e:
        msg = f"lacks column {e}" if isinstance(e, KeyError) else str(e)
        raise click.ClickException(f"{input_path}: {msg}" if input_path not in msg else msg) from None
    click.echo(f"wrote {p} ({table.n_rows} samples, {storage} storage)")
