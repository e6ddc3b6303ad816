"""Benchmark of the RK4 kernel: ``python -m rotorkernel.bench [--revs N] [--repeats K]``.

Prints, for each damping exponent p, the median wall time per RK4 step of one
trajectory, and in the same run the cost per revolution of the same right-hand
side integrated by scipy's ``solve_ivp`` (RK45, rtol 1e-8), with the speed-up.
Also the first-call time of the kernels (compiling from scratch in a fresh
process, and loading them from numba's on-disk cache).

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
        t0 = time.perf_counter()
        sweep(warm.final_state[0], [BENCH_S], BENCH_ZETA0, p, steps_per_rev=steps_per_rev,
              transient_revs=revs - 1, record_revs=1, lyapunov=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) / (revs * steps_per_rev) * 1e9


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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rotorkernel.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=int, default=200, help="revolutions per timed run (600 steps each)")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per p; the median is reported")
    ap.add_argument("--no-compile", action="store_true", help="skip the first-call (compile) measurement")
    args = ap.parse_args(argv)

    if not args.no_compile:
        with tempfile.TemporaryDirectory() as d:
            cold = first_call_seconds(d)
            warm = first_call_seconds(d)
        print(f"first call (import + compile, empty cache): {cold:6.2f} s")
        print(f"first call (import + load from cache):      {warm:6.2f} s")
    print(f"s = {BENCH_S}, zeta0 = {BENCH_ZETA0}, 600 steps/rev, {args.revs} revs x {args.repeats} repeats")
    print(f"{'p':>5} {'ns/step':>9} {'us/rev':>9} {'scipy ms/rev':>13} {'speed-up':>9}")
    for p in BENCH_P:
        ns = ns_per_step(p, args.revs, args.repeats)
        sp = scipy_seconds_per_rev(p)
        rev = ns * 600 * 1e-9
        label = f"{p:g}" + ("" if power_mode(p) else "*")
        print(f"{label:>5} {ns:9.1f} {rev * 1e6:9.1f} {sp * 1e3:13.2f} {sp / rev:9.0f}x")
    print("* general |v|**p path (no closed form)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
