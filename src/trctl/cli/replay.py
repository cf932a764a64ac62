"""``trctl replay INPUT --out FILE``: the 8 Hz controller over a recorded sensor log or ROS 2 bag
(``trctl.analysis.replay``, ``trctl.io.ros``)."""

from __future__ import annotations

from pathlib import Path

import click

from ..analysis.replay import OPTIONAL_COLUMNS, SENSOR_COLUMNS, summary
from ..analysis.replay import replay as run_replay
from ..control.params import ControllerParams
from ..io.strict_json import dumps
from .options import load_geometry, with_geometry

__all__ = ["replay"]

_HELP = f"""Run the 8 Hz TRCTL controller over a recorded sensor log and write its telemetry (paper Table 1
fields).

INPUT is a column table (.csv, .parquet, .mcap; one row per 8 Hz cycle, the user's frame, SI units)
or a ROS 2 bag: a rosbag2 folder (sqlite3 or mcap storage) or a ROS 2 .mcap file of
sensor_msgs/msg/Imu, sensor_msgs/msg/JointState and geometry_msgs/msg/Twist (topics and joint names
from --ros-map; REP 103 axes converted, conventions §11; needs the 'ros' extra).

\b
Required columns:
  {", ".join(SENSOR_COLUMNS[:10])},
  {", ".join(SENSOR_COLUMNS[10:16])},
  {", ".join(SENSOR_COLUMNS[16:22])},
  {", ".join(SENSOR_COLUMNS[22:])}
Optional (measured suspension rates; absent or NaN: computed from the angles):
  {", ".join(OPTIONAL_COLUMNS)}

\b
Units: time s; omega_* rad/s (body axes); roll, pitch, yaw rad (Z-Y-X);
differential, bogie_l/r, steer_* rad; current_* A; step_length m;
step_delta_heading rad (> 0 right). A step starts when (step_id,
step_length, step_delta_heading) changes; step_id < 0: not driving.

Controller parameters: --params, else those recorded in the log's metadata (a trctl simulate sensor
log), else the defaults."""


@click.command("replay", short_help="Run the controller over a recorded sensor log.", help=_HELP)
@click.argument("input_path", metavar="INPUT", type=click.Path())
@click.option(
    "--out",
    "out_path",
    required=True,
    type=click.Path(dir_okay=False),
    help="Telemetry file to write (.parquet, .csv or .mcap).",
)
@with_geometry
@click.option(
    "--params",
    "params_file",
    type=click.Path(dir_okay=False),
    help="Controller parameter TOML (trctl.control.params; else the log's, else defaults).",
)
@click.option(
    "--topic", default=None, help="MCAP topic of the sensor log (default: the only one, or 'sensors')."
)
@click.option("--ros-map", "ros_map_file", type=click.Path(dir_okay=False),
              help="TOML with a [ros] table: topics, joint names, signs (default /imu, /joint_states, "
              "/cmd_vel and trctl geometry to-urdf's joint names).")  # fmt: skip
@click.option("--ros", "ros_out", is_flag=True,
              help="With an .mcap --out: also write the commanded wheel rates and steering as ROS 2 "
              "sensor_msgs/msg/JointState (CDR) for ros2 bag play.")  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print a machine-readable summary as JSON.")
def replay(input_path: str, out_path: str, preset: str, geometry_file: str | None, params_file: str | None,
           topic: str | None, ros_map_file: str | None, ros_out: bool, as_json: bool) -> None:  # fmt: skip
    import json

    from ..io.files import OutputError, check_destination
    from ..io.logs import FORMATS, LogError, TelemetryWriter, is_trctl_mcap, read_table
    from ..io.ros import add_joint_commands, is_ros_bag, load_ros_map, read_bag

    try:  # before any work: an output that would destroy an input, or cannot be written, is refused
        if not out_path.lower().endswith(FORMATS):
            raise OutputError(f"{out_path}: unknown log format; use {', '.join(FORMATS)}")
        inputs = [input_path, params_file, geometry_file, ros_map_file]
        check_destination(out_path, inputs, what="telemetry output")
    except OutputError as e:
        raise click.ClickException(str(e)) from None
    g = load_geometry(preset, geometry_file)
    if ros_out and not out_path.lower().endswith(".mcap"):
        raise click.ClickException("--ros: the output must be an .mcap file")
    try:
        ros_map = (
            load_ros_map(ros_map_file) if (ros_map_file or ros_out or Path(input_path).is_dir()) else None
        )
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    params_note = ""
    try:
        if Path(input_path).is_dir() or (is_ros_bag(input_path) and not is_trctl_mcap(input_path)):
            columns, in_meta = read_bag(input_path, ros_map)
        else:
            if topic is None and input_path.lower().endswith(".mcap"):
                try:
                    table = read_table(input_path, topic="sensors")
                except LogError as e:
                    if "no topic" not in str(e):
                        raise
                    table = read_table(input_path)
            else:
                table = read_table(input_path, topic=topic)
            columns, in_meta = table.columns, table.metadata
        if params_file:
            params = ControllerParams.load(params_file)
        elif "params" in in_meta:
            params = ControllerParams.from_dict(
                json.loads(in_meta["params"]), source=f"{input_path} metadata"
            )
            params_note = " (controller parameters from the log's metadata)"
        else:
            params = ControllerParams()
    except (LogError, ValueError) as e:
        raise click.ClickException(f"{input_path}: {e}" if input_path not in str(e) else str(e)) from None
    meta = {"source": str(input_path), "rover": g.name, "params": dumps(params.to_dict())}
    try:  # the telemetry streams to a journal beside out_path: a kill loses at most the last second
        with TelemetryWriter(out_path, metadata=meta, topic="telemetry") as w:
            res = run_replay(columns, g, params, block_sink=w.write)
        if ros_out:
            add_joint_commands(out_path, res.columns, ros_map)
    except (LogError, OutputError) as e:
        raise click.ClickException(str(e)) from None
    except ValueError as e:
        raise click.ClickException(f"{input_path}: {e}" if input_path not in str(e) else str(e)) from None
    except OSError as e:
        raise click.ClickException(f"{out_path}: cannot write ({e.strerror or e})") from None
    s = summary(res)
    if as_json:
        click.echo(dumps({"input": input_path, "output": out_path, "rover": g.name, **s}, indent=2))
        return
    msr = s["mean_speed_ratio"]
    click.echo(
        f"{input_path}: {s['samples']} samples -> {out_path}{params_note}; "
        f"TRCTL active {s['active_samples']}, "
        f"mean speed ratio {'n/a' if msr is None else f'{msr:.3f}'}, "
        f"odometry {s['odometry_m'] or 0.0:.2f} m, "
        f"input faults {s['input_fault_samples']}, timeout {'yes' if s['timeout_fault'] else 'no'}, "
        f"wheelie detections {s['wheelie_events']}" + (" (+ ROS 2 JointState commands)" if ros_out else "")
    )
