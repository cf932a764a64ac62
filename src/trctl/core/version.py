"""The package version, read from the installed distribution's metadata (pyproject ``version`` is its
one home); a source tree run without installing reports ``0+unknown``."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

__all__ = ["__version__"]

try:
    __version__: str = version("trctl")
except PackageNotFoundError:
    __version__ = "0+unknown"
