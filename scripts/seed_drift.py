"""Is the sweep's period-k attractor at a point near a period-k orbit, or a slow drift?

    python scripts/seed_drift.py [--zeta0 0.05] [--p 3] [--s 3.0] [--period 2] [--iterates 120000]

Runs the study's sweep (static state, s-grid 0.05 from 0.05, refined) up to s and takes its
record there, as the orbits stage's seeds do (:func:`pipeline.stages.orbits.cell_seeds`). Prints
how far the record is from repeating with the period (max-norm of P^k(z) - z in solver
coordinates, along the record: a sweep converged to an orbit contracts towards it), the residual
after each Jacobian of the seed's trust-region Newton solve (:func:`rotorkernel.newton.solve_fixed_point`
from the record's last point, at most 12 iterations, no slow-iteration limit), the multipliers
where it ended, and ``--iterates`` further iterates of P^k from the record's last point: the
step size and the distance from the start along them.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rotorkernel import ModelParams, static_state, sweep
from rotorkernel.newton import solve_fixed_point
from rotorkernel.orbits import ORBIT_TOLERANCE, outside_wall
from rotorkernel.seeds import SEED_NEWTON_ITERATIONS
from rotorkernel.shooting import RotorMap, to_solver


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--zeta0", type=float, default=0.05)
    ap.add_argument("--p", type=float, default=3.0)
    ap.add_argument("--s", type=float, default=3.0)
    ap.add_argument("--period", type=int, default=2)
    ap.add_argument("--iterates", type=int, default=120000)
    args = ap.parse_args()
    k, params = args.period, ModelParams()
    t0 = time.perf_counter()
    grid = np.round(np.arange(0.05, args.s + 1e-9, 0.05), 2)
    res = sweep(static_state(), grid, args.zeta0, args.p, params, transient_revs=1000, record_revs=100,
                lyapunov=False, max_steps_per_rev=76800, after_divergence="continue")
    n = int(res.steps_per_rev[-1])
    z = to_solver(res.section[-1])
    d = np.max(np.abs(z[k:] - z[:-k]), axis=1)
    print(f"sweep to s = {args.s}: {time.perf_counter() - t0:.1f} s, {n} steps per revolution")
    print(f"record: |P^{k}(z) - z| over its first 10 points {d[:10].mean():.2e}, over its last 10 {d[-10:].mean():.2e}"
          f" (min {d.min():.2e}, max {d.max():.2e})")
    rotor = RotorMap(args.zeta0, args.p, params, n)
    residuals = []

    def evaluate(x, s, period, jacobian):
        out = rotor.evaluate(x, s, period, jacobian)
        if jacobian and out is not None:
            residuals.append(float(np.max(np.abs(out[0] - x))))
        return out

    sol = solve_fixed_point(evaluate, z[-1], args.s, period=k, tolerance=ORBIT_TOLERANCE, admissible=outside_wall,
                            max_iterations=SEED_NEWTON_ITERATIONS)
    print(f"Newton from the record's last point: {sol.reason}, residual after each Jacobian: "
          + " ".join(f"{r:.1e}" for r in residuals))
    print(f"  moved {np.max(np.abs(sol.x - z[-1])):.2e} from the start; |mu| there: "
          + ", ".join(f"{abs(m):.6f}" for m in sorted(np.linalg.eigvals(sol.jacobian), key=abs, reverse=True)[:4]))
    x, path = z[-1].copy(), [z[-1].copy()]
    for _ in range(args.iterates):
        x = rotor.evaluate(x, args.s, k, False)[0]
        path.append(x)
    path = np.array(path)
    steps = np.max(np.abs(np.diff(path, axis=0)), axis=1)
    away = np.max(np.abs(path - path[0]), axis=1)
    marks = np.linspace(0, args.iterates, 7).astype(int)
    print(f"{args.iterates} iterates of P^{k} ({args.iterates * k} revolutions): step size from {steps.min():.2e} "
          f"to {steps.max():.2e}; distance from the start at iterate "
          + ", ".join(f"{m}: {away[m]:.3f}" for m in marks)
          + f"; components' spans {np.array2string(np.ptp(path, axis=0), precision=3)}")
    print(f"total {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
