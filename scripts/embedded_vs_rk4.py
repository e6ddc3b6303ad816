"""Cost of an embedded error-controlled Runge-Kutta scheme against fixed-step RK4 at equal accuracy.

    python scripts/embedded_vs_rk4.py

For a few states of the published study it integrates one revolution from
tau = 0 with the kernel's RK4 at 600 and 1200 steps and with scipy's embedded
Dormand-Prince 5(4) (RK45) at several tolerances (the revolution end is hit
exactly, as a section needs), measures each run's error against a DOP853
reference at rtol 1e-13, and prints right-hand-side evaluations per revolution
(the machine-independent cost; RK4 takes 4 per step). Then the same for the
whole 1100-revolution run of a near-wall transient that diverges at 600 steps.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from rotorkernel import ModelParams, sweep, trajectory
from rotorkernel.bench import rhs_array
from rotorkernel.model import N_COEF, coefficients, model_array, power_mode

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "rotorkernel"))
from reference import integrate_reference  # noqa: E402
from test_refine import START_345  # noqa: E402

PARAMS = ModelParams()
OFF_WALL = np.array([0.0, 0.0, -0.42, 0.0, 0.3, 0.0, -1.4, 0.0, 0.5, 0.8])
POS = [0, 2, 4, 6, 8]  # x0, y0, x2, y2, eps: what the refinement's error check compares


def embedded(u0, s, zeta0, p, revs, tol):
    """solve_ivp RK45 over ``revs`` revolutions; returns (states at each revolution end, evaluations)."""
    c = np.empty(N_COEF)
    coefficients(model_array(PARAMS), s, zeta0, p, c)
    mode = power_mode(p)

    def f(tau, u):
        return rhs_array(tau, u, c, PARAMS.b, p, mode)

    sol = solve_ivp(f, (0.0, 2 * math.pi * revs), u0, method="RK45", rtol=tol, atol=tol,
                    t_eval=2 * math.pi * np.arange(1, revs + 1))
    return sol.y.T, sol.nfev


def one_revolution(label, u0, s, zeta0, p):
    ref = integrate_reference(u0, s, zeta0, p, PARAMS, 1, rtol=1e-13, atol=1e-14)[-1]
    print(f"{label}: one revolution, error on x0, y0, x2, y2, eps against DOP853 at 1e-13")
    for n in (600, 1200):
        end = trajectory(u0, s, zeta0, p, PARAMS, steps_per_rev=n, revs=1).states[-1]
        print(f"  RK4 {n:5d} steps: {4 * n:6d} evaluations, error {np.max(np.abs(end - ref)[POS]):.1e}")
    for tol in (1e-6, 1e-7, 1e-8, 1e-9):
        ys, nfev = embedded(u0, s, zeta0, p, 1, tol)
        print(f"  RK45 tol {tol:.0e}: {nfev:6d} evaluations, error {np.max(np.abs(ys[-1] - ref)[POS]):.1e}")


def main() -> int:
    attractor = sweep(OFF_WALL, [2.35], 0.05, 3.0, PARAMS, transient_revs=200, record_revs=1,
                      lyapunov=False).final_state[0]
    one_revolution("zeta0=0.05 p=3 s=2.35 (on its attractor)", attractor, 2.35, 0.05, 3.0)
    one_revolution("zeta0=0.01 p=0.5 s=3.45 (near-wall start state)", START_345, 3.45, 0.01, 0.5)
    revs = 1100
    fine = sweep(START_345, [3.45], 0.01, 0.5, PARAMS, steps_per_rev=4800, transient_revs=revs - 1,
                 record_revs=1, lyapunov=False)
    print(f"zeta0=0.01 p=0.5 s=3.45, {revs} revolutions from the near-wall start state "
          f"(error: final x0, y0, x2, y2, eps against RK4 at 4800 steps)")
    for n in (600, 1200):
        r = sweep(START_345, [3.45], 0.01, 0.5, PARAMS, steps_per_rev=n, transient_revs=revs - 1,
                  record_revs=1, lyapunov=False)
        err = np.max(np.abs(r.final_state[0] - fine.final_state[0])[POS])
        print(f"  RK4 {n:5d} steps: {4 * n * revs:9d} evaluations, status {r.status[0]}, error {err:.1e}")
    for tol in (1e-7, 1e-8):
        ys, nfev = embedded(START_345, 3.45, 0.01, 0.5, revs, tol)
        err = np.max(np.abs(ys[-1] - fine.final_state[0])[POS])
        print(f"  RK45 tol {tol:.0e}: {nfev:9d} evaluations, error {err:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
