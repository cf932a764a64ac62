"""``trctl info FILE``: summarise a telemetry log (``trctl.analysis.summary``)."""

from __future__ import annotations

import json

import click

from ..analysis.summary import format_summary, summarize

__all__ = ["info"]


@click.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option("--topic", default=None, help="MCAP topic to read (default: the only one, or 'telemetry').")
def info(file: str, as_json: bool, topic: str | None) -> None:
    """Summarise a telemetry log (.parquet, .csv, .mcap): samples, distance, speed ratio, failures,
    faults, wheelie detections and telemetry size per metre."""
    from ..io.logs import LogError, read_table

    try:
        table = read_table(file, topic=topic)
    except LogError as e:
        raise click.ClickException(str(e)) from None
    s = summarize(table.columns)
    if as_json:
        click.echo(
            json.dumps({"file": file, "topic": table.topic, "metadata": table.metadata, **s}, indent=2)
        )
        return
    click.echo(f"{'file':<16}  {file} (topic {table.topic})")
    for k, v in table.metadata.items():
        click.echo(f"{'meta ' + k:<16}  {' '.join(v.split())}")
    click.echo(format_summary(s))
