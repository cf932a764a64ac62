"""``trctl trend BEFORE... --vs AFTER...``: before/after trending over drives (``trctl.analysis.trend``)."""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

import click

__all__ = ["trend"]


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; the result is an ordinary file
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@click.command(
    "trend",
    context_settings={"ignore_unknown_options": True},
    short_help="Compare drives before and after a change.",
)
@click.argument("paths", nargs=-1, required=True, type=click.UNPROCESSED)
@click.option("--labels", default="before,after", show_default=True,
              help="Names of the two periods, comma-separated.")  # fmt: skip
@click.option("--split-by", "split_by", type=click.Choice(["trctl"]), default=None,
              help="Split one set of drives by whether TRCTL was active on each step (no --vs).")  # fmt: skip
@click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None, help="Write the JSON.")
@click.option("--report", "report_path", type=click.Path(dir_okay=False), default=None,
              help="Write a self-contained HTML report (tables, figures, what was skipped).")  # fmt: skip
@click.option("--figures", "fig_dir", type=click.Path(file_okay=False), default=None,
              help="Also write the figures (Figs 14-22) as PNG files into this folder.")  # fmt: skip
@click.option("--quiet", is_flag=True, help="No tables on stdout, no progress bar.")
def trend(paths: tuple[str, ...], labels: str, split_by: str | None, json_path: str | None,
          report_path: str | None, fig_dir: str | None, quiet: bool) -> None:  # fmt: skip
    """Compare drives before and after (paper Sec. 6, Tables 2-4, Figs 14-22).

    \b
      trctl trend BEFORE... --vs AFTER... [--labels A,B]
      trctl trend DRIVES... --split-by trctl

    Each path is a telemetry file (.parquet, .csv, .mcap), a folder (searched recursively) or a glob;
    one file is one drive. Prints Table 2/4 rows, Table 3 per wheel with a two-sided Welch t-test (the
    paper does not name its test) and the speed ratio; unreadable files, missing columns and steps
    without samples are reported and the rest analysed."""
    from ..analysis.trend import format_trend
    from ..analysis.trend import trend as run_trend

    args = list(paths)
    before: list[str] = []
    after: list[str] = []
    vs = False
    for a in args:
        if a == "--vs":
            vs = True
        elif a.startswith("--vs="):
            vs = True
            after.append(a[5:])
        elif a.startswith("-") and not Path(a).exists():
            raise click.UsageError(f"unknown option {a!r}")
        else:
            (after if vs else before).append(a)
    lab = tuple(x.strip() for x in labels.split(","))
    if len(lab) != 2:
        raise click.BadParameter(f"expected two comma-separated names, got {labels!r}", param_hint="--labels")
    if split_by and vs:
        raise click.UsageError("--split-by trctl takes one set of drives: drop --vs")
    if not split_by and (not vs or not after):
        raise click.UsageError("give the drives to compare: BEFORE... --vs AFTER... (or --split-by trctl)")
    if not before:
        raise click.UsageError("no BEFORE drives given")

    bar = None
    progress = None
    try:
        from tqdm import tqdm
    except ImportError:  # the bar is a nicety: without the sim extra, none
        tqdm = None
    if not quiet and sys.stderr.isatty() and tqdm is not None:
        bar = tqdm(unit="file", desc="reading drives", leave=False)

        def progress(i: int, n: int) -> None:
            assert bar is not None
            bar.total = n
            bar.update(1)

    try:
        res = run_trend(before, None if split_by else after, labels=(lab[0], lab[1]), split_by=split_by,
                        progress=progress)  # fmt: skip
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    finally:
        if bar is not None:
            bar.close()
    j = res.json
    if not quiet:
        click.echo(format_trend(j))
    if all(p["drives"] == 0 for p in j["periods"].values()):
        raise click.ClickException("no readable drive in either set")
    if json_path:
        _write_atomic(Path(json_path), json.dumps(j, indent=1, allow_nan=False) + "\n")
        click.echo(f"wrote {json_path}")
    figs: dict[str, bytes] = {}
    if fig_dir or report_path:
        from ..analysis.trend_figures import write_figures

        figs = write_figures(res, Path(fig_dir) if fig_dir else None)
        if fig_dir:
            click.echo(f"wrote {len(figs)} figure(s) to {fig_dir}")
    if report_path:
        from ..analysis.report import trend_report

        _write_atomic(Path(report_path), trend_report(res, figs))
        click.echo(f"wrote {report_path}")
