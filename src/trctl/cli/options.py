"""Options shared by several verbs: the rover (``--rover`` / ``--geometry``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

import click

if TYPE_CHECKING:
    from ..core.geometry import RoverGeometry

__all__ = ["load_geometry", "with_geometry", "PRESETS"]

#: The geometry presets ``--rover`` offers (``trctl.RoverGeometry.preset``).
PRESETS = ("curiosity", "perseverance", "osr")

F = TypeVar("F", bound=Callable[..., Any])


def load_geometry(preset: str, geometry_file: str | None) -> RoverGeometry:
    """The rover a verb runs: ``geometry_file`` if given, else the named ``preset``; a bad file is a
    one-line ``click.ClickException``."""
    from ..core.geometry import RoverGeometry

    try:
        return RoverGeometry.load(geometry_file) if geometry_file else RoverGeometry.preset(preset)
    except ValueError as e:
        raise click.ClickException(str(e)) from None


def with_geometry(f: F) -> F:
    """Add ``--rover`` (passed as ``preset``) and ``--geometry`` (``geometry_file``) to command ``f``."""
    f = click.option("--geometry", "geometry_file", type=click.Path(dir_okay=False),
                     help="Geometry TOML file (overrides --rover).")(f)  # fmt: skip
    f = click.option("--rover", "preset", default="curiosity", show_default=True,
                     type=click.Choice(PRESETS), help="Geometry preset.")(f)  # fmt: skip
    return f
