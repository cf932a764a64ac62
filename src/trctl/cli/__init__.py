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
    "bag": "trctl.cli.bag:bag",
    "campaign": "trctl.cli.campaign:campaign",
    "compare": "trctl.cli.compare:compare",
    "demo": "trctl.cli.demo:demo",
    "geometry": "trctl.cli.geometry:geometry",
    "info": "trctl.cli.info:info",
    "kinematic": "trctl.cli.kinematic:kinematic",
    "plan": "trctl.cli.plan:plan",
    "plot": "trctl.cli.plot:plot",
    "replay": "trctl.cli.replay:replay",
    "scenarios": "trctl.cli.scenarios:scenarios",
    "simulate": "trctl.cli.simulate:simulate",
    "trend": "trctl.cli.trend:trend",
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

    def invoke(self, ctx: click.Context) -> object:
        try:
            return super().invoke(ctx)
        except (ImportError, ModuleNotFoundError) as e:
            from ..core.optional import missing_extra

            msg = missing_extra(e)
            if msg is None:
                raise
            raise click.ClickException(msg) from None


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="trctl")
def main() -> None:
    """trctl: terrain-adaptive wheel speed control for rocker-bogie rovers (Curiosity's TRCTL)."""


if __name__ == "__main__":
    sys.exit(main())
