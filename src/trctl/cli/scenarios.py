"""``trctl scenarios``: the physics scenarios (``trctl.sim.scenarios``), one line each."""

from __future__ import annotations

import json
from typing import Any

import click

__all__ = ["scenarios"]


@click.command("scenarios", short_help="List the physics scenarios, one line each.")
@click.option("--json", "as_json", is_flag=True, help="Print them as a JSON list.")
def scenarios(as_json: bool) -> None:
    """List the scenarios that ``trctl simulate --scenario`` and ``trctl compare --scenario`` take: name,
    the paper's test group (Sec. 3), what the rover drives, and a note where the scenario approximates
    the ground test (sand); the drive's packaged sequence file (``trctl/data/sequences``), which
    ``trctl plan`` and ``simulate --plan`` take."""
    from ..sim.scenarios import SCENARIOS

    rows: list[dict[str, Any]] = [
        {
            "name": s.name,
            "group": s.group,
            "description": s.description,
            "approximation": s.approximation,
            "sequence": getattr(s.plan, "sequence", None),
        }
        for s in SCENARIOS.values()
    ]
    if as_json:
        click.echo(json.dumps(rows, indent=1, allow_nan=False))
        return
    w = max(len(r["name"]) for r in rows)
    for r in rows:
        note = " (approximation)" if r["approximation"] else ""
        seq = f" [sequence {r['sequence']}]" if r["sequence"] else ""
        click.echo(f"{r['name']:<{w}}  group {r['group']:>2}  {r['description']}{note}{seq}")
