"""Compare a bifurcation table with the reference one, every difference listed.

    python scripts/compare_bifurcations.py NEW [--reference results/orbits/bifurcations_paper.json]
        [--tolerance 1e-3] [--without-seeds]

Both tables may be a run's ``bifurcations.json`` (``{"bifurcations": [...], "branches": [...]}``)
or the table of ``scripts/orbit_branches.py`` (``{"cells": [{"zeta0", "p", "bifurcations",
"branches"}]}``); NEW may also be a run's ``store.zarr``, read directly, where
``--without-seeds`` leaves out the branches started from the sweep's periodic attractors and
from the census's orbits (the reference has none). Per cell (zeta0, p), branch period and type,
the bifurcations are matched in s order, nearest pairs first; the script prints every matched
pair whose |delta s| exceeds the
tolerance (a reference point with ``located: false`` is reported but not counted as a
failure), every bifurcation found in one table only, and the cells whose stable stretches
(the union over the cell's branches, each end to the tolerance) differ. Exit status 1 when
any difference counts, else 0.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

#: The issue's location requirement for a bifurcation: |delta s| <= 1e-3.
TOLERANCE = 1e-3


def _seeded(o, iz: int, ip: int, grid: set) -> set[int]:
    """Branch slots of a cell started from a seed: ``branch_origin`` 2 or 3 (the sweep's or the census's), or in a
    store written before
    that array existed, every branch after the first whose first point lies exactly on the s grid
    (a seed starts at its grid point; a doubling's branch starts off the grid, next to the doubling)."""
    slots = np.nonzero(np.asarray(o["branch_period"][iz, ip]) >= 0)[0]
    if "branch_origin" in o:
        return {int(b) for b in slots if int(o["branch_origin"][iz, ip, b]) in (2, 3)}
    return {int(b) for b in slots if b > 0 and round(float(o["point_s"][iz, ip, b, 0]), 10) in grid}


def _store_rows(path: Path, without_seeds: bool) -> tuple[list[dict], list[dict]]:
    """(bifurcations, branches) of a run's store, the seeded branches left out if asked."""
    import zarr

    from pipeline.store.orbits import BIFURCATION_TYPES, GROUP

    root = zarr.open_group(str(path), mode="r", zarr_format=3)
    o = root[GROUP]
    zeta0, p, s = (np.asarray(root[k][...]) for k in ("zeta0", "p", "s"))
    grid = {round(float(v), 10) for v in s}
    bifs, branches = [], []
    for iz, z in enumerate(zeta0):
        for ip, pv in enumerate(p):
            skip = _seeded(o, iz, ip, grid) if without_seeds else set()
            for b in np.nonzero(np.asarray(o["branch_period"][iz, ip]) >= 0)[0]:
                if int(b) in skip:
                    continue
                lo, hi = np.asarray(o["stable_from"][iz, ip, b]), np.asarray(o["stable_to"][iz, ip, b])
                branches.append({"zeta0": float(z), "p": float(pv), "period": int(o["branch_period"][iz, ip, b]),
                                 "stable": [[float(a), float(c)] for a, c in zip(lo, hi) if np.isfinite(a)]})
            for i in np.nonzero(np.asarray(o["bif_type"][iz, ip]) >= 0)[0]:
                if int(o["bif_branch"][iz, ip, i]) in skip:
                    continue
                bifs.append({"zeta0": float(z), "p": float(pv), "period": int(o["bif_period"][iz, ip, i]),
                             "type": BIFURCATION_TYPES[int(o["bif_type"][iz, ip, i])],
                             "s": float(o["bif_s"][iz, ip, i])})
    return bifs, branches


def _rows(path: Path, without_seeds: bool = False) -> tuple[list[dict], list[dict]]:
    """(bifurcations, branches) of either file shape or a store, every row with its zeta0 and p."""
    if path.is_dir():
        return _store_rows(path, without_seeds)
    data = json.loads(path.read_text())
    if "cells" not in data:
        return data["bifurcations"], data["branches"]
    bifs, branches = [], []
    for c in data["cells"]:
        bifs += [dict(b, zeta0=c["zeta0"], p=c["p"]) for b in c["bifurcations"]]
        branches += [dict(b, zeta0=c["zeta0"], p=c["p"]) for b in c["branches"]]
    return bifs, branches


def _key(row: dict) -> tuple:
    return (round(float(row["zeta0"]), 6), round(float(row["p"]), 6))


def _match(ref: list[dict], new: list[dict]) -> tuple[list[tuple[dict, dict]], list[dict], list[dict]]:
    """Nearest pairs in s first; the rest unmatched."""
    pairs = sorted(((abs(a["s"] - b["s"]), i, j) for i, a in enumerate(ref) for j, b in enumerate(new)))
    used_a, used_b, out = set(), set(), []
    for _, i, j in pairs:
        if i not in used_a and j not in used_b:
            used_a.add(i), used_b.add(j)
            out.append((ref[i], new[j]))
    return (out, [a for i, a in enumerate(ref) if i not in used_a], [b for j, b in enumerate(new) if j not in used_b])


def _union(intervals: list[list[float]], tol: float) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1] + tol:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [tuple(iv) for iv in out]


