"""Command-line interface: ``trctl VERB ...``; the only package that imports click.

One module per verb; each is registered here by name and imported on first use, so ``trctl --help``
stays fast (a verb imports its dependencies only when it runs).
"""

from __future__ import annotations

import importlib
import sys

import click

__all__ = ["main", "COMMANDS"]

#: verb -> "module:function" of a click command, imported on first use.
COMMANDS: dict[str, str] = {
    "campaign": "trctl.cli.campaign:campaign",
    "compare": "trctl.cli.compare:compare",
    "demo": "trctl.cli.demo:demo",
    "info": "trctl.cli.info:info",
    "kinematic": "trctl.cli.kinematic:kinematic",
    "replay": "trctl.cli.replay:replay",
    "simulate": "trctl.cli.simulate:simulate",
}


class _LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted([*super().list_commands(ctx), *COMMANDS])

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name in COMMANDS:
            mod, _, attr = COMMANDS[name].partition(":")
            cmd: click.Command = getattr(importlib.import_module(mod), attr)
            return cmd
        return super().get_command(ctx, name)


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="trctl")
def main() -> None:
    """trctl: terrain-adaptive wheel speed control for rocker-bogie rovers (Curiosity's TRCTL)."""


if __name__ == "__main__":
    sys.exit(main())
