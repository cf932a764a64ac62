"""``trctl replay INPUT --out FILE``: the 8 Hz controller over a recorded sensor log
(``trctl.analysis.replay``)."""

from __future__ import annotations

import click

from ..analysis.replay import replay as run_replay
from ..analysis.replay import summary
from ..control.params import ControllerParams
from ..io.strict_json import dumps
from .options import load_geometry, with_geometry

__all__ = ["replay"]


@click.command("replay", short_help="Run the controller over a recorded sensor log.")
@click.argument("input_path", metavar="INPUT", type=click.Path(dir_okay=False))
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
    help="Controller parameter TOML (trctl.params; defaults otherwise).",
)
@click.option(
    "--topic", default=None, help="MCAP topic of the sensor log (default: the only one, or 'sensors')."
)
@click.option("--json", "as_json", is_flag=True, help="Print a machine-readable summary as JSON.")
def replay(input_path: str, out_path: str, preset: str, geometry_file: str | None,
                   params_file: str | None, topic: str | None, as_json: bool) -> None:  # fmt: skip
    """Run the 8 Hz TRCTL controller over a recorded sensor log (CSV, Parquet or MCAP) and write its
    telemetry (paper Table 1 fields). Columns: see the trctl.replay module docstring or the user guide."""
    from ..io.logs import LogError, read_table, write_table

    g = load_geometry(preset, geometry_file)
    try:
        params = ControllerParams.load(params_file) if params_file else ControllerParams()
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    try:
        if topic is None and input_path.lower().endswith(".mcap"):
            try:
                table = read_table(input_path, topic="sensors")
            except LogError as e:
                if "no topic" not in str(e):
                    raise
                table = read_table(input_path)
        else:
            table = read_table(input_path, topic=topic)
        res = run_replay(table.columns, g, params)
    except (LogError, ValueError) as e:
        raise click.ClickException(f"{input_path}: {e}" if input_path not in str(e) else str(e)) from None
    meta = {"source": str(input_path), "rover": g.name, "params": dumps(params.to_dict())}
    try:
        write_table(out_path, res.columns, metadata=meta, topic="telemetry")
    except (LogError, ValueError, OSError) as e:
        raise click.ClickException(f"{out_path}: {e}") from None
    s = summary(res)
    if as_json:
        click.echo(dumps({"input": input_path, "output": out_path, "rover": g.name, **s}, indent=2))
        return
    msr = s["mean_speed_ratio"]
    click.echo(
        f"{input_path}: {s['samples']} samples -> {out_path}; TRCTL active {s['active_samples']}, "
        f"mean speed ratio {'n/a' if msr is None else f'{msr:.3f}'}, "
        f"odometry {s['odometry_m'] or 0.0:.2f} m, "
        f"input faults {s['input_fault_samples']}, timeout {'yes' if s['timeout_fault'] else 'no'}, "
        f"wheelie detections {s['wheelie_events']}"
    )
