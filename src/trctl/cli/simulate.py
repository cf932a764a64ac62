"""``trctl simulate``: one scenario on the physics testbed, its telemetry written (``trctl.sim``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click
import numpy as np

from .options import load_geometry, with_geometry

__all__ = ["simulate", "sidecar_path"]


def sidecar_path(out: Path) -> Path:
    """The JSON step summary beside ``out``: ``out`` with the suffix ``.json`` (``telemetry.json``)."""
    return out.with_suffix(".json")


def _replaceable_sidecar(p: Path, out: Path) -> bool:
    """Whether the existing ``p`` is a summary that ``trctl simulate`` wrote for ``out`` (or, from an
    earlier version, for an output it did not name): only such a file may be replaced."""
    try:
        d = json.loads(p.read_text())
    except (OSError, ValueError):
        return False
    if not (isinstance(d, dict) and "scenario" in d and "steps" in d):
        return False
    return d.get("summary_of", out.name) == out.name


@click.command("simulate", short_help="Run one scenario or drive-sequence file on the physics testbed.")
@click.option("--scenario", default=None, help="Scenario name (trctl.sim.scenarios).")
@click.option("--plan", "plan_file", default=None, type=click.Path(dir_okay=False),
              help="Drive-sequence file: its rover and steps replace the scenario's drive.")  # fmt: skip
@click.option("--terrain", "terrain_name", default=None,
              help="Named terrain for --plan without --scenario [default: flat].")  # fmt: skip
@click.option("--terrain-file", default=None, type=click.Path(dir_okay=False),
              help="Terrain TOML/JSON for --plan (overrides the scenario's terrain).")  # fmt: skip
@click.option("--trctl/--no-trctl", "trctl_on", default=True, show_default=True)
@click.option("--wheelie/--no-wheelie", default=True, show_default=True, help="Wheelie suppression.")
@click.option(
    "--plant", default="scarecrow", show_default=True, type=click.Choice(["scarecrow", "curiosity"])
)
@click.option("--run", "run_idx", default=0, show_default=True, type=int, help="Seeded run index.")
@click.option("--length-scale", default=1.0, show_default=True, type=click.FloatRange(0.05, 1.0),
              help="Shorten the drive (quick looks).")  # fmt: skip
@click.option(
    "--out", "out_path", default="telemetry.parquet", show_default=True, type=click.Path(dir_okay=False)
)
@click.option("--sensors", "sensors_path", default=None, type=click.Path(dir_okay=False),
              help="Sensor log to write (trctl replay's schema; default: OUT with .sensors before the "
              "extension, .parquet for .npz).")  # fmt: skip
@click.option("--plot", "plot_path", default=None, type=click.Path(dir_okay=False),
              help="Also write a PNG: bogie angle, LM load and current, wheelie flag.")  # fmt: skip
@with_geometry
def simulate(scenario: str | None, plan_file: str | None, terrain_name: str | None, terrain_file: str | None,
             trctl_on: bool, wheelie: bool, plant: str, run_idx: int, length_scale: float,
             out_path: str, sensors_path: str | None, plot_path: str | None, preset: str,
             geometry_file: str | None) -> None:  # fmt: skip
    """Run one scenario on the physics testbed and write its telemetry: the controller's 8 Hz records
    (paper Table 1 names) plus the plant's ground truth per cycle, via ``trctl.io.logs.write_table``
    (``.parquet``, ``.csv`` or ``.mcap`` by extension; ``trctl info FILE`` summarises it), or with a
    ``.npz`` name the 16 Hz plant samples (one array per signal). A JSON step summary goes beside it,
    ``OUT`` with the suffix ``.json`` (an existing file of that name that is not the summary of this
    output, ``summary_of``, is never overwritten), and the sensor log the controller read (gyro,
    attitude, suspension, steering, currents, steps; the schema of ``trctl replay --help``, the
    controller parameters in its metadata): ``trctl replay`` on it reproduces the run's commands.

    ``--plan FILE`` drives a drive-sequence file (its rover, TRCTL/wheelie commands and steps) on the
    scenario's terrain and plant, or without ``--scenario`` on ``--terrain`` / ``--terrain-file``;
    ``--no-trctl`` / ``--no-wheelie`` keep TRCTL / suppression off for the whole sequence.
    ``--rover``/``--geometry``: any rover, reversed ones too (a sequence file names its own); the plant
    is ``--plant`` scaled to it, with the geometry file's ``[plant]`` table applied
    (``PlantConfig.for_geometry_file``). Every destination is checked before the simulation runs, and
    each file is written atomically."""
    from ..analysis.compare import wheelie_counts
    from ..io.files import OutputError, atomic_path, atomic_write, check_destination, write_json
    from ..io.logs import FORMATS, write_table
    from ..io.strict_json import dumps
    from ..sim.drive import telemetry_table
    from ..sim.mujoco import PlantConfig
    from ..sim.scenarios import get, run_scenario

    if scenario is None and plan_file is None:
        raise click.UsageError("give --scenario, --plan or both")
    if (terrain_name or terrain_file) and plan_file is None:
        raise click.UsageError("--terrain and --terrain-file go with --plan")
    out = Path(out_path)
    side = sidecar_path(out)
    sens = (
        Path(sensors_path)
        if sensors_path
        else out.with_name(f"{out.stem}.sensors{'.parquet' if out.suffix.lower() == '.npz' else out.suffix}")
    )
    try:  # every destination is checked before the simulation, not after it
        if not out.name.lower().endswith((*FORMATS, ".npz")):
            raise OutputError(f"{out}: unknown output format; use {', '.join((*FORMATS, '.npz'))}")
        if not sens.name.lower().endswith(FORMATS):
            raise OutputError(f"{sens}: unknown log format; use {', '.join(FORMATS)}")
        inputs = [plan_file, terrain_file, geometry_file]
        check_destination(out, inputs, what="telemetry output")
        check_destination(sens, [*inputs, out], what="sensor log")
        check_destination(side, [*inputs, out, sens], what="summary")
        if side.exists() and not _replaceable_sidecar(side, out):
            raise OutputError(
                f"{side}: exists and is not the trctl simulate summary of {out.name}; it is not overwritten"
            )
        if plot_path:
            check_destination(plot_path, [*inputs, out, sens, side], what="plot")
    except OutputError as e:
        raise click.ClickException(str(e)) from None
    kw: dict = {}
    g = load_geometry(preset, geometry_file)
    try:
        if plan_file is not None:
            from .. import terrain as T
            from ..control.sequence import load_sequence
            from ..sim.drive import DriveOptions
            from ..sim.scenarios import Scenario
            from ..sim.sequences import primitives

            seq = load_sequence(plan_file)
            g = seq.geometry_model()
            if scenario is not None:
                sc = get(scenario)
            else:
                sc = Scenario(seq.name or Path(plan_file).stem, 0, seq.description,
                              (terrain_name or "flat", {}), lambda _g: [])  # fmt: skip
            if terrain_file:
                kw["terrain"] = T.load(terrain_file)
            elif terrain_name:
                kw["terrain"] = T.make(terrain_name, geom=g)
            o = DriveOptions(trctl=trctl_on, wheelie=wheelie, params=seq.controller_params())
            kw.update(plan=primitives(seq), options=o)
        else:
            assert scenario is not None
            sc = get(scenario)
        cfg = PlantConfig.for_geometry_file(g, geometry_file, plant)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    # the controller's records stream to a journal beside the output (flushed and fsynced each second,
    # readable by trctl info after a crash); the finished run replaces it with the full table
    stream = None
    if out.suffix.lower() != ".npz":
        from ..io.logs import TelemetryWriter, journal_path

        try:
            stream = TelemetryWriter(
                out, metadata={"scenario": sc.name, "rover": g.name, "run": str(run_idx)}
            )
        except (OutputError, ValueError) as e:
            raise click.ClickException(str(e)) from None
    try:
        r, p = run_scenario(sc, geom=g, plant=cfg, trctl=trctl_on, wheelie=wheelie, run=run_idx,
                            length_scale=length_scale, on_record=stream.write if stream else None,
                            **kw)  # fmt: skip
    except ValueError as e:  # a rover or terrain the physics testbed cannot build
        if stream is not None:
            stream.abort()
        raise click.ClickException(str(e)) from None
    if stream is not None:
        stream.abort()  # the journal finished; it goes once the full table is written
    summary = {"summary_of": out.name, "scenario": sc.name, "approximation": sc.approximation,
               "trctl": trctl_on, "wheelie_suppression": wheelie, "plant": cfg.name, "rover": g.name,
               "run": run_idx, "plan": plan_file, "steps": r.steps}  # fmt: skip
    md = {
        k: v if isinstance(v, str) else dumps(v)
        for k, v in summary.items()
        if k not in ("steps", "summary_of")
    }
    smd = {"scenario": sc.name, "rover": r.geometry_name, "plant": plant, "run": dumps(run_idx),
           "params": dumps(r.options.controller_params().to_dict())}  # fmt: skip
    try:
        if out.suffix.lower() == ".npz":
            with atomic_write(out) as f:
                np.savez_compressed(f, allow_pickle=False, **r.samples)
        else:
            write_table(out, telemetry_table(r), metadata=md)
        write_table(sens, r.sensors, metadata=smd, topic="sensors")
        write_json(side, summary)
        if stream is not None:
            journal_path(out).unlink(missing_ok=True)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    except OSError as e:
        raise click.ClickException(f"{out}: cannot write ({e.strerror or e})") from None
    s = r.samples
    m = s["driving"]
    load, torque = s["resultant"][m].mean(), np.abs(s["torque"][m]).mean()
    w = wheelie_counts([r])
    click.echo(f"{sc.name}: {p.time:.1f} s simulated, {len(r.steps)} step(s), mean load {load:.1f} N, "
               f"mean |torque| {torque:.1f} N m, wheelie detections {int(w['count'])}, "
               f"max bogie angle L {math.degrees(s['rho'][:, 0].max()):.1f} deg "
               f"R {math.degrees(s['rho'][:, 1].max()):.1f} deg")  # fmt: skip
    if sc.approximation:
        click.echo(f"note: {sc.approximation}")
    click.echo(f"wrote {out}, {side} and the sensor log {sens}")
    if plot_path:
        from ..analysis.wheelie_plot import plot_time_history

        title = f"{sc.name}, TRCTL {'on' if trctl_on else 'off'}, suppression {'on' if wheelie else 'off'}"
        with atomic_path(plot_path) as tmp:
            plot_time_history({sc.name: r}, tmp, title=title)
        click.echo(f"wrote {plot_path}")
