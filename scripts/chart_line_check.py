"""Check the stability chart along one line zeta0 = Z at one p, independently of the curve code.

Usage: python scripts/chart_line_check.py STORE --zeta0-from Z0 --zeta0 Z --p P --s S0 S1 [S2 ...]

The period-1 orbit of the stored cell (Z0, P) nearest s = S0 is carried to zeta0 = Z at s = S0 by
natural continuation (Newton at zeta0 steps of 0.005), then along s through S1, S2, ... (steps of
at most 0.05); at each listed s the orbit is solved with ``periodic_orbit`` (its n/2n step check)
and its largest |mu| and stability printed. A stable stretch of the chart at Z should show here.
"""

from __future__ import annotations

import argparse

import numpy as np
import zarr

from rotorkernel import ModelParams, periodic_orbit
from rotorkernel.newton import solve_fixed_point
from rotorkernel.orbits import outside_wall
from rotorkernel.shooting import RotorMap, to_solver, to_state

#: Natural-continuation steps in zeta0 and in s of the carried orbit.
DZ, DS = 0.005, 0.05


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("store")
    ap.add_argument("--zeta0-from", type=float, required=True)
    ap.add_argument("--zeta0", type=float, required=True)
    ap.add_argument("--p", type=float, required=True)
    ap.add_argument("--s", type=float, nargs="+", required=True)
    ap.add_argument("--steps-per-rev", type=int, default=4800)
    ap.add_argument("--max-steps-per-rev", type=int, default=9600)
    args = ap.parse_args()
    root = zarr.open_group(args.store, mode="r", zarr_format=3, use_consolidated=False)
    zeta0, p = list(root["zeta0"][...]), list(root["p"][...])
    iz, ip = zeta0.index(args.zeta0_from), p.index(args.p)
    g = root["orbits"]
    ps = g["point_s"][iz, ip, 0]
    z = to_solver(g["point_state"][iz, ip, 0, int(np.nanargmin(np.abs(ps - args.s[0])))])
    params = ModelParams(**root.attrs["rotorpipe"]["study"]["model"])
    s = args.s[0]
    for z0 in np.linspace(args.zeta0_from, args.zeta0, int(np.ceil(abs(args.zeta0 - args.zeta0_from) / DZ)) + 1)[1:]:
        sol = solve_fixed_point(RotorMap(float(z0), args.p, params, args.steps_per_rev).evaluate, z, s,
                                admissible=outside_wall)
        assert sol.converged, f"lost the orbit at zeta0 = {z0:g}"
        z = sol.x
    rotor = RotorMap(args.zeta0, args.p, params, args.steps_per_rev)
    for target in args.s:
        for s_step in np.linspace(s, target, int(np.ceil(abs(target - s) / DS)) + 1)[1:]:
            sol = solve_fixed_point(rotor.evaluate, z, float(s_step), admissible=outside_wall)
            assert sol.converged, f"lost the orbit at s = {s_step:g}"
            z, s = sol.x, float(s_step)
        orbit = periodic_orbit(to_state(z), target, args.zeta0, args.p, params, steps_per_rev=args.steps_per_rev,
                               max_steps_per_rev=args.max_steps_per_rev)
        print(f"zeta0 {args.zeta0:g}, p {args.p:g}, s {target:.3f}: max|mu| {orbit.max_abs_multiplier:.4f} "
              f"({'stable' if orbit.stable else 'unstable'}), {orbit.status} at {orbit.steps_per_rev} steps",
              flush=True)


if __name__ == "__main__":
    main()
