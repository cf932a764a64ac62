"""``trctl demo``: the main job on its embedded default (the complex-terrain course, TRCTL off vs on)."""

from __future__ import annotations

import math

import click
import numpy as np

from .options import load_geometry, output_folder, with_geometry

__all__ = ["demo"]


def _lf_climb_state(g, p, slope_deg: float):
    """A kinematically consistent state on flat ground with LF starting up a rock face: solve the
    attitude and suspension rates that lift LF's centre at v tan(slope) and keep the others level."""
    from .. import RoverState
    from ..core.frames import state_in
    from ..core.kinematics import chain, known_motion

    basis = np.eye(6)  # unknowns (zdot, omega_x, omega_y, beta_dot, rho1_dot, rho2_dot), user frame
    z0 = np.zeros(6)
    st = RoverState(
        omega=basis[:, [1, 2]] @ np.array([[1, 0, 0], [0, 1, 0]]),
        beta=z0,
        beta_dot=basis[:, 3],
        rho=np.zeros((6, 2)),
        rho_dot=basis[:, 4:6],
        psi=p.psi,
    )
    si = state_in(g, st)
    ch = chain(g, si.beta, si.rho)
    m = known_motion(ch, si.omega[:, 0], si.omega[:, 1], si.beta_dot, si.rho_dot)
    J = m.Vz.T.copy()  # (wheel, unknown): vertical velocity of each wheel centre
    J[:, 0] += 1.0  # zdot moves every wheel centre alike
    if g.reversed:  # wheel order of the rows is internal; the user's LF is internal wheel 6
        J = J[::-1]
    vz = np.zeros(6)
    vz[0] = -abs(p.theta_dot[0]) * g.R_w * math.tan(math.radians(slope_deg))  # z down: up is -
    u = np.linalg.solve(J, vz)
    return RoverState(omega=np.array([u[1], u[2], p.omega_z]), beta=np.zeros(1), beta_dot=u[3:4],
                      rho=np.zeros(2), rho_dot=u[4:6], psi=p.psi)  # fmt: skip


@click.command("demo", short_help="Drive the complex-terrain course, TRCTL off and on.")
@with_geometry
@click.option(
    "--radius",
    default=math.inf,
    show_default=True,
    type=float,
    help="Signed turn radius, m (inf straight), of the --quick example.",
)
@click.option("--quick", is_flag=True, help="Only the instant kinematic example (LF climbing a rock).")
@click.option(
    "--runs",
    default=2,
    show_default=True,
    type=click.IntRange(1, 10),
    help="Physics runs each with TRCTL off and on.",
)
@click.option("--out", "out_dir", default="trctl-demo", show_default=True, type=click.Path(file_okay=False),
              help="Where the CDF plots and JSON go.")  # fmt: skip
def demo(preset: str, geometry_file: str | None, radius: float, quick: bool, runs: int, out_dir: str) -> None:
    """The complex-terrain course (paper Fig. 9) on the MuJoCo testbed, TRCTL off vs on: the Fig. 12-style
    table (about a minute). ``--quick``: the kinematic example of LF climbing a rock."""
    from .. import DriveCommand, contact_angles, planar_rates, wheel_rates
    from ..core.geometry import WHEEL_NAMES

    g = load_geometry(preset, geometry_file)
    if not quick:
        from ..analysis.compare import format_table, plot_cdfs, run_comparison
        from ..io.files import write_json
        from ..sim.mujoco import PlantConfig

        try:
            cfg = PlantConfig.for_geometry_file(g, geometry_file)
        except ValueError as e:
            raise click.ClickException(str(e)) from None
        click.echo(f"complex terrain: 10 m arc over 18 rock tiles on loose soil, {g.name} geometry, "
                   f"plant {cfg.name}, {runs} run(s) each with TRCTL off and on")  # fmt: skip
        out = output_folder(out_dir, "comparison.json")
        c, off, on = run_comparison("complex-terrain", runs, cfg, geom=g)
        click.echo(format_table(c))
        plot_cdfs(off, on, out)
        write_json(out / "comparison.json", c.to_dict())
        click.echo(f"plots and JSON in {out}/")
        return
    cmd = DriveCommand(radius, 1)
    p = planar_rates(g, cmd)
    st = _lf_climb_state(g, p, slope_deg=30.0)
    ca = contact_angles(g, st, cmd)
    w = wheel_rates(g, st, ca.eta, cmd)
    click.echo(f"rover {g.name}: R_w {g.R_w} m, cap {g.theta_dot_max} rad/s, radius {radius} m")
    click.echo("LF climbing a 30 deg rock face, the other five wheels on flat ground; per wheel:")
    click.echo(f"{'wheel':>5} {'eta [deg]':>10} {'TRCTL [rad/s]':>14} {'planar [rad/s]':>15}")
    for i, n in enumerate(WHEEL_NAMES):
        click.echo(f"{n:>5} {math.degrees(ca.eta[i]):10.2f} {w.theta_dot[i]:14.4f} {p.theta_dot[i]:15.4f}")
    lim = WHEEL_NAMES[int(w.limiting_wheel)]
    ratio = np.median(np.sort(np.abs(w.theta_dot / p.theta_dot))[1:])
    click.echo(f"limiting wheel {lim}; body xdot {float(w.xdot):.4f} m/s (planar {p.xdot:.4f});"
               f" speed ratio {ratio:.3f}")  # fmt: skip
