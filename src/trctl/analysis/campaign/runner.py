"""Running a campaign: one task per run on a local process pool or Ray; runs as data under ``DIR``.

Layout of the output folder (only the driver writes to it; workers ship their results back):

- ``DIR/runs/ID.parquet``: the run's telemetry, the controller's 8 Hz records (paper Table 1 names)
  with the plant's ground truth per cycle (``trctl.sim.drive.telemetry_table``), its parameters in the
  file metadata;
- ``DIR/runs/ID.json``: the run's record (parameters, status, error line, times, metrics), written
  after the telemetry. A run is done when its record is; both files are written atomically
  (a temporary file renamed over the target), so a crash leaves a run either finished or absent;
- ``DIR/runs.parquet``: the index, one row per record (``INDEX_COLUMNS`` then every parameter, then
  the metrics), rebuilt from the records (atomically) as runs finish and at the end.

Resuming: runs whose record says ``ok`` (and whose telemetry file is there) are skipped; failed runs
are skipped unless ``retry_failed``; ``force`` reruns everything. A run's numbers depend only on its
parameters (it is seeded), never on the worker count or the backend.
"""

from __future__ import annotations

import io
import json
import math
import os
import tempfile
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .spec import RunSpec, controller_params, plan_of, plant_config, terrain_args

__all__ = [
    "BACKENDS",
    "INDEX_COLUMNS",
    "atomic_write",
    "strict_json",
    "write_index",
    "CampaignResult",
    "execute_run",
    "read_index",
    "run_campaign",
    "run_metrics",
]

BACKENDS = ("local", "ray")

#: The index's leading columns (the parameters and the metrics follow).
INDEX_COLUMNS = ("run_id", "status", "error", "wall_s", "sim_time_s", "file", "trctl_version", "finished_at")


# ------------------------------------------------------------------------------------------ a run
def run_metrics(result: Any, R_w: float) -> dict[str, float | None]:
    """Summary metrics of one ``DriveResult`` (``trctl.analysis.compare`` definitions): mean resultant
    load (N), |drive torque| (N m) and |current| (A) per wheel and per group (all, front, middle,
    rear) over the driving samples on the course (``tile_zone``); slip per wheel and its mean; mean
    |heading error| over arcs (deg); drive duration and its planar nominal (s); the nominal / actual
    time ratio; the mean Table 1 speed ratio; distance (m); wheelie detections and mean duration (s);
    timeouts and steps. ``None`` where undefined."""
    from ...core.geometry import WHEEL_NAMES
    from ...io.telemetry import mean_speed_ratio
    from ..compare import GROUPS, pool, slip, wheelie_counts

    out: dict[str, float | None] = {}
    for key, name in (("resultant", "load"), ("torque", "torque"), ("current", "current")):
        v = pool([result], key)
        per = v.mean(axis=0) if v.shape[0] else np.full(6, np.nan)
        for i, w in enumerate(WHEEL_NAMES):
            out[f"{name}_{w}"] = _f(per[i])
        for g, idx in GROUPS.items():
            out[f"{name}_{g}"] = _f(v[:, idx].mean()) if v.shape[0] else None
    sl = slip([result], R_w)
    for i, w in enumerate(WHEEL_NAMES):
        out[f"slip_{w}"] = _f(sl[i])
    out["slip_mean"] = _f(float(np.nanmean(sl))) if np.isfinite(sl).any() else None
    arcs = [abs(st["heading_error"]) for st in result.steps if st.get("kind") == "arc"]
    out["heading_error_deg"] = math.degrees(float(np.mean(arcs))) if arcs else None
    dur = sum(float(st["duration"]) for st in result.steps if "duration" in st)
    nom = sum(float(st["nominal_duration"]) for st in result.steps if "nominal_duration" in st)
    out["duration_s"] = dur
    out["nominal_duration_s"] = nom
    out["time_ratio"] = nom / dur if dur > 0 else None
    try:
        out["speed_ratio"] = _f(mean_speed_ratio(result.telemetry)) if result.telemetry else None
    except KeyError:
        out["speed_ratio"] = None
    od = result.samples["odometry"]
    out["distance_m"] = float(od[-1]) if od.size else 0.0
    wc = wheelie_counts([result])
    out["wheelies"] = wc["count"]
    out["wheelie_mean_duration_s"] = _f(wc["mean_duration_s"])
    out["timeouts"] = float(sum(bool(st.get("timeout")) for st in result.steps))
    out["steps"] = float(len(result.steps))
    out["course_samples"] = float(pool([result], "resultant").shape[0])
    return out