def compare(ref_path: Path, new_path: Path, tol: float, without_seeds: bool = False) -> tuple[list[str], int]:
    """Lines describing every difference, and how many of them count as failures."""
    ref_bifs, ref_br = _rows(ref_path)
    new_bifs, new_br = _rows(new_path, without_seeds)
    groups: dict[tuple, tuple[list, list]] = defaultdict(lambda: ([], []))
    for side, rows in ((0, ref_bifs), (1, new_bifs)):
        for r in rows:
            groups[(*_key(r), int(r["period"]), r["type"])][side].append(r)
    lines, failures, matched, worst = [], 0, 0, 0.0
    for key in sorted(groups):
        pairs, only_ref, only_new = _match(*groups[key])
        for a, b in pairs:
            d = abs(a["s"] - b["s"])
            matched += 1
            worst = max(worst, d) if a.get("located", True) else worst
            if d > tol:
                counts = a.get("located", True)
                failures += counts
                lines.append(f"{key}: s {a['s']:.4f} -> {b['s']:.4f} (|ds| = {d:.1e})"
                             + ("" if counts else " [reference not located]"))
        for a in only_ref:
            failures += 1
            lines.append(f"{key}: s {a['s']:.4f} only in the reference")
        for b in only_new:
            failures += 1
            lines.append(f"{key}: s {b['s']:.4f} only in the new table")
    stable = defaultdict(lambda: ([], []))
    for side, rows in ((0, ref_br), (1, new_br)):
        for r in rows:
            stable[_key(r)][side].extend(r["stable"])
    for key in sorted(stable):
        a, b = (_union(v, tol) for v in stable[key])
        if len(a) != len(b) or any(abs(x - y) > tol for iv, jv in zip(a, b) for x, y in zip(iv, jv)):
            failures += 1
            lines.append(f"{key}: stable {[(round(x, 4), round(y, 4)) for x, y in a]} -> "
                         f"{[(round(x, 4), round(y, 4)) for x, y in b]}")
    lines.append(f"{matched} bifurcations matched (reference {len(ref_bifs)}, new {len(new_bifs)}), "
                 f"largest located |ds| {worst:.1e}; {failures} differences beyond {tol:g}")
    return lines, failures


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("new", type=Path)
    ap.add_argument("--reference", type=Path, default=Path("results/orbits/bifurcations_paper.json"))
    ap.add_argument("--tolerance", type=float, default=TOLERANCE)
    ap.add_argument("--without-seeds", action="store_true", help="leave out a store's seeded branches")
    args = ap.parse_args()
    lines, failures = compare(args.reference, args.new, args.tolerance, args.without_seeds)
    print("\n".join(lines))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
