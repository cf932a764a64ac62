"""The installed trctl version, read from the package metadata (``pyproject.toml`` is its one home).

``VERSION`` is ``"0+unknown"`` when trctl runs from a source tree that was never installed.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

__all__ = ["VERSION"]

try:
    VERSION: str = version("trctl")
except PackageNotFoundError:  # a bare source tree on sys.path
    VERSION = "0+unknown"