def _f(x: Any) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _run_once(spec: RunSpec) -> tuple[Any, Any, Any]:
    from ...core.geometry import RoverGeometry
    from ...sim.drive import DriveOptions
    from ...sim.scenarios import get, run_scenario

    p = spec.params
    g = (RoverGeometry.from_dict(spec.rover_geometry, source=str(p["rover"])) if spec.rover_geometry
         else RoverGeometry.preset(str(p["rover"])))  # fmt: skip
    sc = get(str(p["scenario"]))
    if "terrain.name" in p:
        sc = replace(sc, terrain=terrain_args(p))
    plan = plan_of(p, g, spec.plan_data)
    if plan is not None:
        sc = replace(sc, plan=lambda geom: list(plan))
    cp = controller_params(p)
    opts = DriveOptions(trctl=bool(p["trctl"]), wheelie=bool(p["wheelie"]), params=cp)
    res, plant = run_scenario(sc, geom=g, plant=plant_config(p), run=int(p["run"]),
                              length_scale=float(p["length_scale"]), options=opts)  # fmt: skip
    return res, plant, g


def execute_run(spec: RunSpec) -> dict[str, Any]:
    """Run one campaign run (in a worker) and return its outcome: ``status`` "ok" with ``metrics``,
    ``sim_time_s`` and ``telemetry`` (Parquet bytes), or "failed" with ``error`` (one line); always
    ``wall_s`` and ``trctl_version``. Never raises for a failing run."""
    from ... import __version__

    t0 = time.perf_counter()
    out: dict[str, Any] = {"run_id": spec.run_id, "trctl_version": __version__}
    try:
        res, plant, g = _run_once(spec)
        out["metrics"] = run_metrics(res, g.R_w)
        out["sim_time_s"] = float(plant.time)
        out["telemetry"] = _telemetry_bytes(res, spec)
        out["status"] = "ok"
        out["error"] = None
    except Exception as e:  # a failing run is data: recorded, the campaign goes on
        out["status"] = "failed"
        out["error"] = _error_line(e)
        out["traceback"] = traceback.format_exc(limit=8)
    out["wall_s"] = time.perf_counter() - t0
    return out


def _error_line(e: BaseException) -> str:
    lines = str(e).strip().splitlines()
    return f"{type(e).__name__}: {lines[0] if lines else ''}".rstrip(": ")


def _telemetry_bytes(res: Any, spec: RunSpec) -> bytes:
    from ...io.logs import write_table
    from ...io.strict_json import dumps
    from ...sim.drive import telemetry_table

    # strict JSON: a straight arc's radius is inf, written null (conventions: no NaN/Infinity tokens)
    md = {"run_id": spec.run_id, "params": json.dumps(spec.params, allow_nan=False),
          "steps": dumps(res.steps)}  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="trctl-run-") as d:
        path = write_table(Path(d) / "t.parquet", telemetry_table(res), metadata=md)
        return path.read_bytes()


# ------------------------------------------------------------------------------------- the folder
def atomic_write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _records(out_dir: Path) -> dict[str, dict[str, Any]]:
    recs: dict[str, dict[str, Any]] = {}
    rd = out_dir / "runs"
    if not rd.is_dir():
        return recs
    for p in sorted(rd.glob("*.json")):
        try:
            r = json.loads(p.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError, OSError):
            continue  # not ours or damaged: the run is redone
        if isinstance(r, dict) and r.get("run_id") == p.stem:
            recs[p.stem] = r
    return recs


def _done(rec: Mapping[str, Any] | None, out_dir: Path) -> bool:
    if not rec or rec.get("status") != "ok" or not rec.get("file"):
        return False
    return (out_dir / str(rec["file"])).is_file()


