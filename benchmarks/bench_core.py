"""Benchmark: the numerical core (contact_angles + wheel_rates) against the C yardstick, and cold start.

Run on demand: ``python benchmarks/bench_core.py [--n 1000000] [--rounds 7] [--no-cold]``.

- **Batch**: N samples through the public ``contact_angles`` + ``wheel_rates`` (new output arrays each
  call, as a user calls them) and through the same calls with ``out=`` (outputs preallocated and
  touched once before timing, as the C yardstick times itself). When the C yardstick
  ``../shared/anchors/cref`` (relative to the repository root) is present, its ``libtrctl.so`` (built by
  its ``cref.py`` into a temporary folder, loaded through ctypes) runs on the very same samples in the
  same process; they are timed in alternation, ``--rounds`` times, and the medians (wall time,
  and this process's CPU time, which a busy machine disturbs less) and the ratio trctl / C are printed
  (> 1: trctl is faster); the yardstick's fastest build (``libtrctl_poly_w512.so``: inline polynomial
  sin/cos, 512-bit vectors) runs beside them for scale ("C fast"). The yardstick does less per sample
  (no input screening, no eta output, no above-cap candidate search, uniform scaling only), so equal
  throughput means trctl does more work per second. The largest rate difference to C is printed over
  the samples where neither scales nor fails (a check that both computed the same thing).
- **One sample**: ``SampleSolver.solve`` (the controller's core call) median and p99 over many calls,
  and the yardstick's one-sample call through ctypes.
- **Cold start**: ``import trctl`` to the first computed sample (``SampleSolver`` and the batch API at
  N = 1) in a fresh interpreter, once with an empty numba cache (the very first run after install) and
  then with that cache warm; target for the warm case < 1 s.

The machine load is printed: on a shared machine the figures vary; only the ratios measured in the same
run mean much.
"""

from __future__ import annotations

import argparse
import ctypes
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from trctl import DriveCommand, RoverGeometry, RoverState, contact_angles, planar_rates, wheel_rates  # noqa: E402
from trctl.core import frames  # noqa: E402
from trctl.core.contact import ContactAngles  # noqa: E402
from trctl.core.rates import WheelRates  # noqa: E402
from trctl.core.sample import SampleSolver  # noqa: E402

CREF = Path(__file__).resolve().parents[1] / ".." / "shared" / "anchors" / "cref"
_C_GEOM = (
    "R_w",
    "l_fd",
    "l_db",
    "l_bm",
    "l_br",
    "kappa1",
    "kappa2",
    "kappa3",
    "kappa4",
    "X_od",
    "Z_od",
    "Y_of",
    "Y_om",
    "Y_or",
)


def make_state(g: RoverGeometry, n: int, psi: np.ndarray, seed: int = 0) -> RoverState:
    rng = np.random.default_rng(seed)
    return RoverState(
        omega=rng.normal(0, 0.003, (n, 3)),
        beta=rng.uniform(-0.15, 0.15, n),
        beta_dot=rng.normal(0, 0.003, n),
        rho=rng.uniform(-0.15, 0.15, (n, 2)),
        rho_dot=rng.normal(0, 0.003, (n, 2)),
        psi=np.broadcast_to(psi, (n, 6)),
    )


def load_cref(name: str = "libtrctl.so"):
    """The yardstick's ctypes binding (``name``: one of its builds), or None where ../shared is absent."""
    if not (CREF / "cref.py").exists():
        return None
    sys.path.insert(0, str(CREF.resolve()))
    try:
        import cref  # type: ignore[import-not-found]

        return cref.CRef(name)
    except Exception as e:  # noqa: BLE001 - a missing compiler must not stop the benchmark
        print(f"C yardstick not loaded: {e}")
        return None
    finally:
        sys.path.pop(0)


def c_inputs(g: RoverGeometry, s: RoverState) -> dict[str, np.ndarray]:
    si = frames.state_in(g, s)  # the yardstick works in the internal (paper) frame
    return dict(
        wx=si.omega[:, 0],
        wy=si.omega[:, 1],
        wz=si.omega[:, 2],
        beta=si.beta,
        beta_dot=si.beta_dot,
        rho1=si.rho[:, 0],
        rho2=si.rho[:, 1],
        rho1_dot=si.rho_dot[:, 0],
        rho2_dot=si.rho_dot[:, 1],
        psi=si.psi.T,
    )


