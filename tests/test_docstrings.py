"""Documentation contracts (in the style of python-control's ``docstrings_test.py``).

- Every function or class that ``trctl.__all__`` exports has a docstring that names each of its
  parameters (for a class: those of its constructor); constants are described in their module's
  docstring.
- Every ``conventions §N`` cited in a docstring or comment of the package exists in
  ``docs/conventions.md``.
"""

from __future__ import annotations

import dataclasses
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

import trctl

ROOT = Path(__file__).resolve().parents[1]
SRC = Path(trctl.__file__).resolve().parent
CONVENTIONS = ROOT / "docs" / "conventions.md"


def _params(obj: object) -> list[str]:
    if inspect.isclass(obj):
        if dataclasses.is_dataclass(obj):
            return [f.name for f in dataclasses.fields(obj) if f.init]
        target = obj.__init__  # type: ignore[misc]
    else:
        target = obj
    try:
        sig = inspect.signature(target)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return []
    return [
        p.name
        for p in sig.parameters.values()
        if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]


PUBLIC = [
    n for n in trctl.__all__ if inspect.isclass(getattr(trctl, n)) or inspect.isroutine(getattr(trctl, n))
]
CONSTANTS = [n for n in trctl.__all__ if n not in PUBLIC and not n.startswith("__")]


@pytest.mark.parametrize("name", PUBLIC)
def test_public_callable_documents_each_parameter(name: str) -> None:
    obj = getattr(trctl, name)
    doc = inspect.getdoc(obj) or ""
    assert doc.strip(), f"trctl.{name} has no docstring"
    missing = [p for p in _params(obj) if not re.search(rf"(?<![\w]){re.escape(p)}(?![\w])", doc)]
    assert not missing, f"trctl.{name}: docstring does not name parameter(s) {missing}"


@pytest.mark.parametrize("name", CONSTANTS)
def test_public_constant_is_described_in_its_module_docstring(name: str) -> None:
    value = getattr(trctl, name)
    homes = [m for m in _modules() if getattr(m, name, None) is value]
    assert homes, f"trctl.{name}: no module defines it"
    assert any(re.search(rf"\b{name}\b", m.__doc__ or "") for m in homes), (
        f"trctl.{name} is not described in the docstring of {[m.__name__ for m in homes]}"
    )


def _modules() -> list:
    import importlib

    mods = [trctl]
    for info in pkgutil.walk_packages(trctl.__path__, "trctl."):
        try:
            mods.append(importlib.import_module(info.name))
        except ImportError:  # an optional extra that is not installed
            continue
    return mods


def _sections() -> set[int]:
    return {int(m) for m in re.findall(r"^## §(\d+)", CONVENTIONS.read_text(), flags=re.M)}


def _citations(text: str) -> list[int]:
    out = []
    for m in re.finditer(r"conventions\s+((?:§\d+(?:\s*(?:,|and|or|–|-)\s*)?)+)", text):
        out += [int(n) for n in re.findall(r"§(\d+)", m.group(1))]
    return out


def test_citation_parser_reads_lists() -> None:
    assert _citations("see conventions §4, §8 and §10; conventions §3") == [4, 8, 10, 3]


def test_every_cited_conventions_section_exists() -> None:
    sections = _sections()
    assert sections, "docs/conventions.md has no '## §N' sections"
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        for n in _citations(path.read_text(encoding="utf-8")):
            if n not in sections:
                bad.append(f"{path.relative_to(SRC)}: conventions §{n}")
    assert not bad, f"citations of missing sections: {bad}"
