"""Benchmark: ``Controller.step`` latency per 8 Hz cycle beside the bare core, and replay throughput.

Run on demand: ``python benchmarks/bench_controller.py [--n 4000]``. For three scenarios (flat
straight; an arc with suspension motion, the typical case; an inconsistent state where no candidate
stays within the cap, the worst case: all six candidates evaluated and rates scaled) it prints the
median and 99th-percentile latency of one ``step`` and, as baselines measured in the same run on the
very states the controller built (read back from its telemetry), of the core call the step makes
(``SampleSolver.solve``) and of the batch API at N = 1 (building a ``RoverState``, ``contact_angles``
+ ``wheel_rates``). They are timed sample by sample in alternation, so load on a shared machine hits
them alike; step - solve approximates the shell's own cost (inputs, rate filter, wheelie, timeout,
telemetry record). Beside them a fixed pure-Python workload of the step's length (``reference_work``)
shows the machine's own jitter: its p99 is what the machine does to code that never changes. Then the
hot loop (``step`` back to back, the reference work between), the per-cycle cost of
``trctl.io.telemetry.speed_ratio`` on a (1, 6) array against the controller's scalar twin, and replay
throughput in samples/s (in memory, through Parquet files, and the ``trctl replay`` command
in-process with its crash journal). Floor (issue 4): <= 100 us per step on the 2-core project
machine; target (issue 15): median <= 25 us with p99 <= 2x the median, the record included (each
step builds its telemetry record); both are printed as ok / MISSED. The load average is printed: the
figures mean little on a busy machine.

``--baseline REV`` also times the controller of git revision REV (``src/trctl/control/`` at REV, or
``src/trctl/controller.py`` before the layout move, run on today's core) beside today's, alternating
which goes first sample by sample, and prints the median and p99 of both and their ratio: a
before/after measured in the same run. "The shell alone" times ``step`` with its core call replaced
by a replay of the results the real call gave on a first pass (``Replayed``), for today's controller
and the baseline's: the shell's own cost in context (step - solve above also charges the shell with
the cache misses the solver suffers between Python cycles).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import fields
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from click.testing import CliRunner  # noqa: E402

from trctl import RoverGeometry, RoverState, contact_angles, planar_rates, wheel_rates  # noqa: E402
from trctl.analysis.replay import replay, synthetic_sensor_log  # noqa: E402
from trctl.cli import main as cli_main  # noqa: E402
from trctl.control.controller import Controller, ControllerSample, DriveStep, scalar_speed_ratio  # noqa: E402
from trctl.control.params import ControllerParams  # noqa: E402
from trctl.core.sample import SampleSolver  # noqa: E402
from trctl.io.logs import read_table, write_table  # noqa: E402
from trctl.io.telemetry import records_to_columns, speed_ratio, stack_wheels  # noqa: E402

FLOOR_US = 100.0
TARGET_US = 25.0


def samples(g: RoverGeometry, scenario: str, n: int) -> tuple[DriveStep, list[ControllerSample]]:
    rng = np.random.default_rng(1)
    step = DriveStep.arc(1e4, 0.0 if scenario == "flat straight" else 2e3)
    p = planar_rates(g, step.command())
    t = np.arange(n) * 0.125
    out = []
    for k in range(n):
        if scenario == "flat straight":
            kw = dict(omega=(0.0, 0.0, 0.0), beta=0.0, rho=(0.0, 0.0))
        elif scenario == "arc, suspension moving":
            tk = t[k]
            om = (0.002 * math.sin(0.3 * tk), 0.003 * math.cos(0.2 * tk), p.omega_z)
            rho = (0.08 * math.sin(0.4 * tk), 0.06 * math.cos(0.3 * tk))
            kw = dict(omega=om, beta=0.05 * math.sin(0.25 * tk), rho=rho)
        else:
            kw = dict(omega=(0.05, 0.08, p.omega_z), beta=0.2 + 0.01 * rng.normal(), rho=(0.3, -0.3),
                      beta_dot=0.08, rho_dot=(0.1, -0.1))  # fmt: skip
        out.append(ControllerSample(time=t[k], steer=tuple(p.psi), current=(0.3,) * 6, step=step, **kw))
    return step, out


def reference_work(us: float) -> range:
    """A fixed pure-Python workload (``sum`` over the returned range) taking about ``us`` microseconds
    here and now: timed beside the step, its tail is the machine's own jitter (a workload that never
    changes can only be slowed by the machine: other processes, interrupts, the hypervisor)."""
    k = 1000
    t0 = time.perf_counter()
    for _ in range(200):
        sum(range(k))
    per = (time.perf_counter() - t0) / 200 * 1e6
    return range(max(10, int(k * us / per)))


def latencies(g: RoverGeometry, step: DriveStep, ss: list[ControllerSample]) -> tuple[np.ndarray, ...]:
    """Per sample, us: ``Controller.step``, its core call and the batch API on the same state, and
    the fixed reference workload, alternated; then ``step`` alone back to back (the hot loop) with the
    reference workload between."""
    c = Controller(g)
    solver = SampleSolver(g)
    states = core_states(g, ss)
    cmd = step.command()
    fb = np.zeros(6)
    warm = []
    for s, st in zip(ss[:50], states[:50], strict=False):  # warm-up (numba dispatch, caches)
        t0 = time.perf_counter()
        c.step(s)
        warm.append(time.perf_counter() - t0)
        wheel_rates(g, st, contact_angles(g, st, cmd, fallback=fb).eta, cmd)
    ref = reference_work(float(np.median(warm)) * 1e6)
    c.reset()
    n = len(ss)
    lat = np.empty((6, n))
    fb6 = [0.0] * 6
    fields = [(st.omega[0].tolist(), float(st.beta[0]), float(st.beta_dot[0]), st.rho[0].tolist(),
               st.rho_dot[0].tolist(), st.psi[0].tolist()) for st in states]  # fmt: skip
    clock = time.perf_counter
    for i in range(n):
        s, st = ss[i], states[i]
        om, b, bd, rho, rd, psi = fields[i]
        t0 = clock()
        c.step(s)
        t1 = clock()
        solver.solve(cmd, om, b, bd, rho, rd, psi, fb6)
        t2 = clock()
        st1 = RoverState(omega=om, beta=b, beta_dot=bd, rho=rho, rho_dot=rd, psi=psi)
        wheel_rates(g, st1, contact_angles(g, st1, cmd, fallback=fb).eta, cmd)
        t3 = clock()
        sum(ref)
        lat[:4, i] = t1 - t0, t2 - t1, t3 - t2, clock() - t3
    assert c.internal_errors == 0
    c.reset()
    for i in range(n):
        t0 = clock()
        c.step(ss[i])
        t1 = clock()
        sum(ref)
        lat[4:, i] = t1 - t0, clock() - t1
    assert c.internal_errors == 0
    return tuple(lat * 1e6)


def baseline_module(rev: str):
    """The controller of git revision ``rev``, imported beside today's and run on today's core: the
    ``src/trctl/control/`` package of ``rev`` as ``trctl._baseline_control`` (its relative imports of
    the core resolve against today's), or, for revisions before the layout move,
    ``src/trctl/controller.py`` as ``trctl._baseline_controller``."""
    root = Path(__file__).resolve().parents[1]

    def show(path: str) -> str | None:
        r = subprocess.run(["git", "show", f"{rev}:{path}"], cwd=root, capture_output=True, text=True)
        return r.stdout if r.returncode == 0 else None

    tmp = Path(tempfile.mkdtemp(prefix="trctl_baseline_"))
    ls = subprocess.run(["git", "ls-tree", "--name-only", rev, "src/trctl/control/"], cwd=root,
                        capture_output=True, text=True)  # fmt: skip
    files = [f for f in ls.stdout.split() if f.endswith(".py")]
    if files:
        pkg = tmp / "_baseline_control"
        pkg.mkdir()
        for f in files:
            (pkg / Path(f).name).write_text(show(f) or "")
        name = "trctl._baseline_control"
        spec = importlib.util.spec_from_file_location(
            name, pkg / "__init__.py", submodule_search_locations=[str(pkg)]
        )
        mod = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
        sys.modules[name] = mod
        spec.loader.exec_module(mod)  # type: ignore[union-attr]
        return importlib.import_module(f"{name}.controller")
    src = show("src/trctl/controller.py")
    if src is None:
        raise SystemExit(f"--baseline {rev}: no controller found at that revision")
    path = tmp / "_baseline_controller.py"
    path.write_text(src)
    name = "trctl._baseline_controller"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules[name] = mod
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def baseline_samples(base, ss: list[ControllerSample], bstep) -> list:
    """The samples ``ss`` as the baseline's ``ControllerSample`` (the fields it has) with its step."""
    names = {f.name for f in fields(base.ControllerSample)}
    out = []
    for s in ss:
        kw = {f.name: getattr(s, f.name) for f in fields(s) if f.name in names}
        out.append(base.ControllerSample(**{**kw, "step": bstep}))
    return out


def against_baseline(g: RoverGeometry, base, step: DriveStep, ss: list[ControllerSample]) -> np.ndarray:
    """(2, n) latencies, us: today's ``Controller.step`` and the baseline's on the same samples (the
    baseline's own DriveStep and ControllerSample classes), which one runs first alternating."""
    bstep = base.DriveStep(step.length, step.delta_heading, step.step_id)
    bss = baseline_samples(base, ss, bstep)
    new, old = Controller(g), base.Controller(g)
    for s, b in zip(ss[:50], bss[:50], strict=True):
        new.step(s)
        old.step(b)
    new.reset()
    old.reset()
    lat = np.empty((2, len(ss)))
    clock = time.perf_counter
    for i, (s, b) in enumerate(zip(ss, bss, strict=True)):
        if i % 2:
            t0 = clock()
            new.step(s)
            t1 = clock()
            old.step(b)
            t2 = clock()
            lat[:, i] = t1 - t0, t2 - t1
        else:
            t0 = clock()
            old.step(b)
            t1 = clock()
            new.step(s)
            t2 = clock()
            lat[:, i] = t2 - t1, t1 - t0
    assert new.internal_errors == old.internal_errors == 0
    return lat * 1e6


class Replayed:
    """A stand-in for a controller's ``SampleSolver``: records the results of the real one on a first
    pass, then returns them call by call, so a timed pass measures the shell alone, in context."""

    def __init__(self, solver: SampleSolver) -> None:
        self.real, self.results, self.k, self.recording = solver, [], 0, True

    def _replay(self, real, *a, **kw):
        if self.recording:
            r = real(*a, **kw)
            self.results.append(r)
            return r
        r = self.results[self.k]
        self.k += 1
        return r

    def solve(self, *a, **kw):
        return self._replay(self.real.solve, *a, **kw)

    def solve_lists(self, *a, **kw):
        return self._replay(self.real.solve_lists, *a, **kw)


def shell_alone(g: RoverGeometry, base, step: DriveStep, ss: list[ControllerSample]) -> np.ndarray:
    """(1 or 2, n) latencies, us, of ``Controller.step`` (today's, and the baseline's if ``base``) with
    the core call replayed (``Replayed``): the shell's own cost, alternated sample by sample."""
    ctls, seqs = [Controller(g)], [ss]
    if base is not None:
        bstep = base.DriveStep(step.length, step.delta_heading, step.step_id)
        ctls.append(base.Controller(g))
        seqs.append(baseline_samples(base, ss, bstep))
    reps = []
    for c, seq in zip(ctls, seqs, strict=True):
        r = Replayed(c._solver)
        c._solver = r
        for s in seq:
            c.step(s)
        c.reset()
        r.recording = False
        reps.append(r)
    lat = np.empty((len(ctls), len(ss)))
    clock = time.perf_counter
    order = list(range(len(ctls)))
    for i in range(len(ss)):
        order.reverse()
        for j in order:
            t0 = clock()
            ctls[j].step(seqs[j][i])
            lat[j, i] = clock() - t0
    assert all(c.internal_errors == 0 for c in ctls)
    return lat * 1e6


def core_states(g: RoverGeometry, ss: list[ControllerSample]) -> list[RoverState]:
    """The one-sample states the controller hands the core, rebuilt from its telemetry (the suspension
    rates are its filtered estimates; ROVER telemetry mode records the body rates)."""
    c = Controller(g, ControllerParams(telem_mode="rover"))
    cols = records_to_columns([c.step(s).telemetry for s in ss])
    om = np.column_stack([cols[f"f_rover_{a}_rate"] for a in "xyz"])
    rho = np.column_stack([cols["bogie_l"], cols["bogie_r"]])
    rd = np.column_stack([cols["f_bogie_l_rate"], cols["f_bogie_r_rate"]])
    psi = stack_wheels(cols, "steer")
    bd, beta = cols["f_differential_rate"], cols["differential"]
    return [
        RoverState(omega=om[i], beta=beta[i], beta_dot=bd[i], rho=rho[i], rho_dot=rd[i], psi=psi[i])
        for i in range(len(ss))
    ]


def speed_ratio_cost(g: RoverGeometry) -> None:
    """Why the controller keeps a scalar twin of ``trctl.io.telemetry.speed_ratio``: its cost per cycle."""
    rng = np.random.default_rng(0)
    cmd, ref = rng.uniform(-0.2, 0.2, (2, 6))
    lc, lr = cmd.tolist(), ref.tolist()
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        speed_ratio(np.array([lc]), np.array([lr]))
    t1 = time.perf_counter()
    for _ in range(n):
        scalar_speed_ratio(lc, lr)
    t2 = time.perf_counter()
    print(f"[speed ratio, one cycle] trctl.io.telemetry.speed_ratio on (1, 6): {(t1 - t0) / n * 1e6:.1f} us; "
          f"scalar twin: {(t2 - t1) / n * 1e6:.1f} us")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=4000, help="cycles per scenario")
    ap.add_argument("--replay-n", type=int, default=20000, help="samples in the replay log")
    ap.add_argument("--rover", default="curiosity")
    ap.add_argument("--baseline", metavar="REV", help="also time the controller of git revision REV")
    args = ap.parse_args()
    g = RoverGeometry.preset(args.rover)
    la = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"rover {g.name}; {args.n} cycles per scenario; {os.cpu_count()} CPUs, load average {la}")
    print("latency in us, median / p99: Controller.step | its core call (SampleSolver.solve) | the batch")
    print("API at N = 1 (RoverState + contact_angles + wheel_rates)")
    hot = []
    for scen in ("flat straight", "arc, suspension moving", "inconsistent state (worst case)"):
        step, ss = samples(g, scen, args.n)
        lc, lk, ls, lr, lh, lhr = latencies(g, step, ss)
        (mc, pc), (mk, pk), (ms, ps), (mr, pr), (mh, ph), (mhr, phr) = (
            (float(np.median(a)), float(np.percentile(a, 99))) for a in (lc, lk, ls, lr, lh, lhr)
        )
        floor = "ok" if mc <= FLOOR_US else "MISSED"
        target = "ok" if (mc <= TARGET_US and pc <= 2 * mc) else "MISSED"
        print(f"[{scen}] step {mc:6.1f} / {pc:6.1f} | solve {mk:5.1f} / {pk:6.1f} | batch {ms:5.1f} / "
              f"{ps:6.1f}  step - solve {mc - mk:5.1f} us  (floor {FLOOR_US:.0f} us: {floor}; target "
              f"{TARGET_US:.0f} us, p99 <= 2x: {target}); reference work {mr:5.1f} / {pr:6.1f} "
              f"(p99 {pr / mr:.2f}x)")  # fmt: skip
        hot.append((scen, mh, ph, mhr, phr))
    print("the hot loop: Controller.step back to back (the reference work between); median / p99, us")
    for scen, mh, ph, mhr, phr in hot:
        target = "ok" if (mh <= TARGET_US and ph <= 2 * mh) else "MISSED"
        print(f"[{scen}] step {mh:6.1f} / {ph:6.1f} (p99 {ph / mh:.2f}x; target: {target}) | reference "
              f"work {mhr:5.1f} / {phr:6.1f} (p99 {phr / mhr:.2f}x: the machine's own jitter)")  # fmt: skip
    base = baseline_module(args.baseline) if args.baseline else None
    print("the shell alone: Controller.step with its core call replayed (results of a first pass); "
          "median / p99, us")  # fmt: skip
    for scen in ("flat straight", "arc, suspension moving", "inconsistent state (worst case)"):
        step, ss = samples(g, scen, args.n)
        lat = shell_alone(g, base, step, ss)
        row = [f"{float(np.median(a)):6.1f} / {float(np.percentile(a, 99)):6.1f}" for a in lat]
        tail = ""
        if base is not None:
            ratio = np.median(lat[0]) / np.median(lat[1])
            tail = f" | {args.baseline} {row[1]}  ratio of medians {ratio:.2f}"
        print(f"[{scen}] today {row[0]}{tail}")
    if base is not None:
        print(f"Controller.step, today's against {args.baseline}'s, alternated; median / p99, us")
        for scen in ("flat straight", "arc, suspension moving", "inconsistent state (worst case)"):
            step, ss = samples(g, scen, args.n)
            ln, lo = against_baseline(g, base, step, ss)
            (mn, pn), (mo, po) = ((float(np.median(a)), float(np.percentile(a, 99))) for a in (ln, lo))
            print(f"[{scen}] today {mn:6.1f} / {pn:6.1f} | {args.baseline} {mo:6.1f} / {po:6.1f}  "
                  f"ratio of medians {mn / mo:.2f}")  # fmt: skip
    speed_ratio_cost(g)
    cols = synthetic_sensor_log(g, n=args.replay_n, seed=0)
    replay(synthetic_sensor_log(g, n=100), g)  # warm-up
    t0 = time.perf_counter()
    r = replay(cols, g)
    t_mem = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        src, out = os.path.join(d, "s.parquet"), os.path.join(d, "t.parquet")
        write_table(src, cols, topic="sensors")
        t0 = time.perf_counter()
        rr = replay(read_table(src).columns, g)
        write_table(out, rr.columns)
        t_file = time.perf_counter() - t0
        t_cli = {}
        for ext in (".parquet", ".mcap"):  # the verb: crash journal, metadata, summary included
            t0 = time.perf_counter()
            res = CliRunner().invoke(cli_main, ["replay", src, "--out", os.path.join(d, f"c{ext}")])
            t_cli[ext] = time.perf_counter() - t0
            assert res.exit_code == 0, res.output
    n = r.n_samples
    print(f"[replay] {n} samples: in memory {n / t_mem:,.0f} samples/s (the loop alone: controller and "
          f"records into columns, {n / r.seconds:,.0f}/s); Parquet in -> Parquet out {n / t_file:,.0f} "
          f"samples/s (target 30,000: {'ok' if n / t_file >= 30000 else 'MISSED'}); "
          f"{n / t_mem / 8:,.0f}x real time at 8 Hz")  # fmt: skip
    print(f"[trctl replay] the command in-process, Parquet in -> Parquet out {n / t_cli['.parquet']:,.0f} "
          f"samples/s, -> MCAP out {n / t_cli['.mcap']:,.0f} samples/s (the crash journal, an MCAP "
          f"message per row, included)")  # fmt: skip
    la = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"load average at the end {la}")


if __name__ == "__main__":
    main()
