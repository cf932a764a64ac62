"""``trctl info FILE``: summarise a telemetry log (``trctl.analysis.summary``)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import click

from ..analysis.summary import format_summary, summarize
from ..io.strict_json import dumps

__all__ = ["info", "typed_metadata"]


def typed_metadata(md: Mapping[str, str]) -> dict[str, Any]:
    """Metadata values as JSON values: a value that is JSON text (a number, boolean, list, object or a
    quoted string, as ``trctl simulate`` writes non-strings) is decoded once; any other text stays the
    string it is. ``NaN``/``Infinity`` text is not JSON and stays a string."""

    def reject(token: str) -> Any:
        raise ValueError(token)

    out: dict[str, Any] = {}
    for k, v in md.items():
        try:
            out[k] = json.loads(v, parse_constant=reject)
        except ValueError:
            out[k] = v
    return out


@click.command("info", short_help="Summarise a telemetry log.")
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
            dumps(
                {"file": file, "topic": table.topic, "metadata": typed_metadata(table.metadata), **s},
                indent=2,
            )
        )
        return
    click.echo(f"{'file':<16}  {file} (topic {table.topic})")
    for k, v in table.metadata.items():
        click.echo(f"{'meta ' + k:<16}  {' '.join(v.split())}")
    click.echo(format_summary(s))
