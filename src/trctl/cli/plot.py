"""``trctl plot LOG``: the Sec. 5 panels of one drive and its Sec. 5 checks (``trctl.analysis.drive_plot``,
``trctl.analysis.drive_checks``)."""

from __future__ import annotations

import json
from pathlib import Path

import click

__all__ = ["plot"]


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "n/a" if x is None else format(x, spec)


@click.command("plot", short_help="Plot one drive with the Sec. 5 panels.")
@click.argument("log", type=click.Path(dir_okay=False))
@click.option("--out", "out_path", type=click.Path(dir_okay=False), default=None,
              help="PNG to write (default: LOG with a .png suffix).")  # fmt: skip
@click.option("--x", "x_axis", type=click.Choice(["time", "odometry"]), default="time", show_default=True)
@click.option(
    "--pinned", is_flag=True, help="Fix each panel's magnitude axis to the same range for every drive."
)
@click.option("--terrain", default=None,
              help="Terrain of the check: 'flat' or 'dome:WHEEL' (default: the log's scenario).")  # fmt: skip
@click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None,
              help="Write the Sec. 5 checks as JSON.")  # fmt: skip
@click.option("--topic", default=None, help="MCAP topic to read.")
def plot(log: str, out_path: str | None, x_axis: str, pinned: bool, terrain: str | None,
         json_path: str | None, topic: str | None) -> None:  # fmt: skip
    """Plot one drive (paper Sec. 5): attitude and rates, suspension and calculated rates, contact angles
    and modelled drive torque per wheel, commanded wheel speeds against the Ackermann reference, drive
    currents, flags; drive steps marked. Prints the Sec. 5 checks: contact angles against the terrain
    where it is known (flat: small, zero-mean; dome: a signature on one wheel), torque beside contact."""
    from ..analysis.drive_checks import contact_check, terrain_of, torque_check
    from ..analysis.drive_plot import plot_drive
    from ..io.logs import LogError, read_table
    from ..io.strict_json import jsonable

    try:
        table = read_table(log, topic=topic)
    except LogError as e:
        raise click.ClickException(str(e)) from None
    c = table.columns
    if not c:
        raise click.ClickException(f"{log}: no columns")
    terr: str | tuple[str, str] | None
    if terrain is None:
        terr = terrain_of(table.metadata)
    elif terrain.lower().startswith("dome"):
        _, _, w = terrain.partition(":")
        terr = ("dome", (w or "RF").upper())
    else:
        terr = terrain.lower()
    out = Path(out_path) if out_path else Path(log).with_suffix(".png")
    if out.resolve() == Path(log).resolve():
        raise click.ClickException(f"--out {out} would overwrite the log")
    title = f"{Path(log).name}" + (
        f" ({table.metadata['scenario'].strip(chr(34))})" if "scenario" in table.metadata else ""
    )
    plot_drive(c, out, x=x_axis, pinned=pinned, title=title)
    click.echo(f"wrote {out}")
    cc, tc = contact_check(c, terrain=terr), torque_check(c)
    for w, v in cc["wheels"].items():
        t = tc[w]
        if v is None:
            click.echo(f"{w}: no contact-angle column")
            continue
        click.echo(
            f"{w}: contact mean {_fmt(v['mean_deg'])} deg, RMS {_fmt(v['rms_deg'])},"
            f" signature {_fmt(v['signature_deg'])}, peak {_fmt(v['max_abs_deg'])};"
            f" modelled |torque| {_fmt(t['mean_abs_torque_Nm'], '.1f')} N m (true"
            f" {_fmt(t['mean_abs_true_Nm'], '.1f')}, MAE {_fmt(t['mae_vs_true_Nm'])}),"
            f" corr with contact {_fmt(t['corr_with_contact_angle'])}"
        )
    verdict = {True: "PASS", False: "FAIL", None: "no verdict"}[cc["verdict"]]
    click.echo(f"contact-angle check: {verdict}: {cc['reason']}")
    if json_path:
        Path(json_path).write_text(
            json.dumps(jsonable({"contact": cc, "torque": tc}), indent=1, allow_nan=False)
        )
        click.echo(f"wrote {json_path}")
