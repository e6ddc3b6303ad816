"""Benchmark of the RK4 kernel: ``python -m rotorkernel.bench [--revs N] [--repeats K]``.

Prints, for each damping exponent p, the median time per RK4 step of one
trajectory (the scalar kernel), in the same run the time per trajectory-step of
ensembles of M = 8, 16, 32 and 64 trajectories in SIMD lanes
(:func:`rotorkernel.ensemble.ensemble`) with their speed-up over the scalar
figure, and the cost per revolution of the same right-hand side integrated by
scipy's ``solve_ivp`` (RK45, rtol 1e-8). Also the first-call time of the kernels
(compiling from scratch in a fresh process, and loading them from numba's
on-disk cache); ``--asm`` counts the zmm (512-bit) instructions of the lane kernels.

Times are CPU time of the calling thread (``time.thread_time``), so a machine
shared with other work inflates them less than wall time would; the kernels run
in that thread.

scipy is needed only here (``pip install rotorpipe[bench]``).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from numba import njit

from .ensemble import ensemble
from .integrate import sweep
from .model import N_COEF, coefficients, model_array, power_mode, rhs
from .params import N_STATE, ModelParams, static_state
from .revolution import load_state, store_state

#: Exponents timed: the four of the published study (closed forms) and one general p.
BENCH_P = (0.5, 1.0, 2.0, 3.0, 1.7)
#: Speed ratio and suspension damping of the timed runs (a quasi-periodic region).
BENCH_S = 2.0
BENCH_ZETA0 = 0.05
#: The comparison: scipy's default explicit method at rtol 1e-8 (a typical "accurate" setting);
#: atol 1e-10 is below every state component's size, so rtol governs the step.
SCIPY_METHOD, SCIPY_RTOL, SCIPY_ATOL = "RK45", 1e-8, 1e-10
#: Ensemble sizes timed (the issue's target is set for M >= 16).
BENCH_M = (8, 16, 32, 64)
#: Spread of the ensemble's starting states around the warmed-up state, and the RNG seed.
ENSEMBLE_SPREAD, ENSEMBLE_SEED = 1e-3, 20261214


@njit(cache=True, nogil=True, error_model="numpy")
def rhs_array(tau, u, c, b, p, mode):
    """The kernel's right-hand side on an array, as a callable for scipy."""
    k = rhs(load_state(u), b * math.cos(tau), b * math.sin(tau), c, p, mode)
    out = np.empty(N_STATE)
    store_state(k, out)
    return out


def ns_per_step(p: float, revs: int, repeats: int, steps_per_rev: int = 600) -> float:
    """Median ns per RK4 step of one trajectory over ``revs`` revolutions."""
    u0 = static_state()
    warm = sweep(u0, [BENCH_S], BENCH_ZETA0, p, transient_revs=50, record_revs=1, lyapunov=False)
    times = []
    for _ in range(repeats):
        t0 = time.thread_time()
        sweep(warm.final_state[0], [BENCH_S], BENCH_ZETA0, p, steps_per_rev=steps_per_rev,
              transient_revs=revs - 1, record_revs=1, lyapunov=False)
        times.append(time.thread_time() - t0)
    return statistics.median(times) / (revs * steps_per_rev) * 1e9


def ensemble_ns_per_step(p: float, m: int, revs: int, repeats: int, steps_per_rev: int = 600) -> float:
    """Median ns per trajectory-step of an ensemble of ``m`` lanes over ``revs`` revolutions.

    The steps counted are those :func:`ensemble` reports (record, transient and
    its one-revolution error estimate at n and 2n); no refinement level is allowed.
    """
    warm = sweep(static_state(), [BENCH_S], BENCH_ZETA0, p, transient_revs=50, record_revs=1,
                 lyapunov=False).final_state[0]
    rng = np.random.default_rng(ENSEMBLE_SEED)
    u0s = warm + ENSEMBLE_SPREAD * rng.standard_normal((m, warm.size))
    u0s[:, 8] = warm[8]
    kw = dict(steps_per_rev=steps_per_rev, transient_revs=revs - 1, record_revs=1, lyapunov=False,
              max_steps_per_rev=steps_per_rev)
    ensemble(u0s, BENCH_S, BENCH_ZETA0, p, **{**kw, "transient_revs": 0})
    times = []
    for _ in range(repeats):
        t0 = time.thread_time()
        res = ensemble(u0s, BENCH_S, BENCH_ZETA0, p, **kw)
        times.append(time.thread_time() - t0)
    return statistics.median(times) / res.steps * 1e9


