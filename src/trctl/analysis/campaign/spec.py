"""Campaign specs: a TOML file expanded into normalised run specs (``trctl campaign``).

A spec has up to four parts (every key of a run is a flat, dotted parameter name)::

    [campaign]
    name = "fig12-courses"
    repetitions = 1                 # seeded run index 0..n-1 (start pose and sensor noise)

    [base]                          # every run starts from these (defaults below)
    scenario = "complex-terrain"
    terrain.name = "complex-course" # a procedural terrain replacing the scenario's own
    length_scale = 1.0

    [grid]                          # the Cartesian product of these axes
    trctl = [false, true]
    terrain.seed = { start = 0, stop = 20 }     # a range (stop excluded, optional step)

    [zip]                           # optional: axes that vary together (equal lengths), one grid axis
    plan.seed = { start = 0, stop = 20 }

    [[variants]]                    # optional list: each a table of overrides (one factor at a time)
    label = "baseline"
    [[variants]]
    label = "soft"
    plant.solref = [0.02, 1.0]

Runs are variants x grid (x zip) x repetitions, each ``base`` updated by its variant then its grid
point.
Parameters (``PARAMETERS``): ``scenario`` (``trctl.sim.scenarios``), ``rover`` (a preset name or a
geometry TOML path, relative to the spec file), ``trctl`` and ``wheelie`` (booleans), ``run``,
``length_scale`` (0, 1], ``label`` (a free tag), ``plant.preset`` and ``plant.FIELD`` (any
``PlantConfig`` field, applied with ``dataclasses.replace`` on the preset), ``controller.FIELD``,
``controller.wheelie.FIELD``, ``controller.timeout.FIELD`` (``ControllerParams``; ``trctl`` and
``wheelie`` still decide ``trctl_enabled`` and ``wheelie.enabled``), ``terrain.name`` and
``terrain.PARAM`` (``trctl.terrain.make``), and ``plan.*`` (``PLAN_SOURCES``: a drive plan replacing
the scenario's). Anything wrong raises ``SpecError`` with one line naming the field.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from ...core.config import ConfigError, load_config

__all__ = [
    "DEFAULTS",
    "PLAN_SOURCES",
    "PlanSource",
    "RunSpec",
    "SpecError",
    "expand",
    "load_spec",
    "plan_of",
    "run_id",
]

#: Parameters every run has, with their defaults.
DEFAULTS: dict[str, Any] = {
    "scenario": "complex-terrain",
    "rover": "curiosity",
    "plant.preset": "scarecrow",
    "trctl": True,
    "wheelie": True,
    "run": 0,
    "length_scale": 1.0,
}

_PREFIXES = ("plant.", "controller.", "terrain.", "plan.")


class SpecError(ValueError):
    """A campaign spec that cannot be run; the message is one line naming the field."""


@dataclass(frozen=True)
class RunSpec:
    """One normalised run: ``params`` (flat dotted names, JSON scalars or lists), its ``run_id``,
    ``rover_geometry`` (the geometry file's contents as a dict, or ``None`` for a preset) and
    ``plan_data`` (what its plan source read at expansion, e.g. a sequence file's tables, or ``None``):
    the driver reads the files, the workers get their contents."""

    run_id: str
    params: dict[str, Any]
    rover_geometry: dict[str, Any] | None = None
    plan_data: dict[str, Any] | None = None


# ------------------------------------------------------------------------------------------ plans
@dataclass(frozen=True)
class PlanSource:
    """A way to give a run its drive plan (``plan.*`` parameters ``keys``): ``check(params, where,
    base_dir)`` raises ``SpecError`` for bad parameters and returns the data the run needs (hashed into
    its id and shipped to the worker; ``None``: nothing beyond the parameters); ``build(params, data,
    geom)`` returns the primitives (``trctl.sim.drive``)."""

    keys: tuple[str, ...]
    check: Callable[[Mapping[str, Any], str, Path], dict[str, Any] | None]
    build: Callable[[Mapping[str, Any], dict[str, Any] | None, Any], list[Any]]


def _mixed_check(p: Mapping[str, Any], where: str, base_dir: Path) -> None:
    steps = p.get("plan.steps", 5)
    if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= 1000:
        raise SpecError(f"{where}plan.steps: an integer in [1, 1000], got {steps!r}")
    seed = p.get("plan.seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SpecError(f"{where}plan.seed: an integer >= 0, got {seed!r}")
    lo, hi = p.get("plan.step_length", [0.5, 1.5])
    if not (_num(lo) and _num(hi) and 0 < lo <= hi <= 20):
        raise SpecError(f"{where}plan.step_length: [min, max] m with 0 < min <= max <= 20, got {[lo, hi]}")


def mixed_plan(p: Mapping[str, Any], data: dict[str, Any] | None = None, geom: Any = None) -> list[Any]:
    """A seeded sequence of ``plan.steps`` drive steps mixing straight arcs (30 %), turning arcs (35 %,
    +/- 5-30 deg), backward arcs (15 %) and turns in place (20 %, +/- 15-90 deg); arc lengths uniform
    in ``plan.step_length`` (0.5, 1.5) m, backward ones half that. A synthetic mission's drive."""
    import numpy as np

    from ...sim.drive import Arc, TurnInPlace

    rng = np.random.default_rng([int(p.get("plan.seed", 0)), 7])
    lo, hi = (float(v) for v in p.get("plan.step_length", [0.5, 1.5]))
    out: list[Any] = []
    for _ in range(int(p.get("plan.steps", 5))):
        kind = rng.choice(4, p=[0.30, 0.35, 0.15, 0.20])
        length = float(rng.uniform(lo, hi))
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        if kind == 0:
            out.append(Arc(length))
        elif kind == 1:
            out.append(Arc(length, sign * math.radians(float(rng.uniform(5.0, 30.0)))))
        elif kind == 2:
            out.append(Arc(-0.5 * length, sign * math.radians(float(rng.uniform(0.0, 10.0)))))
        else:
            out.append(TurnInPlace(sign * math.radians(float(rng.uniform(15.0, 90.0)))))
    return out


def _file_check(p: Mapping[str, Any], where: str, base_dir: Path) -> dict[str, Any]:
    from ...control.sequence import DriveSequence, SequenceError, packaged, packaged_names

    f = p.get("plan.file")
    if not isinstance(f, str) or not f:
        raise SpecError(f"{where}plan.file: a drive-sequence file or a packaged sequence name, got {f!r}")
    path = Path(f) if Path(f).is_absolute() else base_dir / f
    try:
        if path.is_file():
            seq = DriveSequence.load(path)
        elif f in packaged_names():
            seq = packaged(f)
        else:
            raise SpecError(f"{where}plan.file: {f!r} is neither a file nor a packaged sequence "
                            f"{packaged_names()}")  # fmt: skip
    except SequenceError as e:
        raise SpecError(f"{where}plan.file: {_first_line(e)}") from None
    return seq.to_dict()


def sequence_plan(p: Mapping[str, Any], data: dict[str, Any] | None, geom: Any = None) -> list[Any]:
    """The primitives of a drive-sequence file (``trctl.control.sequence``, read at expansion):
    ``trctl.sim.sequences.primitives``. The run's ``trctl`` / ``wheelie`` false keep TRCTL /
    suppression off for the whole drive (the baseline); true lets the file's own mode commands act."""
    from ...control.sequence import DriveSequence
    from ...sim.sequences import primitives

    return primitives(DriveSequence.from_dict(dict(data or {}), source=str(p.get("plan.file"))))


#: ``plan.source`` -> how it builds a run's drive plan: "mixed" (``mixed_plan``) and "file" (a drive-
#: sequence file, ``plan.file``: a path relative to the spec, or a packaged sequence's name). The
#: extension point for other plan generators.
PLAN_SOURCES: dict[str, PlanSource] = {
    "mixed": PlanSource(
        ("plan.source", "plan.steps", "plan.seed", "plan.step_length"), _mixed_check, mixed_plan
    ),
    "file": PlanSource(("plan.source", "plan.file"), _file_check, sequence_plan),
}


def plan_of(params: Mapping[str, Any], geom: Any, data: dict[str, Any] | None = None) -> list[Any] | None:
    """The drive plan a run's ``plan.*`` parameters give, or ``None`` (the scenario's own)."""
    src = params.get("plan.source")
    return None if src is None else PLAN_SOURCES[str(src)].build(params, data, geom)


# ---------------------------------------------------------------------------------------- parsing
def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _flatten(d: Mapping[str, Any], where: str, prefix: str = "", leaf_range: bool = False) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not (leaf_range and "stop" in v and set(v) <= {"start", "stop", "step"}):
            out.update(_flatten(v, where, key + ".", leaf_range))
        else:
            out[key] = v
    return out


def _axis(key: str, v: Any, table: str = "grid") -> list[Any]:
    if isinstance(v, dict):  # a range
        vals = [v.get("start", 0), v["stop"], v.get("step", 1)]
        if not all(isinstance(x, int) and not isinstance(x, bool) for x in vals) or vals[2] == 0:
            raise SpecError(f"{table}.{key}: a range needs integer start, stop and a non-zero step, got {v}")
        out = list(range(*vals))
    elif isinstance(v, list):
        out = v
    else:
        raise SpecError(f"{table}.{key}: expected a list of values or a {{start, stop}} range, got {v!r}")
    if not out:
        raise SpecError(f"{table}.{key}: no values")
    return out


def _known(key: str) -> bool:
    return key in DEFAULTS or key == "label" or key.startswith(_PREFIXES)


def load_spec(path: str | Path) -> tuple[dict[str, Any], list[RunSpec]]:
    """Read and expand a spec file: (the ``[campaign]`` table, the runs). ``SpecError`` on any fault."""
    p = Path(path)
    try:
        data = load_config(p, "spec", syntax="toml")
    except ConfigError as e:
        raise SpecError(str(e)) from None
    try:
        return expand(data, base_dir=p.parent)
    except SpecError as e:
        raise SpecError(f"{p}: {e}") from None


def expand(data: Mapping[str, Any], base_dir: Path = Path(".")) -> tuple[dict[str, Any], list[RunSpec]]:
    """Expand a parsed spec (module docstring) into its normalised runs; ``SpecError`` names the
    faulty field."""
    unknown = sorted(set(data) - {"campaign", "base", "grid", "zip", "variants"})
    if unknown:
        raise SpecError(f"unknown table(s) {unknown}; known are campaign, base, grid, zip, variants")
    camp = dict(data.get("campaign", {}))
    if not isinstance(data.get("campaign", {}), dict):
        raise SpecError("campaign: must be a table")
    bad = sorted(set(camp) - {"name", "description", "repetitions"})
    if bad:
        raise SpecError(f"campaign: unknown key(s) {bad}; known are name, description, repetitions")
    reps = camp.get("repetitions", 1)
    if isinstance(reps, bool) or not isinstance(reps, int) or not 1 <= reps <= 100000:
        raise SpecError(f"campaign.repetitions: an integer >= 1, got {reps!r}")
    for t in ("base", "grid", "zip"):
        if not isinstance(data.get(t, {}), dict):
            raise SpecError(f"{t}: must be a table")
    base = _flatten(data.get("base", {}), "base")
    grid = _flatten(data.get("grid", {}), "grid", leaf_range=True)
    zipped = _flatten(data.get("zip", {}), "zip", leaf_range=True)
    variants_raw = data.get("variants", [{}])
    if not isinstance(variants_raw, list) or not all(isinstance(v, dict) for v in variants_raw):
        raise SpecError("variants: must be an array of tables ([[variants]])")
    variants = [_flatten(v, "variants") for v in variants_raw] or [{}]
    tables = [("base", base), ("grid", grid), ("zip", zipped)]
    tables += [(f"variants[{i}]", v) for i, v in enumerate(variants)]
    for where, d in tables:
        for k in d:
            if not _known(k):
                raise SpecError(f"{where}.{k}: unknown parameter; known are {sorted(DEFAULTS)}, label, "
                                "plant.*, controller.*, terrain.*, plan.*")  # fmt: skip
    both = sorted(set(grid) & set(zipped))
    if both:
        raise SpecError(f"zip.{both[0]}: also in grid")
    if ("run" in grid or "run" in zipped) and reps != 1:
        raise SpecError("grid.run: give run in the grid or campaign.repetitions, not both")
    axes: dict[str, list[Any]] = {k: _axis(k, v) for k, v in grid.items()}
    zaxes = {k: _axis(k, v, "zip") for k, v in zipped.items()}
    if len({len(v) for v in zaxes.values()}) > 1:
        lens = {k: len(v) for k, v in zaxes.items()}
        raise SpecError(f"zip: the axes must have equal lengths, got {lens}")
    if reps > 1:
        axes["run"] = list(range(reps))
    names = list(axes)
    znames = list(zaxes)
    zpoints = list(zip(*(zaxes[k] for k in znames), strict=True)) if zaxes else [()]
    runs: list[RunSpec] = []
    seen: dict[str, int] = {}
    checker = _Checker(base_dir)
    for vi, var in enumerate(variants):
        for point, zpoint in itertools.product(itertools.product(*(axes[k] for k in names)), zpoints):
            params = {**DEFAULTS, **base, **var, **dict(zip(names, point, strict=True))}
            params.update(zip(znames, zpoint, strict=True))
            where = f"variants[{vi}] " if len(variants) > 1 else ""
            norm, geom_data, plan_data = checker.normalise(params, where)
            rid = run_id(norm, geom_data, plan_data)
            if rid in seen:
                raise SpecError(f"{where}run {len(runs)} repeats run {seen[rid]} exactly (same parameters)")
            seen[rid] = len(runs)
            runs.append(RunSpec(rid, norm, geom_data, plan_data))
    return camp, runs


def run_id(
    params: Mapping[str, Any],
    rover_geometry: Mapping[str, Any] | None = None,
    plan_data: Mapping[str, Any] | None = None,
) -> str:
    """The run's id: a hash of its normalised parameters, the rover geometry file's and the plan
    source's contents (if any) and the trctl version (a new version does not reuse old results)."""
    from ... import __version__

    material: dict[str, Any] = {"params": params, "geometry": rover_geometry, "trctl": __version__}
    if plan_data is not None:
        material["plan"] = plan_data
    blob = json.dumps(material, sort_keys=True, allow_nan=False, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


class _Checker:
    """Validates and normalises run parameters, caching what it has built (geometries, terrains)."""

    def __init__(self, base_dir: Path) -> None:
        self.base_dir = base_dir
        self.geoms: dict[str, tuple[Any, dict[str, Any] | None]] = {}
        self.terrains: set[str] = set()
        self.plants: set[str] = set()
        self.controllers: set[str] = set()
        self.plans: dict[str, dict[str, Any] | None] = {}

    def geometry(self, rover: Any, where: str) -> tuple[Any, dict[str, Any] | None]:
        from ...core.geometry import PRESETS, RoverGeometry

        if not isinstance(rover, str) or not rover:
            raise SpecError(f"{where}rover: a preset name or a geometry file path, got {rover!r}")
        if rover not in self.geoms:
            if rover.strip().lower() in PRESETS:
                self.geoms[rover] = (RoverGeometry.preset(rover), None)
            else:
                path = Path(rover) if Path(rover).is_absolute() else self.base_dir / rover
                if not path.is_file():
                    raise SpecError(
                        f"{where}rover: {rover!r} is neither a preset {sorted(PRESETS)} nor a file"
                    )
                try:
                    g = RoverGeometry.load(path)
                except (ValueError, UnicodeDecodeError) as e:
                    raise SpecError(f"{where}rover: {_first_line(e)}") from None
                self.geoms[rover] = (g, g.to_dict())  # shipped to the workers, hashed into the id
        return self.geoms[rover]

    def normalise(
        self, params: dict[str, Any], where: str
    ) -> tuple[dict[str, Any], dict[str, Any] | None, dict[str, Any] | None]:
        from ...sim.scenarios import scenario_names

        p = dict(params)
        if p["scenario"] not in scenario_names():
            raise SpecError(f"{where}scenario: unknown {p['scenario']!r}; choose one of {scenario_names()}")
        for k in ("trctl", "wheelie"):
            if not isinstance(p[k], bool):
                raise SpecError(f"{where}{k}: true or false, got {p[k]!r}")
        if isinstance(p["run"], bool) or not isinstance(p["run"], int) or p["run"] < 0:
            raise SpecError(f"{where}run: an integer >= 0, got {p['run']!r}")
        if not (_num(p["length_scale"]) and 0 < p["length_scale"] <= 1):
            raise SpecError(f"{where}length_scale: a number in (0, 1], got {p['length_scale']!r}")
        p["length_scale"] = float(p["length_scale"])
        if "label" in p and not isinstance(p["label"], str):
            raise SpecError(f"{where}label: a string, got {p['label']!r}")
        geom, geom_data = self.geometry(p["rover"], where)
        self._plant(p, where)
        self._controller(p, where)
        self._terrain(p, geom, where)
        plan_data = self._plan(p, where)
        return dict(sorted(p.items())), geom_data, plan_data

    def _plant(self, p: dict[str, Any], where: str) -> None:
        from ...sim.mujoco.plant import PlantConfig

        preset = p["plant.preset"]
        try:
            base = PlantConfig.preset(str(preset))
        except ValueError as e:
            raise SpecError(f"{where}plant.preset: {e}") from None
        known = {f.name for f in fields(PlantConfig)} - {"name"}
        for k in [k for k in p if k.startswith("plant.") and k != "plant.preset"]:
            name = k[len("plant.") :]
            if name not in known:
                raise SpecError(f"{where}{k}: not a PlantConfig field; known are {sorted(known)}")
            default = getattr(base, name)
            p[k] = _coerce(k, p[k], default, where)
        key = json.dumps({k: v for k, v in p.items() if k.startswith("plant.")}, sort_keys=True)
        if key not in self.plants:
            try:
                plant_config(p).validate()
            except (ValueError, TypeError) as e:
                raise SpecError(f"{where}{_first_line(e)}") from None
            self.plants.add(key)

    def _controller(self, p: dict[str, Any], where: str) -> None:
        keys = [k for k in p if k.startswith("controller.")]
        key = json.dumps({k: p[k] for k in keys}, sort_keys=True)
        if key in self.controllers:
            return
        for k in keys:
            if k.count(".") > 2 or (k.count(".") == 2 and k.split(".")[1] not in ("wheelie", "timeout")):
                raise SpecError(f"{where}{k}: expected controller.FIELD, controller.wheelie.FIELD or "
                                "controller.timeout.FIELD")  # fmt: skip
        try:
            controller_params(p)
        except (ValueError, TypeError) as e:
            raise SpecError(f"{where}{_first_line(e)}") from None
        self.controllers.add(key)

    def _terrain(self, p: dict[str, Any], geom: Any, where: str) -> None:
        from ... import terrain as T

        keys = [k for k in p if k.startswith("terrain.")]
        if not keys:
            return
        if "terrain.name" not in p:
            raise SpecError(f"{where}terrain.name: required with {sorted(keys)}")
        if p["scenario"] == "wheelie":
            raise SpecError(f"{where}terrain.name: the wheelie scenario builds its own terrain")
        key = json.dumps({k: p[k] for k in keys}, sort_keys=True) + str(p["rover"])
        if key in self.terrains:
            return
        name, kw = terrain_args(p)
        try:
            T.make(name, geom, **kw)
        except (ValueError, TypeError) as e:
            raise SpecError(f"{where}terrain: {_first_line(e)}") from None
        self.terrains.add(key)

    def _plan(self, p: dict[str, Any], where: str) -> dict[str, Any] | None:
        keys = sorted(k for k in p if k.startswith("plan."))
        if not keys:
            return None
        src = p.get("plan.source")
        if src not in PLAN_SOURCES:
            raise SpecError(f"{where}plan.source: one of {sorted(PLAN_SOURCES)}, got {src!r}")
        extra = sorted(set(keys) - set(PLAN_SOURCES[src].keys))
        if extra:
            raise SpecError(f"{where}{extra[0]}: not a parameter of plan.source {src!r}")
        key = json.dumps({k: p[k] for k in keys}, sort_keys=True)
        if key not in self.plans:
            self.plans[key] = PLAN_SOURCES[src].check(p, where, self.base_dir)
        return self.plans[key]


def _coerce(key: str, v: Any, default: Any, where: str) -> Any:
    if isinstance(default, bool):
        if not isinstance(v, bool):
            raise SpecError(f"{where}{key}: true or false, got {v!r}")
        return v
    if isinstance(default, (int, float)):
        if not _num(v):
            raise SpecError(f"{where}{key}: a finite number, got {v!r}")
        return float(v) if isinstance(default, float) else v
    if isinstance(default, tuple):
        if not isinstance(v, list) or len(v) != len(default) or not all(_num(x) for x in v):
            raise SpecError(f"{where}{key}: a list of {len(default)} finite numbers, got {v!r}")
        return [float(x) for x in v]
    if isinstance(default, str):
        if not isinstance(v, str):
            raise SpecError(f"{where}{key}: a string, got {v!r}")
        return v
    raise SpecError(f"{where}{key}: this PlantConfig field cannot be set from a spec")


def _first_line(e: BaseException) -> str:
    s = str(e).strip().splitlines()
    return s[0] if s else type(e).__name__


def plant_config(params: Mapping[str, Any]) -> Any:
    """The run's ``PlantConfig``: the ``plant.preset`` with every ``plant.FIELD`` replaced."""
    from dataclasses import replace

    from ...sim.mujoco.plant import PlantConfig

    base = PlantConfig.preset(str(params["plant.preset"]))
    over: dict[str, Any] = {}
    for k, v in params.items():
        if k.startswith("plant.") and k != "plant.preset":
            over[k[len("plant.") :]] = tuple(v) if isinstance(v, list) else v
    return replace(base, **over) if over else base


def controller_params(params: Mapping[str, Any]) -> Any:
    """The run's ``ControllerParams`` from its ``controller.*`` parameters, or ``None`` when it has none
    (the defaults)."""
    from ...control.params import ControllerParams

    tables: dict[str, dict[str, Any]] = {}
    for k, v in params.items():
        if not k.startswith("controller."):
            continue
        parts = k.split(".")
        table, name = ("controller", parts[1]) if len(parts) == 2 else (parts[1], parts[2])
        tables.setdefault(table, {})[name] = v
    if not tables:
        return None
    return ControllerParams.from_dict(tables, source="controller")


def terrain_args(params: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """(name, keyword parameters) of the run's ``terrain.*`` override for ``trctl.terrain.make``."""
    kw = {
        k[len("terrain.") :]: v for k, v in params.items() if k.startswith("terrain.") and k != "terrain.name"
    }
    return str(params["terrain.name"]), kw
