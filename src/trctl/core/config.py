"""The one loader of configuration files (TOML, and JSON for terrains) and its one error policy.

Every file trctl reads as configuration — rover geometry, controller parameters, terrain descriptions —
goes through ``load_config``. Whatever is wrong with the file, the caller gets a ``ConfigError`` (a
``ValueError``) whose message is one line that starts with the file's path and, where the fault lies
in one value, names that value by its dotted key (``controller.max_dt``):

- the file is missing, a folder, or unreadable;
- it is not UTF-8 text (a binary file, a Latin-1 file) or holds a NUL byte;
- it is not valid TOML (or JSON), with the parser's line and column;
- a number cannot be represented as a float64: an integer beyond about 1.8e308 (a 400-digit
  integer), or, in JSON, ``NaN``/``Infinity`` (which strict JSON does not have).

A UTF-8 byte-order mark is accepted and ignored. What the values mean is checked by the caller
(``RoverGeometry.from_dict``, ``ControllerParams.from_dict``, ``trctl.terrain.from_dict``), which
prefixes its errors with the same path.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tomllib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = ["ConfigError", "load_config", "one_line", "reported"]

_MAX_FLOAT_INT = 2**1024  # the smallest integer that float() rejects (overflow), to within rounding


class ConfigError(ValueError):
    """A configuration file that cannot be used; the message is one line naming the file."""


def one_line(e: BaseException | str, limit: int = 200) -> str:
    """``e``'s message on one line (whitespace runs collapsed), cut to ``limit`` characters."""
    s = " ".join(str(e).split())
    return s[:limit] + ("..." if len(s) > limit else "")


def _check_values(v: Any, where: str, path: Path, is_json: bool) -> None:
    """Reject what a float64 cannot hold, naming the dotted key ``where``."""
    if isinstance(v, bool):
        return
    if isinstance(v, int):
        if abs(v) >= _MAX_FLOAT_INT:
            digits = len(str(abs(v)))
            raise ConfigError(f"{path}: {where or 'value'}: a {digits}-digit integer is beyond float range")
    elif isinstance(v, float):
        if not math.isfinite(v) and is_json:
            raise ConfigError(f"{path}: {where or 'value'}: {v!r} is not a finite number (strict JSON)")
    elif isinstance(v, Mapping):
        for k, x in v.items():
            name = str(k) if str(k).isprintable() else json.dumps(str(k))
            _check_values(x, f"{where}.{name}" if where else name, path, is_json)
    elif isinstance(v, list):
        for i, x in enumerate(v):
            _check_values(x, f"{where}[{i}]", path, is_json)


@contextlib.contextmanager
def reported(path: str | os.PathLike[str], what: str = "configuration") -> Iterator[None]:
    """Turn whatever building an object from ``path``'s contents raises into the one error policy:
    ``ConfigError``, one line, starting with the path. A value of the wrong type deep in a file
    (``TypeError``, ``AttributeError``, ...) is the file's fault and is reported the same way."""
    p = str(path)
    try:
        yield
    except ValueError as e:
        msg = one_line(e, limit=300)
        raise ConfigError(msg if msg.startswith(p) else f"{p}: {msg}") from None
    except (TypeError, AttributeError, KeyError, IndexError, OverflowError, RecursionError) as e:
        raise ConfigError(f"{p}: bad {what} value ({type(e).__name__}: {one_line(e)})") from None


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number in strict JSON")


def load_config(
    path: str | os.PathLike[str], what: str = "configuration", syntax: str | None = None
) -> dict[str, Any]:
    """Read the TOML (or JSON) file ``path`` into a dict.

    ``what`` names the kind of file in messages ("geometry", "parameter", "terrain"); ``syntax`` is
    ``"toml"`` or ``"json"`` (default: JSON for a ``.json`` name, TOML otherwise). Raises
    ``ConfigError`` (module docstring) with a one-line message starting with the path; a JSON document
    that is not an object is an error too.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such {what} file") from None
    except IsADirectoryError:
        raise ConfigError(f"{p}: is a folder, not a {what} file") from None
    except OSError as e:
        raise ConfigError(f"{p}: cannot read {what} file ({one_line(e.strerror or e)})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"{p}: not a text {what} file (byte 0x{raw[e.start]:02x} at offset {e.start} is not UTF-8)"
        ) from None
    if "\0" in text:
        raise ConfigError(f"{p}: not a text {what} file (it holds NUL bytes)")
    text = text.removeprefix("\ufeff")
    if syntax not in (None, "toml", "json"):
        raise ValueError(f"syntax: expected 'toml' or 'json', got {syntax!r}")
    is_json = syntax == "json" if syntax else p.suffix.lower() == ".json"
    try:
        data = json.loads(text, parse_constant=_reject_constant) if is_json else tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError, RecursionError) as e:
        kind = "JSON" if is_json else "TOML"
        raise ConfigError(f"{p}: not valid {kind} ({one_line(e)})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a JSON object of keys, got {type(data).__name__}")
    try:
        _check_values(data, "", p, is_json)
    except RecursionError:
        raise ConfigError(f"{p}: {what} file nested too deeply") from None
    return data
