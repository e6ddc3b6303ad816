"""Report artefacts of the orbits stage: ``bifurcations.json``, ``bifurcations.md`` and the page's section.

Reads only the store's ``orbits`` group (:mod:`pipeline.store.orbits`). ``bifurcations.json``
has the shape ``{"bifurcations": [{"zeta0", "p", "period", "type", "s", "multiplier": [re, im]}],
"branches": [{"zeta0", "p", "period", "origin", "stable": [[s_from, s_to], ...]}]}``, cells in the
grid's order (zeta0 major), each cell's branches and bifurcations in the order the stage found them;
a branch's ``origin`` is where it started (:data:`pipeline.store.orbits.BRANCH_ORIGINS`: the cell's
low-s orbit, a period doubling, a sweep seed, a census orbit).
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np
import zarr

from ..errors import StoreError
from ..store.orbits import BIFURCATION_TYPES, BRANCH_ORIGINS, GROUP
from .manifest import write_text
from .table import Table1


def _cell_rows(g: dict, iz: int, ip: int, zeta0: float, p: float) -> tuple[list[dict], list[dict]]:
    bifs, branches = [], []
    for k in np.nonzero(g["bif_type"][iz, ip] >= 0)[0]:
        mu = g["bif_multiplier"][iz, ip, k]
        rot = float(g["bif_rotation_number"][iz, ip, k])
        bifs.append({"zeta0": zeta0, "p": p, "period": int(g["bif_period"][iz, ip, k]),
                     "type": BIFURCATION_TYPES[int(g["bif_type"][iz, ip, k])], "s": float(g["bif_s"][iz, ip, k]),
                     "multiplier": [float(mu[0]), float(mu[1])],
                     "rotation_number": None if math.isnan(rot) else rot})
    for b in np.nonzero(g["branch_period"][iz, ip] >= 0)[0]:
        lo, hi = g["stable_from"][iz, ip, b], g["stable_to"][iz, ip, b]
        stable = [[float(a), float(c)] for a, c in zip(lo, hi) if not math.isnan(a)]
        branches.append({"zeta0": zeta0, "p": p, "period": int(g["branch_period"][iz, ip, b]),
                         "origin": BRANCH_ORIGINS[int(g["branch_origin"][iz, ip, b])], "stable": stable,
                         "steps_per_rev": int(g["branch_steps_per_rev"][iz, ip, b]),
                         "points": int(g["branch_n_points"][iz, ip, b]),
                         "converged_points": int(g["branch_converged"][iz, ip, b])})
    return bifs, branches


def orbit_rows(group: zarr.Group, study) -> tuple[list[dict], list[dict], list[tuple[float, float]]]:
    """(bifurcations, branches, cells not computed) of the cells whose done flag is set."""
    o = group[GROUP]
    names = ("bif_type", "bif_multiplier", "bif_rotation_number", "bif_period", "bif_s", "branch_period",
             "stable_from", "stable_to", "branch_steps_per_rev", "branch_n_points", "branch_converged", "branch_origin")
    if "branch_origin" not in o:
        raise StoreError("the store's orbits group has no branch_origin (written before the branches' origins "
                         "were stored): run with --overwrite")
    g = {n: np.asarray(o[n][...]) for n in names}
    done = np.asarray(o["done"][...]).astype(bool)
    bifs, branches, missing = [], [], []
    for iz, z in enumerate(study.zeta0):
        for ip, p in enumerate(study.p):
            if not done[iz, ip]:
                missing.append((float(z), float(p)))
                continue
            b, br = _cell_rows(g, iz, ip, float(z), float(p))
            bifs += b
            branches += br
    return bifs, branches, missing


def bifurcations_json(bifs: list[dict], branches: list[dict]) -> str:
    """The issue's shape: bifurcations (zeta0, p, period, type, s, multiplier) and branches' origins and
    stable stretches."""
    keys_b, keys_br = ("zeta0", "p", "period", "type", "s", "multiplier"), ("zeta0", "p", "period", "origin", "stable")
    return json.dumps({"bifurcations": [{k: b[k] for k in keys_b} for b in bifs],
                       "branches": [{k: b[k] for k in keys_br} for b in branches]}, indent=1, allow_nan=False)


def _stretches(stable: list[list[float]]) -> str:
    return ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in stable) or "none"


def bifurcations_markdown(bifs: list[dict], branches: list[dict], missing: list) -> str:
    """The bifurcation table and every branch's stable stretches."""
    lines = ["# Periodic orbits and their bifurcations", "",
             "Each bifurcation is located to 1e-3 in s on its branch (docs/model.md, section 11).", "",
             "| zeta0 | p | period | type | s | multiplier | rotation number |", "|---|---|---|---|---|---|---|"]
    for b in bifs:
        mu = complex(*b["multiplier"])
        rot = "" if b["rotation_number"] is None else f"{b['rotation_number']:.4f}"
        lines.append(f"| {b['zeta0']:g} | {b['p']:g} | {b['period']} | {b['type']} | {b['s']:.4f} | "
                     f"{mu.real:+.4f}{mu.imag:+.4f}i | {rot} |")
    if not bifs:
        lines.append("| - | - | - | none on the continued branches | | | |")
    lines += ["", "## Branches", "",
              "Where each branch started: low-s (the cell's first orbit), doubling (a period doubling of the "
              "period-1 branch), seed (a periodic point of the sweep), census (a stable orbit the census found).", "",
              "| zeta0 | p | period | from | steps/rev | points (passed n/2n) | stable stretches |",
              "|---|---|---|---|---|---|---|"]
    lines += [f"| {b['zeta0']:g} | {b['p']:g} | {b['period']} | {b['origin']} | {b['steps_per_rev']} | "
              f"{b['points']} ({b['converged_points']}) | {_stretches(b['stable'])} |" for b in branches]
    if missing:
        lines += ["", "Not computed yet: " + ", ".join(f"(zeta0 {z:g}, p {p:g})" for z, p in missing) + "."]
    return "\n".join(lines) + "\n"


