"""``trctl campaign``: many runs from one spec, resumable (``trctl.analysis.campaign``).

``trctl campaign SPEC.toml --out DIR`` (the same as ``trctl campaign run ...``) runs a campaign;
``trctl campaign summarize DIR`` prints its Fig. 12 table with confidence intervals.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

__all__ = ["campaign"]


class _CampaignGroup(click.Group):
    """A group whose default subcommand is ``run``: ``trctl campaign SPEC --out DIR`` works."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("-h", "--help"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


@click.group("campaign", cls=_CampaignGroup, short_help="Run a campaign of drives and summarise it.")
def campaign() -> None:
    """Run a campaign (SPEC.toml --out DIR, the ``run`` subcommand) or summarize one."""


@campaign.command("run")
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Output folder: runs/ID.parquet + ID.json per run, the index runs.parquet.")  # fmt: skip
@click.option("--workers", type=click.IntRange(1, 4096), default=None,
              help="Parallel runs (default: the cores; ray without an address: local Ray CPUs).")  # fmt: skip
@click.option("--backend", type=click.Choice(["local", "ray"]), default="local", show_default=True)
@click.option("--ray-address", default=None, help="Ray cluster address (ray.init(address=...)).")
@click.option("--force", is_flag=True, help="Rerun runs already finished.")
@click.option("--retry-failed", is_flag=True, help="Rerun runs that failed.")
@click.option("--dry-run", is_flag=True, help="List the runs and what would be done; run nothing.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Progress bar.")
def run(spec: str, out_dir: str, workers: int | None, backend: str, ray_address: str | None, force: bool,
        retry_failed: bool, dry_run: bool, progress: bool) -> None:  # fmt: skip
    """Run the campaign SPEC.toml into DIR; finished runs are skipped (rerun to resume)."""
    from ..analysis.campaign import SpecError, load_spec, read_index, run_campaign

    try:
        meta, runs = load_spec(spec)
    except SpecError as e:
        raise click.ClickException(str(e)) from None
    if ray_address and backend != "ray":
        raise click.ClickException("--ray-address: only with --backend ray")
    name = meta.get("name", Path(spec).stem)
    if dry_run:
        done = {r["run_id"]: r["status"] for r in read_index(out_dir)} if Path(out_dir).is_dir() else {}
        for r in runs:
            click.echo(f"{r.run_id}  {done.get(r.run_id, 'todo'):<6}  {json.dumps(r.params)}")
        click.echo(f"{name}: {len(runs)} runs")
        return
    try:
        res = run_campaign(runs, out_dir, backend=backend, workers=workers, ray_address=ray_address,
                           force=force, retry_failed=retry_failed, progress=progress)  # fmt: skip
    except KeyboardInterrupt:
        click.echo("\ninterrupted: finished runs are kept; run the same command again to resume", err=True)
        sys.exit(130)
    except (ValueError, RuntimeError) as e:
        raise click.ClickException(str(e)) from None
    click.echo(f"{name}: {res.total} runs, {res.skipped} already done, {res.ok} ok, {res.failed} failed; "
               f"index {res.index}")  # fmt: skip
    for rid, err in res.failures[:10]:
        click.echo(f"  failed {rid}: {err}")
    if len(res.failures) > 10:
        click.echo(f"  ... and {len(res.failures) - 10} more (status column of the index)")


@campaign.command("summarize")
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option("--json", "json_path", default=None, type=click.Path(dir_okay=False),
              help="Also write the summary as strict JSON.")  # fmt: skip
@click.option("--by", "by", multiple=True,
              help="Group by this parameter (repeatable); default: every varying parameter but trctl and "
                   "the seeds.")  # fmt: skip
def summarize(out_dir: str, json_path: str | None, by: tuple[str, ...]) -> None:
    """Fig. 12 table (mean ± 95% CI across seeds) and paired off / on reductions of campaign DIR."""
    from ..analysis.campaign import format_summary, read_index, summarize_campaign
    from ..analysis.campaign.runner import strict_json

    try:
        recs = read_index(out_dir)
        if not recs:
            raise ValueError(f"{out_dir}: no runs recorded")
        s = summarize_campaign(recs, list(by) if by else None)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    click.echo(format_summary(s))
    if json_path:
        from ..analysis.campaign.runner import atomic_write

        atomic_write(Path(json_path), strict_json(s).encode())
        click.echo(f"wrote {json_path}")
