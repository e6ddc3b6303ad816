"""Locate the Neimark-Sacker point of p = 0.5 at zeta0 = 0.139 with the s-continuation's own locator.

Usage: python scripts/chart_point_check.py STORE (a paper + orbits store)

The stored period-1 orbit of (zeta0 0.1, p 0.5) nearest s = 3 is carried to zeta0 = 0.139 by Newton
at fixed s (steps of 0.005 in zeta0, 4800 steps per revolution), then continued downward in s with
``rotorkernel.branches.continue_orbit``, whose bifurcations are located by
``rotorkernel.bifurcations.locate`` (bisection in arclength on the branch), not by the chart's
curve code. The chart's curve gives s = 2.847 there (results/orbits/stability_chart_paper.json).
"""

from __future__ import annotations

import sys
import time

import numpy as np
import zarr

from rotorkernel import ModelParams
from rotorkernel.branch_data import ContinuationSettings
from rotorkernel.branches import continue_orbit
from rotorkernel.newton import solve_fixed_point
from rotorkernel.orbits import outside_wall
from rotorkernel.shooting import RotorMap, to_solver, to_state

#: The cell the orbit comes from, the line it is carried to, the step count and the s it starts at.
FROM_ZETA0, ZETA0, P, STEPS_PER_REV, S_START, S_MIN = 0.1, 0.139, 0.5, 4800, 3.0, 2.6


def main() -> None:
    root = zarr.open_group(sys.argv[1], mode="r", zarr_format=3, use_consolidated=False)
    iz, ip = list(root["zeta0"][...]).index(FROM_ZETA0), list(root["p"][...]).index(P)
    params = ModelParams(**root.attrs["rotorpipe"]["study"]["model"])
    g = root["orbits"]
    ps = g["point_s"][iz, ip, 0]
    near = int(np.nanargmin(np.abs(ps - S_START)))
    z, s = to_solver(g["point_state"][iz, ip, 0, near]), float(ps[near])
    for z0 in np.linspace(FROM_ZETA0, ZETA0, 9)[1:]:
        sol = solve_fixed_point(RotorMap(float(z0), P, params, STEPS_PER_REV).evaluate, z, s, admissible=outside_wall)
        assert sol.converged, f"lost the orbit at zeta0 = {z0:g}"
        z = sol.x
    t0 = time.perf_counter()
    ob = continue_orbit(to_state(z), s, -1, ZETA0, P, params, settings=ContinuationSettings(s_min=S_MIN, s_max=s),
                        steps_per_rev=STEPS_PER_REV, max_steps_per_rev=STEPS_PER_REV)
    for b in ob.branch.bifurcations:
        print(f"zeta0 {ZETA0:g}, p {P:g}: {b.type} at s = {b.s:.4f}, bracket [{b.bracket[0]:.4f}, {b.bracket[1]:.4f}], "
              f"rotation number {b.rotation_number:.4f}")
    print(f"branch from s = {s:.4f} down to {S_MIN:g}: stop {ob.branch.stop}, stable "
          f"{[tuple(round(x, 4) for x in iv) for iv in ob.branch.stable_intervals()]}, {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
