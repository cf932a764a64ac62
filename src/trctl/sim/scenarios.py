"""The paper's ground-test campaign (Sec. 3) as physics scenarios.

Ten test groups (Sec. 3); group 8, autonomous navigation among non-traversable obstacles, is left out
(trctl has no hazard avoidance). Sand is a *labelled approximation*: low friction and a soft, lossy
MuJoCo contact; MuJoCo has no deformable soil, so sinkage, bulldozing and slip-sinkage are missing. The
complex course (Fig. 9) is soil of that kind with high-friction, stiff tiles and rocks on it, like the
Mars Yard; the other benign-terrain scenarios keep a uniform high-friction ground.

A ``Scenario`` names its terrain (``trctl.terrain.make``), its drive (a packaged drive-sequence file,
``trctl/data/sequences/*.toml``, as ``trctl.sim.drive`` primitives), the plant preset and any disabled
wheel. ``run_scenario`` builds the plant, settles it
and drives it; ``run`` index ``k`` perturbs the start (+/- 2 cm, +/- 0.3 deg, seeded) and seeds the
sensor noise, like the repeated runs of Sec. 3.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.geometry import RoverGeometry
from .drive import Arc, DriveOptions, DriveResult, Primitive, run_drive
from .mujoco import Plant, PlantConfig, patches_from_terrain
from .sequences import PackagedPlan

__all__ = ["Scenario", "SCENARIOS", "get", "run_scenario", "scenario_names"]

_D = math.radians


@dataclass(frozen=True)
class Scenario:
    """One test of the campaign. ``terrain``: (name, params) for ``trctl.terrain.make``; ``plan``:
    a function of the geometry returning the primitives; ``group``: the paper's group number (Sec. 3).
    ``tiles_only``: the metrics are taken while O is over the tile course (complex terrain)."""

    name: str
    group: int
    description: str
    terrain: tuple[str, dict[str, Any]]
    plan: Callable[[RoverGeometry], list[Primitive]]
    disabled_wheel: tuple[int, str] | None = None
    approximation: str = ""
    tiles_only: bool = False
    config: dict[str, Any] = field(default_factory=dict)

    def make_terrain(self, geom: RoverGeometry, seed: int | None = None):
        from .. import terrain as T

        name, params = self.terrain
        p = dict(params)
        if seed is not None and name in ("complex", "rocks"):
            p.setdefault("seed", seed)
        return T.make(name, geom, **p)


def _seq(name: str) -> Callable[[RoverGeometry], list[Primitive]]:
    """The drive of a scenario: a packaged sequence file (``trctl/data/sequences/NAME.toml``)."""
    return PackagedPlan(name)


_SAND = "sand: low friction + soft lossy contact (approximation; no deformable soil in MuJoCo)"
_SOIL = "soil between the tiles: mu 0.6 + soft lossy contact (approximation; no deformable soil in MuJoCo)"
#: Loose Mars Yard soil between the complex course's tiles (``sim.mujoco.ground.SOIL_SOLREF``, sources there).
SOIL_FRICTION = 0.6

SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in [
        # 1. benign terrain and the dome
        Scenario("flat-straight", 1, "3 m straight on flat ground", ("flat", {}), _seq("straight-3m")),
        Scenario(
            "flat-shallow-arc", 1, "3 m arc turning 10 deg (r 17 m)", ("flat", {}), _seq("arc-3m-10deg")
        ),
        Scenario(
            "flat-medium-arc", 1, "3 m arc turning 45 deg (r 3.8 m)", ("flat", {}), _seq("arc-3m-45deg")
        ),
        Scenario(
            "flat-turn-in-place",
            1,
            "turn in place by 45 deg",
            ("flat", {}),
            _seq("turn-45deg"),
        ),
        Scenario(
            "dome-straight", 1, "RF over the 15 cm dome, 3 m straight", ("dome", {}), _seq("straight-3m")
        ),
        Scenario(
            "dome-shallow-arc",
            1,
            "LF over the dome on a 10 deg arc",
            ("dome", {"wheel": "LF"}),
            _seq("arc-3m-10deg"),
        ),
        # 2-4. sand (approximate) and the sandbag bump
        Scenario(
            "sand-dune",
            2,
            "all wheels over a 0.3 m, 3 m long sand dune",
            ("bump", {"height": 0.3, "length": 3.0, "friction": 0.55}),
            _seq("straight-6m"),
            approximation=_SAND,
        ),
        Scenario(
            "sand-dune-left",
            2,
            "left wheels only over a sand dune",
            ("bump", {"height": 0.3, "length": 3.0, "wheel": "LM", "width": 0.8, "friction": 0.55}),
            _seq("straight-6m"),
            approximation=_SAND,
        ),
        Scenario(
            "sand-incline-up",
            3,
            "up a 15 deg sand incline",
            ("slope", {"angle_deg": 15.0, "direction": "up", "friction": 0.6}),
            _seq("straight-2m"),
            approximation=_SAND,
        ),
        Scenario(
            "sand-incline-down",
            3,
            "down a 15 deg sand incline",
            ("slope", {"angle_deg": 15.0, "direction": "down", "friction": 0.6}),
            _seq("straight-2m"),
            approximation=_SAND,
        ),
        Scenario(
            "speed-bump",
            4,
            "over a 10 cm sandbag speed bump",
            ("bump", {"height": 0.1, "length": 0.8, "friction": 0.8}),
            _seq("straight-4m"),
        ),
        # 5-6. slopes and the rigid ramp
        Scenario(
            "slope-up-20",
            5,
            "up a 20 deg slope",
            ("slope", {"angle_deg": 20.0, "direction": "up"}),
            _seq("straight-2m"),
        ),
        Scenario(
            "slope-down-20",
            5,
            "down a 20 deg slope",
            ("slope", {"angle_deg": 20.0, "direction": "down"}),
            _seq("straight-2m"),
        ),
        Scenario(
            "slope-across-20",
            5,
            "across a 20 deg slope",
            ("slope", {"angle_deg": 20.0, "direction": "across"}),
            _seq("straight-2m"),
        ),
        Scenario("ramp-9", 6, "up, over and down the 9 deg rigid ramp", ("ramp", {}), _seq("straight-6.5m")),
        Scenario(
            "ramp-9-backward",
            6,
            "the 9 deg ramp driven backward",
            ("ramp", {"ahead": -7.5}),
            _seq("backward-6.5m"),
        ),
        # 7. high-level go-to-waypoint
        Scenario(
            "waypoint",
            7,
            "go to (4, 1.5) m through a rock field",
            ("rocks", {"n": 15, "area": (1.5, 4.0, -2.0, 3.0)}),
            _seq("waypoint-4-1.5"),
        ),
        # 9. a disabled wheel
        Scenario(
            "disabled-wheel",
            9,
            "RR drive locked (dragged), 3 m over the dome",
            ("dome", {}),
            _seq("straight-3m"),
            disabled_wheel=(5, "locked"),
        ),
        # 10. the complex terrain course (Fig. 9)
        Scenario(
            "complex-terrain",
            10,
            "10 m arc over 18 high-friction tiles with embedded rocks, loose soil between them",
            ("complex", {"friction": SOIL_FRICTION}),
            _seq("arc-10m-5deg"),
            tiles_only=True,
            approximation=_SOIL,
        ),
        Scenario(
            "complex-terrain-rigid",
            10,
            "the complex course with rigid, high-friction ground between the tiles (mu 1, reference)",
            ("complex", {}),
            _seq("arc-10m-5deg"),
            tiles_only=True,
        ),
        # Fig. 13: the LM wheelie configuration
        Scenario(
            "wheelie",
            10,
            "LF against an embedded rock while LM crests a rock and LR is on flat ground (Fig. 13)",
            ("flat", {}),  # built by wheelie_terrain
            _seq("straight-1.6m"),
            config={"wheelie": True},
        ),
    ]  # fmt: skip
}


def scenario_names() -> list[str]:
    return list(SCENARIOS)


def get(name: str) -> Scenario:
    key = name.strip().lower()
    if key not in SCENARIOS:
        raise ValueError(f"scenario: unknown {name!r}; choose one of {scenario_names()}")
    return SCENARIOS[key]


def wheelie_terrain(
    geom: RoverGeometry,
    approach: float = 0.5,
    lf_rock: float = 0.25,
    lm_rock: float = 0.12,
    radius: float = 0.30,
    lm_offset: float = -0.05,
):
    """The Fig. 13 configuration on the left side (paper Sec. 6), high-friction ground (``trctl.terrain``):
    after ``approach`` metres of driving LF meets the face of a tall embedded rock (a spherical cap
    ``lf_rock`` high, ``radius`` base radius, its base just ahead of the tyre) and pushes against it,
    while LM has just climbed a ``lm_rock`` cap (its top ``lm_offset`` m from LM at that moment, < 0:
    already behind it) and LR is on flat ground."""
    from .. import terrain as T

    p = geom.user_wheel_positions
    R = geom.R_w
    items = (
        T.Feature(
            kind="cap", center=(p[0, 0] + approach + R + 0.5 * radius, p[0, 1]), radius=radius, height=lf_rock
        ),  # fmt: skip
        T.Feature(
            kind="cap", center=(p[2, 0] + approach + lm_offset, p[2, 1]), radius=radius, height=lm_rock
        ),
    )
    return T.Composite(
        base=T.Flat(), items=items, friction=1.0, bounds=(-3.0, 5.0, -3.0, 3.0), name="wheelie"
    )


def run_scenario(
    scenario: Scenario | str,
    *,
    geom: RoverGeometry | None = None,
    plant: str | PlantConfig = "scarecrow",
    trctl: bool = True,
    wheelie: bool = True,
    run: int = 0,
    length_scale: float = 1.0,
    progress: Callable[[float], None] | None = None,
    options: DriveOptions | None = None,
    on_record: Callable[[Mapping[str, Any]], None] | None = None,
    plan: list[Primitive] | None = None,
    terrain: Any = None,
    soft_below: float = 0.7,
) -> tuple[DriveResult, Plant]:
    """Build, settle and drive one scenario (module docstring). ``length_scale`` shortens the drive
    (a CI smoke run); a preset name for ``plant`` is scaled to the rover (``PlantConfig.for_geometry``);
    the terrain of ``complex-terrain`` is the same for every run (its seed is fixed) while the start
    pose and noise depend on ``run``. ``plan`` (primitives, e.g. of a sequence file:
    ``trctl.sim.sequences.primitives``) replaces the scenario's drive, ``terrain`` (a
    ``trctl.terrain.Terrain``) its terrain. ``soft_below``: surfaces of lower friction get the soft soil
    contact (``patches_from_terrain``; 0 keeps every surface hard, for sensitivity studies). ``on_record``:
    as for ``run_drive``."""
    sc = get(scenario) if isinstance(scenario, str) else scenario
    g = geom or RoverGeometry.preset("curiosity")
    cfg = PlantConfig.for_geometry(g, plant) if isinstance(plant, str) else plant
    if terrain is not None:
        terr = terrain
    elif sc.name == "wheelie":
        terr = wheelie_terrain(g)
    else:
        terr = sc.make_terrain(g)
    rng = np.random.default_rng(1000 + run)
    dx, dy = rng.uniform(-0.02, 0.02, 2) if run else (0.0, 0.0)
    dyaw = float(rng.uniform(-_D(0.3), _D(0.3))) if run else 0.0
    p = Plant(g, cfg, patches_from_terrain(terr, soft_below=soft_below), seed=run, terrain=terr)
    p.place(float(dx), float(dy), dyaw)
    p.settle(2.0)
    if sc.disabled_wheel is not None:
        p.disable_wheel(*sc.disabled_wheel)
    plan = sc.plan(g) if plan is None else list(plan)
    if length_scale != 1.0:
        plan = [Arc(a.length * length_scale, a.delta_heading * length_scale) if isinstance(a, Arc) else a
                for a in plan]  # fmt: skip
    o = options or DriveOptions(trctl=trctl, wheelie=wheelie)
    res = run_drive(p, plan, o, progress=progress, on_record=on_record)
    res.samples["tile_zone"] = (
        _tile_zone(terr, res.samples["position"])
        if sc.tiles_only
        else np.ones(res.samples["t"].shape, dtype=bool)
    )
    return res, p


def _tile_zone(terr, pos: np.ndarray) -> np.ndarray:
    """True while O is between the first tile's leading edge minus the rover's front overhang and the
    last tile's trailing edge plus its rear overhang: some wheel is then over the course."""
    tiles = [f for f in getattr(terr, "features", ()) if f.kind == "tile"]
    if not tiles or pos.size == 0:
        return np.ones(pos.shape[0], dtype=bool)
    x0 = min(f.extent[0] for f in tiles)
    x1 = max(f.extent[1] for f in tiles)
    g = RoverGeometry.preset("curiosity")
    front = float(g.user_wheel_positions[:, 0].max()) + g.R_w
    rear = float(-g.user_wheel_positions[:, 0].min()) + g.R_w
    return (pos[:, 0] >= x0 - front) & (pos[:, 0] <= x1 + rear)