def write_index(out_dir: Path, records: Iterable[Mapping[str, Any]]) -> Path:
    """Rebuild ``DIR/runs.parquet`` from run records (atomically): the ``INDEX_COLUMNS``, then every
    parameter (one column each; a column of mixed types is stored as JSON text), then the metrics."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    recs = sorted(records, key=lambda r: str(r["run_id"]))
    pkeys = sorted({k for r in recs for k in r.get("params", {})})
    mkeys: list[str] = []
    for r in recs:
        for k in r.get("metrics") or {}:
            if k not in mkeys:
                mkeys.append(k)
    cols: dict[str, list[Any]] = {c: [r.get(c) for r in recs] for c in INDEX_COLUMNS}
    for k in pkeys:
        vals = [r.get("params", {}).get(k) for r in recs]
        kinds = {_kind(v) for v in vals if v is not None}
        if len(kinds) > 1 and kinds != {"int", "float"} or "list" in kinds:
            vals = [None if v is None else json.dumps(v) for v in vals]
        elif kinds == {"int", "float"}:
            vals = [None if v is None else float(v) for v in vals]
        cols[k] = vals
    for k in mkeys:
        cols[k] = [None if (r.get("metrics") or {}).get(k) is None else float(r["metrics"][k]) for r in recs]
    table = pa.table({k: pa.array(v) for k, v in cols.items()})
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd")
    path = out_dir / "runs.parquet"
    atomic_write(path, buf.getvalue())
    return path


def _kind(v: Any) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, int):
        return "int"
    if isinstance(v, float):
        return "float"
    if isinstance(v, str):
        return "str"
    return "list"


def read_index(out_dir: str | Path) -> list[dict[str, Any]]:
    """The run records of a campaign folder (one dict per run: ``INDEX_COLUMNS``, ``params``,
    ``metrics``), read from the per-run records (the source the index is built from)."""
    d = Path(out_dir)
    if not d.is_dir():
        raise ValueError(f"{d}: no such campaign folder")
    return list(_records(d).values())


# ------------------------------------------------------------------------------------------ backends
def _local(specs: list[RunSpec], workers: int) -> Iterator[tuple[RunSpec, dict[str, Any]]]:
    import multiprocessing as mp

    # spawn: fresh interpreters, nothing inherited from the driver (threads, MuJoCo state)
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))
    pending: dict[Future[dict[str, Any]], RunSpec] = {ex.submit(execute_run, s): s for s in specs}
    finished = False
    try:
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                s = pending.pop(f)
                try:
                    out = f.result()
                except Exception as e:  # the worker process died (a crash, not a failing run)
                    out = {"run_id": s.run_id, "status": "failed", "wall_s": None,
                           "error": f"worker died: {_error_line(e)}"}  # fmt: skip
                yield s, out
        finished = True
    finally:
        if not finished:  # interrupted (Ctrl-C, an error in the driver): the runs in flight are lost
            _terminate(ex)
        ex.shutdown(wait=finished, cancel_futures=True)


def _terminate(ex: ProcessPoolExecutor) -> None:
    """Stop the pool's workers now: the runs already handed to them would otherwise finish first."""
    term = getattr(ex, "terminate_workers", None)  # Python >= 3.14
    if term is not None:
        term()
        return
    for proc in list((getattr(ex, "_processes", None) or {}).values()):
        proc.terminate()


def _ray(
    specs: list[RunSpec], workers: int | None, address: str | None
) -> Iterator[tuple[RunSpec, dict[str, Any]]]:
    try:
        import ray
    except ImportError:
        raise RuntimeError("the ray backend needs Ray: pip install 'trctl[ray]'") from None
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address)
        else:
            ray.init(num_cpus=workers, include_dashboard=False)
        started = True
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(execute_run)
        pending = {task.remote(s): s for s in specs}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                s = pending.pop(ref)
                try:
                    yield s, ray.get(ref)
                except Exception as e:  # a worker that died or could not import trctl
                    yield s, {"run_id": s.run_id, "status": "failed", "wall_s": None,
                              "error": f"ray task failed: {_error_line(e)}"}  # fmt: skip
        for ref in pending:
            ray.cancel(ref)
    finally:
        if started:
            ray.shutdown()


