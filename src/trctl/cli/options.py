"""Options shared by several verbs: the rover (``--rover`` / ``--geometry``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import click

if TYPE_CHECKING:
    from ..core.geometry import RoverGeometry

__all__ = ["load_geometry", "output_folder", "with_geometry", "PRESETS"]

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


def output_folder(out_dir: str, probe: str) -> Path:
    """The output folder ``out_dir``, made and checked before any work: one ``Error:`` line if it cannot
    be made or written, or if ``probe`` (a file the verb writes there) cannot be."""
    from ..io.files import OutputError, check_destination

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        check_destination(out / probe)
    except OSError as e:
        raise click.ClickException(f"{out}: cannot make or write this folder ({e.strerror or e})") from None
    except OutputError as e:
        raise click.ClickException(str(e)) from None
    return out
