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
@click.option("--recover", is_flag=True,
              help="Read an MCAP file whose write was interrupted, up to its last complete chunk "
                   "(journals, *.partial.mcap, are read so without it).")  # fmt: skip
def info(file: str, as_json: bool, topic: str | None, recover: bool) -> None:
    """Summarise a telemetry log (.parquet, .csv, .mcap): samples, distance, speed ratio, failures,
    faults, wheelie detections and telemetry size per metre. The journal of an interrupted run
    (``OUT.partial.mcap``) reads as far as it was written."""
    from ..io.logs import LogError, journal_path, read_table

    try:
        table = read_table(file, topic=topic, recover=True if recover else None)
    except LogError as e:
        msg = str(e)
        if "no such file" in msg and journal_path(file).is_file():
            msg += f"; the run was interrupted: its journal is {journal_path(file)}"
        raise click.ClickException(msg) from None
    except ValueError as e:
        raise click.ClickException(f"{file}: {e}") from None
    s = summarize(table.columns)
    if as_json:
        doc = {"file": file, "topic": table.topic, "metadata": typed_metadata(table.metadata)}
        if table.note:
            doc["recovered"] = table.note
        click.echo(dumps({**doc, **s}, indent=2))
        return
    click.echo(f"{'file':<16}  {file} (topic {table.topic})")
    if table.note:
        click.echo(f"{'recovered':<16}  {table.note}")
    for k, v in table.metadata.items():
        click.echo(f"{'meta ' + k:<16}  {' '.join(v.split())}")
    click.echo(format_summary(s))