def page_section(bifs: list[dict], branches: list[dict], missing: list) -> str:
    """The report page's section: counts and the links to both files."""
    text = (f"{len(branches)} branches and {len(bifs)} bifurcations"
            + (f"; {len(missing)} cells not computed yet" if missing else ""))
    return ("<h2 id=\"orbits\">Periodic orbits and bifurcations</h2>\n"
            f"<p>{html.escape(text)}. Files: <a href=\"bifurcations.md\">bifurcations.md</a>, "
            "<a href=\"bifurcations.json\">bifurcations.json</a>.</p>\n")


def write_orbits_report(group: zarr.Group, study, out: Path) -> tuple[list[Path], str]:
    """Write bifurcations.json and bifurcations.md; returns the paths and the page's section."""
    bifs, branches, missing = orbit_rows(group, study)
    paths = [write_text(Path(out) / "bifurcations.json", bifurcations_json(bifs, branches) + "\n"),
             write_text(Path(out) / "bifurcations.md", bifurcations_markdown(bifs, branches, missing))]
    return paths, page_section(bifs, branches, missing)


#: Name of the Table 1 layer of stable orbits, and the decimals its s-intervals are given to.
STABLE_ORBIT = "stable orbit (period 1 or 2)"
STABLE_DECIMALS = 2


def merged(intervals: list[tuple[float, float]], window: tuple[float, float]) -> list[tuple[float, float]]:
    """The union of ``intervals`` inside ``window``, in ascending order."""
    out: list[list[float]] = []
    for a, b in sorted((max(a, window[0]), min(b, window[1])) for a, b in intervals):
        if a > b:
            continue
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


def stable_orbit_layer(group: zarr.Group, study):
    """(name, Table 1, mask on the grid) of the s where a stored stable period-1 or period-2 orbit exists.

    The table's intervals are the branches' stable stretches (cut at the located bifurcations)
    inside the window, to 0.01; the mask (for the comparison) is the grid points inside them.
    Cells whose orbits are not computed have none.
    """
    o = group[GROUP]
    period, lo, hi = (np.asarray(o[n][...]) for n in ("branch_period", "stable_from", "stable_to"))
    done = np.asarray(o["done"][...]).astype(bool)
    s = np.array(study.s)
    mask = np.zeros((len(study.zeta0), len(study.p), len(s)), dtype=bool)
    rows = []
    for iz in range(len(study.zeta0)):
        row = []
        for ip in range(len(study.p)):
            ok = (period[iz, ip] >= 1) & (period[iz, ip] <= 2) & done[iz, ip]
            ivs = merged([(a, b) for a, b in zip(lo[iz, ip][ok].ravel(), hi[iz, ip][ok].ravel())
                          if not math.isnan(a)], study.s_window)
            for a, b in ivs:
                mask[iz, ip] |= (s >= a) & (s <= b)
            row.append(tuple((round(float(a), STABLE_DECIMALS), round(float(b), STABLE_DECIMALS)) for a, b in ivs))
        rows.append(tuple(row))
    return STABLE_ORBIT, Table1(study.s_window, tuple(study.zeta0), tuple(study.p), tuple(rows), STABLE_DECIMALS), mask
