"""Safe output files: destination checks, atomic writes, stale temporary files, strict JSON.

Every file trctl writes goes through this module:

- ``check_destination(path, inputs)`` runs *before* any work: the folder exists and is writable, the
  path is not a folder, and it is not the same file as any input (``os.path.samefile`` on existing
  files, so hard links and symbolic links to an input are caught; the real paths otherwise).
- ``atomic_write(path)`` yields a binary file object on a temporary file in the destination's folder
  and renames it over ``path`` (``os.replace``) only once it is complete and fsynced; on any error
  the temporary file is removed and an existing ``path`` is untouched. Temporary files are hidden and
  named ``.NAME.trctl-HOST_PID-RANDOM.tmp``: a process killed mid-write (SIGKILL, power loss) leaves
  one behind, and the next write to the same destination from the same host removes those whose
  process is gone (a shared folder's temporary files of other hosts are left alone), so they never
  accumulate and are never mistaken for output.
- ``write_json(path, obj)`` writes strict JSON (``trctl.io.strict_json``, the one JSON encoder:
  a non-finite float is ``null``) atomically.
"""

from __future__ import annotations

import contextlib
import os
import re
import socket
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

__all__ = [
    "OutputError",
    "atomic_write",
    "check_destination",
    "clean_stale_temps",
    "write_json",
]

_TMP_RE = re.compile(r"\.trctl-([A-Za-z0-9]*)_(\d+)-[A-Za-z0-9_]+\.tmp(\.[A-Za-z0-9]+)?$")


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9]", "", socket.gethostname())[:32]


class OutputError(ValueError):
    """A destination that must not or cannot be written; the message is one line naming it."""


# ---------------------------------------------------------------------------------------- destinations
def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def check_destination(
    path: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str] | None] = (), what: str = "output"
) -> Path:
    """Check that ``path`` can be written without harm, before any work is done.

    ``inputs`` are the files the run reads (``None`` entries are skipped). Raises ``OutputError``
    (one line naming ``path``) if the folder is missing or not writable, ``path`` is a folder, or it is
    the same file as an input — through a symbolic or hard link too. Returns ``Path(path)``.
    """
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputError(f"{p}: cannot write the {what}: this is a folder")
    if not parent.is_dir():
        raise OutputError(f"{p}: cannot write the {what}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{p}: cannot write the {what}: the folder {parent} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{p}: cannot write the {what}: the file is read-only")
    for src in inputs:
        if src is not None and _same_file(p, Path(src)):
            raise OutputError(f"{p}: the {what} is the same file as the input {src}; choose another name")
    return p


# ---------------------------------------------------------------------------------------- atomic writes
def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    except OSError:
        return False
    return True


def clean_stale_temps(path: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporary files that killed writers of ``path`` left behind (those whose process is
    gone); returns the paths removed. Temporary files of live writers are kept."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    removed: list[Path] = []
    prefix = f".{p.name}.trctl-"
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return removed
    for e in entries:
        if not e.name.startswith(prefix):
            continue
        m = _TMP_RE.search(e.name)
        if m is None or e.name[: m.start()] != f".{p.name}" or m.group(1) != _host():
            continue
        if _pid_alive(int(m.group(2))):
            continue
        with contextlib.suppress(OSError):
            os.unlink(e.path)
            removed.append(Path(e.path))
    return removed


def temp_path(path: str | os.PathLike[str], keep_suffix: bool = False) -> tuple[int, Path]:
    """A new temporary file beside ``path`` (named as the module docstring says, ending in ``path``'s
    suffix too if ``keep_suffix``, for writers that pick the format by extension): ``(fd, path)``."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    clean_stale_temps(p)
    suffix = ".tmp" + (p.suffix if keep_suffix else "")
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.trctl-{_host()}_{os.getpid()}-", suffix=suffix, dir=parent)
    return fd, Path(tmp)


def commit_temp(tmp: Path, path: str | os.PathLike[str]) -> None:
    """Give ``tmp`` ordinary file permissions and rename it over ``path``; fsync the folder so the
    rename survives a power loss."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; an output is an ordinary file
    os.replace(tmp, path)
    with contextlib.suppress(OSError):
        dfd = os.open(Path(path).parent if str(Path(path).parent) else ".", os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str]) -> Iterator[IO[bytes]]:
    """``with atomic_write(p) as f: f.write(...)``: ``p`` appears complete or not at all (module
    docstring); an error inside the block removes the temporary file and re-raises."""
    fd, tmp = temp_path(path)
    try:
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        commit_temp(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """``with atomic_path(p) as tmp: fig.savefig(tmp)``: as ``atomic_write`` for writers that take a
    path; ``tmp`` ends in ``p``'s suffix, so format-by-extension writers choose the same format."""
    fd, tmp = temp_path(path, keep_suffix=True)
    os.close(fd)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        commit_temp(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


# ---------------------------------------------------------------------------------------- strict JSON
def write_json(path: str | os.PathLike[str], obj: Any, indent: int | None = 1) -> Path:
    """Write ``obj`` as strict JSON (``trctl.io.strict_json.dumps``: non-finite numbers ``null``) and a
    final newline to ``path`` atomically; returns the path."""
    from .strict_json import dumps

    text = dumps(obj, indent=indent) + "\n"
    with atomic_write(path) as f:
        f.write(text.encode())
    return Path(path)
