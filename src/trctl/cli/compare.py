"""``trctl compare``: TRCTL off vs on on the physics testbed (``trctl.analysis.compare``)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from .options import load_geometry, with_geometry

__all__ = ["compare"]


@click.command("compare")
@click.option("--scenario", default="complex-terrain", show_default=True, help="Scenario name.")
@click.option(
    "--runs", default=3, show_default=True, type=click.IntRange(1, 20), help="Runs each, off and on."
)
@click.option(
    "--plant", default="scarecrow", show_default=True, type=click.Choice(["scarecrow", "curiosity"])
)
@click.option("--length-scale", default=1.0, show_default=True, type=click.FloatRange(0.05, 1.0),
              help="Shorten the drive (quick looks).")  # fmt: skip
@click.option(
    "--out", "out_dir", default="trctl-compare", show_default=True, type=click.Path(file_okay=False)
)
@with_geometry
def compare(scenario: str, runs: int, plant: str, length_scale: float, out_dir: str, preset: str,
            geometry_file: str | None) -> None:  # fmt: skip
    """TRCTL off vs on on the physics testbed: Fig. 12 table, Figs 10-11 CDFs (PNG), JSON.

    ``--rover``/``--geometry``: any rover; the plant is ``--plant`` scaled to it with the geometry
    file's ``[plant]`` table applied."""
    from ..analysis.compare import format_table, plot_cdfs, run_comparison
    from ..sim.mujoco import PlantConfig
    from ..sim.scenarios import scenario_names

    if scenario not in scenario_names():
        raise click.ClickException(f"unknown scenario {scenario!r}; choose one of {scenario_names()}")
    g = load_geometry(preset, geometry_file)
    try:
        cfg = PlantConfig.for_geometry_file(g, geometry_file, plant)
        c, off, on = run_comparison(scenario, runs, cfg, length_scale, geom=g)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    click.echo(format_table(c))
    pngs = plot_cdfs(off, on, out)
    (out / "comparison.json").write_text(json.dumps(c.to_dict(), indent=1, default=float))
    click.echo(f"wrote {out / 'comparison.json'}, " + ", ".join(str(p) for p in pngs))