def empty_outputs(n: int) -> tuple[ContactAngles, WheelRates]:
    ca = ContactAngles(np.zeros((n, 6)), np.zeros((n, 6), dtype=bool))
    w = WheelRates(
        np.zeros((n, 6)),
        np.zeros(n),
        np.zeros(n),
        np.zeros(n),
        np.zeros(n, dtype=np.int64),
        np.zeros((n, 6), dtype=bool),
        np.zeros(n, dtype=bool),
        np.zeros(n, dtype=bool),
    )
    return ca, w


def timed(f) -> tuple[float, float]:
    """Wall time and this process's CPU time of one call (on a shared machine the CPU time varies
    less: time spent waiting for a core is not in it)."""
    t, c = time.perf_counter(), time.process_time()
    f()
    return time.perf_counter() - t, time.process_time() - c


def batch(g: RoverGeometry, label: str, cmd: DriveCommand, n: int, rounds: int, lib, fast) -> None:
    s = make_state(g, n, planar_rates(g, cmd).psi)
    ca_out, w_out = empty_outputs(n)

    def public() -> WheelRates:
        ca = contact_angles(g, s, cmd)
        return wheel_rates(g, s, ca.eta, cmd)

    def into() -> WheelRates:
        contact_angles(g, s, cmd, out=ca_out)
        return wheel_rates(g, s, ca_out.eta, cmd, out=w_out)

    ref = public()
    into()
    runs: dict[str, list[tuple[float, float]]] = {"public": [], "out=": []}
    c_args = None
    if lib is not None:
        params = {k: getattr(g, k) for k in _C_GEOM}
        c_args, keep, c_out = lib._args(
            params, c_inputs(g, s), cmd.radius, cmd.direction, cmd.cap(g.theta_dot_max)
        )
        lib.lib.trctl_batch(*c_args)  # touch the output buffers once, as the yardstick's own timer does
        runs["C"] = []
        th_c = frames.wheels_out(g, c_out["th"].T, odd=True)
        ok = ((c_out["flags"] & 0xC0) == 0) & ~ref.scaled & ~ref.fallback
        diff = float(np.abs(th_c[ok] - ref.theta_dot[ok]).max()) if ok.any() else math.nan
    fns = {"public": public, "out=": into}
    if c_args is not None:
        fns["C"] = lambda: lib.lib.trctl_batch(*c_args)
    if fast is not None:  # the yardstick's fastest build, for scale
        f_args, f_keep, _ = fast._args(
            params, c_inputs(g, s), cmd.radius, cmd.direction, cmd.cap(g.theta_dot_max)
        )
        fast.lib.trctl_batch(*f_args)
        runs["C fast"] = []
        fns["C fast"] = lambda: fast.lib.trctl_batch(*f_args)
    names = list(fns)
    for r in range(rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:  # rotate who goes first
            runs[name].append(timed(fns[name]))
    for col, what in ((0, "wall"), (1, "CPU")):
        med = {k: float(np.median([t[col] for t in v])) for k, v in runs.items()}
        line = f"[{label}] {n} samples, median {what} time of {rounds}: "
        line += ", ".join(f"{k} {n / v / 1e6:.2f} M/s ({v * 1e3:.0f} ms)" for k, v in med.items())
        if "C" in med:
            line += (
                f"; ratio trctl / C: public {med['C'] / med['public']:.2f}, out= {med['C'] / med['out=']:.2f}"
            )
        if "C fast" in med:
            line += f"; out= / C fast {med['C fast'] / med['out=']:.2f}"
        print(line)
    if c_args is not None:
        print(f"[{label}] max |theta_dot - C| {diff:.1e} rad/s over {int(ok.sum())} samples (neither scales)")


def one_sample(g: RoverGeometry, lib, calls: int) -> None:
    cmd = DriveCommand(5.0, 1)
    solver = SampleSolver(g)
    rng = np.random.default_rng(3)
    psi = planar_rates(g, cmd).psi
    ins = [
        (
            [*rng.normal(0, 0.003, 3)],
            float(rng.uniform(-0.1, 0.1)),
            float(rng.normal(0, 0.003)),
            [*rng.uniform(-0.1, 0.1, 2)],
            [*rng.normal(0, 0.003, 2)],
            psi,
            np.zeros(6),
        )
        for _ in range(64)
    ]
    for a in ins:
        solver.solve(cmd, *a)
    t = np.empty(calls)
    pc = time.perf_counter
    for i in range(calls):
        a = ins[i % 64]
        t0 = pc()
        solver.solve(cmd, *a)
        t[i] = pc() - t0
    med, p99 = np.median(t) * 1e6, np.percentile(t, 99) * 1e6
    line = f"[one sample] SampleSolver.solve (arc r=5 m): median {med:.2f} us, p99 {p99:.2f} us"
    line += " (target <= 10 us)"
    if lib is not None:
        s1 = make_state(g, 1, psi)
        params = {k: getattr(g, k) for k in _C_GEOM}
        args, keep, out = lib._args(params, c_inputs(g, s1), cmd.radius, cmd.direction, g.theta_dot_max)
        f = lib.lib.trctl_batch
        ts = []
        for _ in range(2000):
            t0 = pc()
            f(*args)
            ts.append(pc() - t0)
        lib.lib.trctl_time_single.restype = ctypes.c_double
        ns = lib.lib.trctl_time_single(*args[:4], ctypes.c_long(100000)) / 100000
        line += f"; C yardstick {ns / 1e3:.2f} us in C, {np.median(ts) * 1e6:.2f} us through ctypes"
    print(line)


COLD = """
import time
t0, c0 = time.perf_counter(), time.process_time()
import numpy as np
import trctl
from trctl import DriveCommand, RoverGeometry, RoverState, contact_angles, wheel_rates
from trctl.core.sample import SampleSolver
t1, c1 = time.perf_counter(), time.process_time()
g = RoverGeometry.preset("curiosity")
cmd = DriveCommand(5.0, 1)
z = np.zeros(6)
r = SampleSolver(g).solve(cmd, [0.0, 0.01, 0.0], 0.02, 0.0, [0.01, -0.01], [0.0, 0.0], z, z)
t2, c2 = time.perf_counter(), time.process_time()
s = RoverState(beta=0.02)
w = wheel_rates(g, s, contact_angles(g, s, cmd).eta, cmd)
t3, c3 = time.perf_counter(), time.process_time()
assert np.isfinite(r.theta_dot).all() and np.isfinite(w.theta_dot).all()
print(t1 - t0, t2 - t0, t3 - t0, c1 - c0, c2 - c0, c3 - c0)
"""


def cold_start() -> None:
    """Fresh interpreters with their own numba cache folder: empty on the first run, warm after."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("first run (empty numba cache)", "warm numba cache", "warm numba cache"):
            out = subprocess.run(
                [sys.executable, "-c", COLD], env=env, capture_output=True, text=True, check=True
            )
            imp, solve, bat, cimp, csolve, cbat = (float(x) for x in out.stdout.split())
            print(
                f"[cold start] {label}: import trctl {imp:.2f} s, first SampleSolver sample at {solve:.2f} s,"
                f" first batch sample at {bat:.2f} s wall (CPU {cimp:.2f} / {csolve:.2f} / {cbat:.2f} s);"
                " warm target < 1 s"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--calls", type=int, default=20000, help="one-sample calls timed")
    ap.add_argument("--rover", default="curiosity")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-start subprocesses")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    lib = load_cref()
    print(f"C yardstick: {lib.info}" if lib is not None else f"C yardstick: not found at {CREF}")
    fast = load_cref("libtrctl_poly_w512.so") if lib is not None else None
    if fast is not None:
        print(f"C fast build (for scale): {fast.info}")
    g = RoverGeometry.preset(args.rover)
    for label, cmd in (("straight", DriveCommand(math.inf, 1)), ("arc r=5 m", DriveCommand(5.0, 1))):
        batch(g, label, cmd, args.n, args.rounds, lib, fast)
    one_sample(g, lib, args.calls)
    if not args.no_cold:
        cold_start()
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
