"""Is there a period-2 orbit inside the 2-band torus at (zeta0 0.05, p 1, s 4.4)?

    python scripts/torus_period2.py [--zeta0 0.05] [--p 1] [--s 4.4] [--record 400]

Runs the study's sweep (static state, s-grid 0.05 from 0.05, refined) up to s,
records ``--record`` revolutions there, splits the section into its two bands
(even and odd revolutions), and starts the period-2 Newton solve
(:func:`rotorkernel.orbits.periodic_orbit`, wall excluded) from each band's
centre and from 4 section points of each band. Prints each solve's status,
residual, steps per revolution, eps and multipliers, and where the orbit lies
relative to its band (distance to the band centre against the band's half-widths),
and compares the even and odd revolutions angle by angle (:func:`strands`).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rotorkernel import ModelParams, static_state, sweep
from rotorkernel.orbits import periodic_orbit
from rotorkernel.params import IEPS, IX0, IX2, IY0, IY2

POS = [IX0, IY0, IX2, IY2]


def strands(sec: np.ndarray, bins: int = 24) -> None:
    """Even against odd revolutions around the section's centre in (x2, y2), angle by angle.

    Two bands around the two points of a period-2 orbit have separate centres;
    one curve wound twice round one centre (a doubled torus) has the even and
    odd points on an inner and an outer strand: their radii differ with one
    sign at every angle, by more than each strand's own spread.
    """
    c = sec[:, [IX2, IY2]].mean(axis=0)
    d = sec[:, [IX2, IY2]] - c
    r, th = np.hypot(d[:, 0], d[:, 1]), np.arctan2(d[:, 1], d[:, 0])
    k = np.minimum(((th + np.pi) / (2 * np.pi) * bins).astype(int), bins - 1)
    parity = np.arange(len(sec)) % 2
    rows = []
    for b in range(bins):
        ev, od = r[(k == b) & (parity == 0)], r[(k == b) & (parity == 1)]
        if len(ev) and len(od):
            rows.append((ev.mean() - od.mean(), max(np.ptp(ev), np.ptp(od))))
    gap = np.array(rows)
    turn = np.angle(np.exp(1j * np.diff(th))) / (2 * np.pi)
    print(f"rotation number about the centre (mean turn per revolution / 2 pi): {np.mean(np.abs(turn)):.4f}"
          f" (turns all of one sign: {bool(np.all(turn > 0) or np.all(turn < 0))})")
    print(f"centres even {sec[0::2][:, [IX2, IY2]].mean(axis=0)} odd {sec[1::2][:, [IX2, IY2]].mean(axis=0)}")
    print(f"strands over {len(rows)} angle bins: r_even - r_odd from {gap[:, 0].min():+.4f} to "
          f"{gap[:, 0].max():+.4f}; largest spread within a strand and bin {gap[:, 1].max():.4f}; "
          f"one sign at every angle: {bool(np.all(gap[:, 0] > 0) or np.all(gap[:, 0] < 0))}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--zeta0", type=float, default=0.05)
    ap.add_argument("--p", type=float, default=1.0)
    ap.add_argument("--s", type=float, default=4.4)
    ap.add_argument("--record", type=int, default=400)
    ap.add_argument("--max-steps", type=int, default=4800, help="largest refinement level of the solves")
    args = ap.parse_args()
    t0 = time.perf_counter()
    grid = np.round(np.arange(0.05, args.s + 1e-9, 0.05), 2)
    res = sweep(static_state(), grid, args.zeta0, args.p, ModelParams(), transient_revs=1000,
                record_revs=args.record, lyapunov=False, max_steps_per_rev=76800, after_divergence="continue")
    sec = res.section[-1]
    print(f"sweep to s = {args.s}: {time.perf_counter() - t0:.1f} s, steps/rev {res.steps_per_rev[-1]}, "
          f"converged {bool(res.converged[-1])}")
    strands(sec)
    for band in (0, 1):
        pts = sec[band::2]
        centre = pts.mean(axis=0)
        radius = np.max(np.abs(pts[:, POS] - centre[POS]), axis=0)
        print(f"band {band}: {len(pts)} points, centre x2 {centre[IX2]:+.4f} y2 {centre[IY2]:+.4f} "
              f"eps {centre[IEPS]:.4f}, half-widths x0 y0 x2 y2 {np.array2string(radius, precision=4)}, "
              f"span x2 {np.ptp(pts[:, IX2]):.4f}")
        guesses = [("centre", centre)] + [(f"point {k}", pts[k]) for k in range(0, len(pts), len(pts) // 4)][:4]
        for name, g in guesses:
            t1 = time.perf_counter()
            o = periodic_orbit(g, args.s, args.zeta0, args.p, ModelParams(), period=2,
                               max_steps_per_rev=args.max_steps)
            mu = ", ".join(f"{abs(m):.3f}" for m in o.multipliers[:4])
            d = np.max(np.abs(o.state[POS] - centre[POS]))
            print(f"  from {name:>9}: {o.status:<17} min period {o.minimal_period} residual {o.residual:.1e} n {o.steps_per_rev:<5} "
                  f"eps {o.state[IEPS]:.4f} |mu| {mu}  dist to centre {d:.4f}  ({time.perf_counter() - t1:.1f} s)")
            if o.minimal_period == 1 and o.status == "lower-period":
                one = periodic_orbit(o.state, args.s, args.zeta0, args.p, ModelParams())
                args_deg = np.degrees(np.angle(one.multipliers[:2]))
                print(f"    the period-1 orbit: {one.status}, |mu| {abs(one.multipliers[0]):.4f}, "
                      f"arg mu {args_deg[0]:+.1f} / {args_deg[1]:+.1f} deg")
            if o.converged:
                print(f"    multipliers: {np.array2string(o.multipliers[:4], precision=4)}")


if __name__ == "__main__":
    main()
