"""Period-1 branches and the period-2 branches of their doublings in every cell of the paper's grid.

    python scripts/orbit_branches.py [--processes 1] [--out results/orbits] [--cells 0.05:0.5,0.05:1]

For each cell (zeta0, p) of zeta0 in {0.01, 0.02, 0.05, 0.1, 0.2} x p in {0.5, 1, 2, 3}:
the cell's first orbit from the study's sweep (static state, refined), the
period-1 branch continued up to s = 6, and the period-2 branch of each period
doubling (:func:`rotorkernel.branches.cell_branches`). Prints the bifurcation
table (s, type, period, critical multiplier, rotation number), the stable
stretches of every branch, how many branch points passed the n/2n step check,
and the wall time per cell and in all; writes ``bifurcations_paper.json`` and
``bifurcations_paper.txt`` under ``--out``. One cell per process, no dask.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time
from pathlib import Path

from rotorkernel.branches import bifurcation_rows, cell_branches

ZETA0S = (0.01, 0.02, 0.05, 0.1, 0.2)
PS = (0.5, 1.0, 2.0, 3.0)


def run_cell(cell: tuple[float, float]) -> dict:
    """The branches of one cell as plain data, with its wall time."""
    zeta0, p = cell
    t0 = time.perf_counter()
    branches = cell_branches(zeta0, p)
    summary = [{"period": ob.period, "steps_per_rev": ob.steps_per_rev, "stop": ob.branch.stop,
                "points": len(ob.branch.points), "converged_points": int(ob.converged.sum()),
                "s_first": ob.branch.points[0].s, "stable": [list(iv) for iv in ob.branch.stable_intervals()]}
               for ob in branches]
    return {"zeta0": zeta0, "p": p, "wall_s": time.perf_counter() - t0, "branches": summary,
            "bifurcations": bifurcation_rows(branches)}


def table(cells: list[dict]) -> str:
    """The bifurcation table and the branches' stable stretches as text."""
    lines = ["zeta0  p    period type             s         bracket                mu                 rot"]
    for c in cells:
        for b in c["bifurcations"]:
            mu = complex(*b["multiplier"])
            rot = "" if b["rotation_number"] is None else f"{b['rotation_number']:.3f}"
            lines.append(f"{c['zeta0']:<6} {c['p']:<4} {b['period']:<6} {b['type']:<16} {b['s']:.4f}  "
                         f"[{b['bracket'][0]:.4f}, {b['bracket'][1]:.4f}]  {mu.real:+.4f}{mu.imag:+.4f}i  {rot}")
        if not c["bifurcations"]:
            lines.append(f"{c['zeta0']:<6} {c['p']:<4} -      (none on the continued branches)")
    lines.append("")
    lines.append("zeta0  p    period steps  stop       points conv  s_first  stable stretches")
    for c in cells:
        for br in c["branches"]:
            stable = ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in br["stable"]) or "-"
            lines.append(f"{c['zeta0']:<6} {c['p']:<4} {br['period']:<6} {br['steps_per_rev']:<6} {br['stop']:<10} "
                         f"{br['points']:<6} {br['converged_points']:<5} {br['s_first']:<8.2f} {stable}")
        if not c["branches"]:
            lines.append(f"{c['zeta0']:<6} {c['p']:<4} no converged first orbit")
    lines.append("")
    lines += [f"cell ({c['zeta0']}, {c['p']}): {c['wall_s']:.1f} s" for c in cells]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--processes", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("results/orbits"))
    ap.add_argument("--cells", default="", help="zeta0:p pairs, comma-separated (default: all 20)")
    args = ap.parse_args()
    cells = ([tuple(float(v) for v in c.split(":")) for c in args.cells.split(",")] if args.cells
             else [(z, p) for z in ZETA0S for p in PS])
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(args.processes) as pool:
        results = []
        for res in pool.imap(run_cell, cells):
            results.append(res)
            print(f"done ({res['zeta0']}, {res['p']}) in {res['wall_s']:.1f} s", flush=True)
    wall = time.perf_counter() - t0
    text = table(results) + f"\ntotal wall time: {wall:.1f} s with {args.processes} process(es)\n"
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bifurcations_paper.txt").write_text(text)
    (args.out / "bifurcations_paper.json").write_text(json.dumps({"cells": results, "wall_s": wall}, indent=1))


if __name__ == "__main__":
    main()
