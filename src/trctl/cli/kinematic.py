"""``trctl kinematic``: settle the rover along a path (``trctl.sim.kinematic``), Fig. 7-style output."""

from __future__ import annotations

import math

import click
import numpy as np

from ..core.state import DriveCommand
from .options import load_geometry, with_geometry

__all__ = ["kinematic"]


@click.command(name="kinematic", short_help="Settle the rover along a path over a terrain.")
@with_geometry
@click.option(
    "--terrain",
    "terrain_name",
    default="dome",
    show_default=True,
    help="Named terrain (flat, dome, ramp, slope, bump, step, complex, rocks, profile).",
)
@click.option(
    "--terrain-file", type=click.Path(dir_okay=False), help="Terrain TOML/JSON (overrides --terrain)."
)
@click.option("--wheel", default=None, help="Wheel whose track carries the feature (dome default RF).")
@click.option(
    "--path",
    "path_kind",
    type=click.Choice(["straight", "arc", "turn"]),
    default="straight",
    show_default=True,
)
@click.option(
    "--radius", type=float, default=5.0, show_default=True, help="Signed arc radius, m (--path arc)."
)
@click.option("--backward", is_flag=True, help="Drive backward (turn left for --path turn).")
@click.option(
    "--distance",
    type=float,
    default=2.0,
    show_default=True,
    help="Travel of O, m (for a turn: of the farthest wheel).",
)
@click.option("--spacing", type=float, default=1e-3, show_default=True, help="Settling interval, m.")
@click.option("--plan", "plan_file", type=click.Path(dir_okay=False), default=None,
              help="Drive-sequence file: the controller drives it at 8 Hz over the terrain (its rover; "
                   "--out gets the telemetry, no figure).")  # fmt: skip
@click.option(
    "--out",
    "out",
    type=click.Path(dir_okay=False),
    default="kinematic.parquet",
    show_default=True,
    help="Run table (.parquet, .csv or .mcap).",
)
@click.option(
    "--png",
    type=click.Path(dir_okay=False),
    default="kinematic.png",
    show_default=True,
    help="Fig. 7-style figure (ideal rates beside the algorithm's).",
)
def kinematic(preset, geometry_file, terrain_name, terrain_file, wheel, path_kind, radius, backward,
              distance, spacing, plan_file, out, png):  # fmt: skip
    """Settle the rover along a path over a terrain (Sec. 2.8): ideal rates vs TRCTL's output. With
    ``--plan FILE`` the controller drives a drive-sequence file over the terrain instead
    (``trctl.sim.kinematic_drive``)."""
    from .. import terrain as T
    from ..analysis.plots import fig7
    from ..io.files import OutputError, atomic_path, check_destination
    from ..io.logs import FORMATS
    from ..sim.kinematic import simulate

    try:  # before any work: outputs that cannot be written or would destroy an input are refused
        if not out.lower().endswith(FORMATS):
            raise OutputError(f"{out}: unknown log format; use {', '.join(FORMATS)}")
        check_destination(out, [terrain_file, geometry_file, plan_file], what="run table")
        if plan_file is None:
            check_destination(png, [out, terrain_file, geometry_file], what="figure")
    except OutputError as e:
        raise click.ClickException(str(e)) from None
    if plan_file is not None:
        _drive_plan(plan_file, terrain_name, terrain_file, wheel, spacing, out)
        return
    g = load_geometry(preset, geometry_file)
    d = -1 if backward else 1
    cmd = {
        "straight": DriveCommand(math.inf, d),
        "arc": DriveCommand(radius, d),
        "turn": DriveCommand(0.0, d),
    }
    try:
        if path_kind == "arc" and (not math.isfinite(radius) or radius == 0):
            raise ValueError("--radius: an arc needs a finite, non-zero radius")
        kw = {} if wheel is None else {"wheel": wheel}
        t = T.load(terrain_file) if terrain_file else T.make(terrain_name, geom=g, **kw)
        run = simulate(g, t, cmd[path_kind], distance=distance, spacing=spacing)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    run.save(out)
    with atomic_path(png) as tmp:
        fig7(run, tmp)
    err = run.approximation_error()
    ca, w = run.core_for_velocity()
    ok = run.smooth & ~run.lifted.any(axis=1)
    proof = float(
        np.nanmax(np.abs(w.theta_dot[ok] - run.theta_dot_paper[ok]))
        / np.nanmax(np.abs(run.theta_dot_paper[ok]))
    )
    click.echo(
        f"{run.n} poses over {t.name or t.kind} ({g.name}); converged {run.converged.mean():.1%}, "
        f"smooth {run.smooth.mean():.1%}, lifted wheel-samples {int(run.lifted.sum())}"
    )
    click.echo(f"Sec. 2.8 check (core fed the true velocity vs ideal): max relative error {proof:.2e}")
    click.echo(
        f"flat-ground approximation vs ideal: rate max {err.rate_max:.3f} / rms {err.rate_rms:.4f} "
        f"of the cap (worst {err.worst_wheel}); contact angle max {err.eta_max_deg:.2f} deg"
    )
    click.echo(f"wrote {out} and {png}")


def _drive_plan(plan_file: str, terrain_name: str, terrain_file: str | None, wheel: str | None,
                spacing: float, out: str) -> None:  # fmt: skip
    """``kinematic --plan``: the sequence driven by the controller; telemetry to ``out``."""
    from .. import terrain as T
    from ..control.sequence import load_sequence
    from ..io.telemetry import mean_speed_ratio
    from ..sim.kinematic_drive import drive_sequence

    try:
        seq = load_sequence(plan_file)
        g = seq.geometry_model()
        kw = {} if wheel is None else {"wheel": wheel}
        t = T.load(terrain_file) if terrain_file else T.make(terrain_name, geom=g, **kw)
        if not (math.isfinite(spacing) and 0 < spacing <= 0.05):
            raise ValueError(f"--spacing: must lie in (0, 0.05] m, got {spacing!r}")
        r = drive_sequence(seq, t, geom=g, spacing=max(spacing, 2e-3))
        r.save(out)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    except OSError as e:
        raise click.ClickException(f"{out}: cannot write ({e.strerror or e})") from None
    for st in r.steps:
        click.echo(
            f"step {st['step']:>5} {st['kind']:<13} {st['length']:7.3f} m "
            f"{math.degrees(st['delta_heading']):7.2f} deg"
            f"  {st['duration']:7.2f} s (planar {st['nominal_duration']:7.2f} s, timeout "
            f"{st['controller_timeout_s']:.2f} s){'  TIMEOUT' if st['timeout'] else ''}"
            f"{'  ' + st['rejected'] if st['rejected'] else ''}"
        )
    dur = sum(st["duration"] for st in r.steps)
    click.echo(f"{seq.name or plan_file} over {r.terrain_name} ({g.name}): {len(r.steps)} step(s), "
               f"{dur:.1f} s driving, mean speed ratio {mean_speed_ratio(r.telemetry):.3f}")  # fmt: skip
    click.echo(f"wrote {out}")
