"""``trctl simulate``: one scenario on the physics testbed, its telemetry written (``trctl.sim``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click
import numpy as np

from .options import load_geometry, with_geometry

__all__ = ["simulate"]


@click.command("simulate")
@click.option("--scenario", required=True, help="Scenario name (trctl.sim.scenarios).")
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
@click.option("--plot", "plot_path", default=None, type=click.Path(dir_okay=False),
              help="Also write a PNG: bogie angle, LM load and current, wheelie flag.")  # fmt: skip
@with_geometry
def simulate(scenario: str, trctl_on: bool, wheelie: bool, plant: str, run_idx: int, length_scale: float,
             out_path: str, plot_path: str | None, preset: str,
             geometry_file: str | None) -> None:  # fmt: skip
    """Run one scenario on the physics testbed and write its telemetry: the controller's 8 Hz records
    (paper Table 1 names) plus the plant's ground truth per cycle, via ``trctl.logs.write_table``
    (``.parquet``, ``.csv`` or ``.mcap`` by extension; ``trctl info FILE`` summarises it), or with a
    ``.npz`` name the 16 Hz plant samples (one array per signal). A JSON step summary goes beside it.
    ``--rover``/``--geometry``: any rover, reversed ones too; the plant is ``--plant`` scaled to it, with
    the geometry file's ``[plant]`` table applied (``PlantConfig.for_geometry_file``)."""
    from ..analysis.compare import wheelie_counts
    from ..io.logs import write_table
    from ..sim.drive import telemetry_table
    from ..sim.mujoco import PlantConfig
    from ..sim.scenarios import get, run_scenario

    g = load_geometry(preset, geometry_file)
    try:
        sc = get(scenario)
        cfg = PlantConfig.for_geometry_file(g, geometry_file, plant)
        r, p = run_scenario(sc, geom=g, plant=cfg, trctl=trctl_on, wheelie=wheelie, run=run_idx,
                            length_scale=length_scale)  # fmt: skip
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    out = Path(out_path)
    summary = {"scenario": sc.name, "approximation": sc.approximation, "trctl": trctl_on,
               "wheelie_suppression": wheelie, "plant": cfg.name, "rover": g.name, "run": run_idx,
               "steps": r.steps}  # fmt: skip
    if out.suffix.lower() == ".npz":
        np.savez_compressed(out, **r.samples)
    else:
        md = {k: json.dumps(v, default=float) for k, v in summary.items() if k != "steps"}
        try:
            write_table(out, telemetry_table(r), metadata=md)
        except ValueError as e:
            raise click.ClickException(str(e)) from None
    side = out.with_suffix(".json")
    side.write_text(json.dumps(summary, indent=1, default=float))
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
    click.echo(f"wrote {out} and {side}")
    if plot_path:
        from ..analysis.wheelie_plot import plot_time_history

        title = f"{sc.name}, TRCTL {'on' if trctl_on else 'off'}, suppression {'on' if wheelie else 'off'}"
        plot_time_history({sc.name: r}, Path(plot_path), title=title)
        click.echo(f"wrote {plot_path}")