def scipy_seconds_per_rev(p: float, revs: int = 3, repeats: int = 3) -> float:
    """Median seconds per revolution of the same right-hand side under solve_ivp."""
    from scipy.integrate import solve_ivp

    params = ModelParams()
    c = np.empty(N_COEF)
    coefficients(model_array(params), BENCH_S, BENCH_ZETA0, p, c)
    mode = power_mode(p)
    u0 = sweep(static_state(), [BENCH_S], BENCH_ZETA0, p, transient_revs=50, record_revs=1,
               lyapunov=False).final_state[0]

    def f(tau, u):
        return rhs_array(tau, u, c, params.b, p, mode)

    f(0.0, u0)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = solve_ivp(f, (0.0, 2 * math.pi * revs), u0, method=SCIPY_METHOD,
                        rtol=SCIPY_RTOL, atol=SCIPY_ATOL)
        times.append(time.perf_counter() - t0)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed at p={p}: {sol.message}")
    return statistics.median(times) / revs


_FIRST_CALL = (
    "import time; t=time.perf_counter(); from rotorkernel import sweep, static_state; "
    "sweep(static_state(), [1.0], 0.05, 3.0, transient_revs=1, record_revs=1); "
    "print(time.perf_counter()-t)"
)


def first_call_seconds(cache_dir: str) -> float:
    """Seconds for import + first sweep in a fresh process using ``cache_dir`` as numba's cache."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True,
                         capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


_ASM = (
    "import re, numpy as np; from rotorkernel.lanes import lane_kernel_damped; "
    "from rotorkernel.model import power_mode; import sys; p = float(sys.argv[1]); "
    "k = lane_kernel_damped(power_mode(p)); u = np.full((10, 8), 0.5); a = np.ones(8, np.bool_); "
    "k(u, a, 1, 4, np.zeros(9), np.zeros(9), np.full(8, 0.1), np.full(8, 0.1), p); "
    "asm = list(k.inspect_asm().values())[0]; "
    "print(sum(bool(re.search(r'zmm', l)) for l in asm.splitlines()), "
    "sum(bool(re.search(r'ymm', l)) for l in asm.splitlines()), "
    "sum(bool(re.search(r'\\bv\\w+sd\\b', l)) for l in asm.splitlines()))"
)


def asm_counts(p: float, cache_dir: str) -> tuple[int, int, int]:
    """(zmm, ymm, scalar-double) instruction lines of the lane kernel for ``p``, compiled afresh."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _ASM, str(p)], env=env, check=True,
                         capture_output=True, text=True)
    zmm, ymm, sd = out.stdout.split()
    return int(zmm), int(ymm), int(sd)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rotorkernel.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=int, default=200, help="revolutions per timed run (600 steps each)")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per p; the median is reported")
    ap.add_argument("--no-compile", action="store_true", help="skip the first-call (compile) measurement")
    ap.add_argument("--no-scipy", action="store_true", help="skip the scipy comparison")
    ap.add_argument("--asm", action="store_true", help="count zmm instructions of the lane kernels")
    args = ap.parse_args(argv)

    if not args.no_compile:
        with tempfile.TemporaryDirectory() as d:
            cold = first_call_seconds(d)
            warm = first_call_seconds(d)
        print(f"first call (import + compile, empty cache): {cold:6.2f} s")
        print(f"first call (import + load from cache):      {warm:6.2f} s")
    print(f"s = {BENCH_S}, zeta0 = {BENCH_ZETA0}, 600 steps/rev, {args.revs} revs x {args.repeats} repeats")
    lanes = " ".join(f"{f'M={m} ns':>9} {'x':>5}" for m in BENCH_M)
    print(f"{'p':>5} {'ns/step':>9} {lanes} {'scipy ms/rev':>13} {'speed-up':>9}")
    for p in BENCH_P:
        ns = ns_per_step(p, args.revs, args.repeats)
        ens = [ensemble_ns_per_step(p, m, args.revs, args.repeats) for m in BENCH_M]
        cols = " ".join(f"{e:9.1f} {ns / e:4.1f}x" for e in ens)
        label = f"{p:g}" + ("" if power_mode(p) else "*")
        rev = ns * 600 * 1e-9
        sp = math.nan if args.no_scipy else scipy_seconds_per_rev(p)
        print(f"{label:>5} {ns:9.1f} {cols} {sp * 1e3:13.2f} {sp / rev:9.0f}x", flush=True)
    print("* general |v|**p path (no closed form); x: speed-up of the ensemble over the scalar kernel")
    if args.asm:
        with tempfile.TemporaryDirectory() as d:
            for p in BENCH_P:
                print(f"lane kernel p = {p:g}: zmm / ymm / scalar-double instruction lines = %d / %d / %d"
                      % asm_counts(p, d))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