# ------------------------------------------------------------------------------------------ driver
@dataclass
class CampaignResult:
    """What ``run_campaign`` did: runs in the spec, skipped (already done), run now ok / failed."""

    total: int
    skipped: int
    ok: int = 0
    failed: int = 0
    failures: list[tuple[str, str]] = field(default_factory=list)
    index: Path | None = None


def run_campaign(
    runs: list[RunSpec],
    out_dir: str | Path,
    *,
    backend: str = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    force: bool = False,
    retry_failed: bool = False,
    progress: bool = True,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> CampaignResult:
    """Run the ``runs`` not yet done in ``out_dir`` (module docstring) on ``backend`` ("local": a
    process pool of ``workers``, default the cores; "ray": one task per run, on the cluster at
    ``ray_address`` or a local Ray of ``workers`` CPUs) and index them. ``force`` reruns finished
    runs, ``retry_failed`` failed ones; ``progress`` shows a tqdm bar (done / failed / ETA)."""
    from ... import __version__

    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {list(BACKENDS)}, got {backend!r}")
    if workers is not None and workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    d = Path(out_dir)
    if d.exists() and not d.is_dir():
        raise ValueError(f"{d}: exists and is not a folder")
    (d / "runs").mkdir(parents=True, exist_ok=True)
    for tmp in (d / "runs").glob(".*.tmp"):  # left by a run killed while it was being written
        tmp.unlink(missing_ok=True)
    records = _records(d)
    todo = []
    for s in runs:
        rec = records.get(s.run_id)
        if force or rec is None:
            todo.append(s)
        elif rec.get("status") == "ok":
            if not _done(rec, d):
                todo.append(s)
        elif retry_failed:
            todo.append(s)
    res = CampaignResult(total=len(runs), skipped=len(runs) - len(todo))
    if not todo:
        res.index = write_index(d, records.values())
        return res
    n_workers = workers or os.cpu_count() or 1
    stream = (
        _local(todo, min(n_workers, len(todo))) if backend == "local" else _ray(todo, workers, ray_address)
    )
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), unit="run", desc="campaign", dynamic_ncols=True)
    last_index = time.monotonic()
    try:
        for spec, out in stream:
            rec = _record(spec, out, d, __version__)
            records[spec.run_id] = rec
            if rec["status"] == "ok":
                res.ok += 1
            else:
                res.failed += 1
                res.failures.append((spec.run_id, str(rec["error"])))
            if on_result is not None:
                on_result(rec)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(ok=res.ok, failed=res.failed, refresh=False)
            if time.monotonic() - last_index > 5.0:
                write_index(d, records.values())
                last_index = time.monotonic()
    finally:
        if bar is not None:
            bar.close()
        res.index = write_index(d, records.values())
    return res


def _record(spec: RunSpec, out: Mapping[str, Any], d: Path, version: str) -> dict[str, Any]:
    rec: dict[str, Any] = {
        "run_id": spec.run_id,
        "status": out.get("status", "failed"),
        "error": out.get("error"),
        "wall_s": out.get("wall_s"),
        "sim_time_s": out.get("sim_time_s"),
        "file": None,
        "trctl_version": out.get("trctl_version", version),
        "finished_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "params": spec.params,
        "metrics": out.get("metrics"),
    }
    if rec["status"] == "ok" and rec["trctl_version"] != version:
        rec.update(status="failed", metrics=None,
                   error=f"worker runs trctl {rec['trctl_version']}, the driver {version}")  # fmt: skip
    if rec["status"] == "ok":
        rel = f"runs/{spec.run_id}.parquet"
        atomic_write(d / rel, out["telemetry"])
        rec["file"] = rel
    else:
        (d / f"runs/{spec.run_id}.parquet").unlink(missing_ok=True)
    atomic_write(d / f"runs/{spec.run_id}.json", strict_json(rec).encode())
    return rec


def strict_json(obj: Any) -> str:
    """``obj`` as strict, indented JSON (``trctl.io.strict_json``: non-finite numbers are ``null``)."""
    from ...io.strict_json import dumps

    return dumps(obj, indent=1)
