"""``trctl compare``: TRCTL off vs on on the physics testbed (``trctl.analysis.compare``)."""

from __future__ import annotations

import click

from .options import load_geometry, output_folder, with_geometry

__all__ = ["compare"]


@click.command("compare", short_help="Compare TRCTL off and on over a scenario's runs.")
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
@click.option("--algorithms", default=None,
              help="Comma-separated rate laws side by side instead of off vs on: planar, adaptive, "
              "torque_feedback, torque_feedback_traction, each optionally +measured_velocity.")  # fmt: skip
@with_geometry
def compare(scenario: str, runs: int, plant: str, length_scale: float, out_dir: str,
            algorithms: str | None, preset: str, geometry_file: str | None) -> None:  # fmt: skip
    """TRCTL off vs on on the physics testbed: Fig. 12 table, Figs 10-11 CDFs (PNG), JSON. With
    ``--algorithms`` the named rate laws side by side (same seeds), table and JSON.

    ``--rover``/``--geometry``: any rover; the plant is ``--plant`` scaled to it with the geometry
    file's ``[plant]`` table applied."""
    from ..analysis.compare import format_table, plot_cdfs, run_comparison
    from ..io.files import write_json
    from ..sim.mujoco import PlantConfig
    from ..sim.scenarios import scenario_names

    if scenario not in scenario_names():
        raise click.ClickException(f"unknown scenario {scenario!r}; choose one of {scenario_names()}")
    g = load_geometry(preset, geometry_file)
    try:
        cfg = PlantConfig.for_geometry_file(g, geometry_file, plant)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    if algorithms is not None:
        from ..analysis.algorithms import algorithm_options, format_algorithms, run_algorithms

        names = [a.strip() for a in algorithms.split(",") if a.strip()]
        try:
            for a in names:
                algorithm_options(a)
        except ValueError as e:
            raise click.ClickException(str(e)) from None
        out = output_folder(out_dir, "algorithms.json")
        res = run_algorithms(scenario, names, runs, geom=g, plant=cfg, length_scale=length_scale)
        click.echo(format_algorithms(res))
        write_json(out / "algorithms.json", {"scenario": scenario, "runs": runs, "results": res})
        click.echo(f"wrote {out / 'algorithms.json'}")
        return
    out = output_folder(out_dir, "comparison.json")
    try:
        c, off, on = run_comparison(scenario, runs, cfg, length_scale, geom=g)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    click.echo(format_table(c))
    pngs = plot_cdfs(off, on, out)
    write_json(out / "comparison.json", c.to_dict())
    click.echo(f"wrote {out / 'comparison.json'}, " + ", ".join(str(p) for p in pngs))
