"""The stability chart: per p the (zeta0, s) regions where a stable period-1 or period-2 orbit exists.

Computed, never drawn by hand, from two stored results:

- the orbits stage's stable stretches of every cell (zeta0, p) (its period-1 and period-2 branches);
- the chart stage's curves: the bifurcations that bound those stretches, continued in zeta0.

Each end of a stable stretch is *on a curve* when it is a located bifurcation of its branch and
a stored curve of that type and period passes through it (:data:`pipeline.stages.chart.COVERED_S`),
or when it is no bifurcation of its branch and some curve passes through it (a period-2 branch
starts at its parent's doubling); a bifurcation end without a curve is *not continued* (a fold);
any other end is an *edge* (the cell's first orbit, or the end of the continued s-range).
Stretches of one period with the same two ends form a region: over the zeta0 where its curves
exist, between its lower and upper end (a curve's s, or an edge interpolated linearly between
the cells it was seen at, constant beyond them). A region with an end not continued is known
only at its cells' zeta0 and is given there alone. Between the cells the region assumes that no curve that
was not continued (one that bounds no stable stretch at any cell) enters it.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np
import zarr

from rotorkernel.bifurcation_curves import CURVE_TYPES

from ..stages.chart import COVERED_S
from ..store.chart import GROUP, read_curves
from ..store.orbits import BIFURCATION_TYPES, GROUP as ORBITS
from .manifest import write_text

#: The artefact's file name.
CHART_JSON = "stability_chart.json"


def has_chart(root: zarr.Group, study) -> bool:
    """The store holds the chart of every p (the stage ran to the end)."""
    if study.orbits is None or study.orbits.chart is None or GROUP not in root:
        return False
    return bool(np.all(np.asarray(root[GROUP]["done"][...]) == 1))


def _on_curve(curves: list[dict], z: float, s: float, kind: str | None = None, period: int | None = None):
    """Index of the first curve (of ``kind`` and ``period`` if given) through (z, s), or None."""
    for i, c in enumerate(curves):
        zc = c["zeta0"]
        if kind is not None and (c["type"], c["period"]) != (kind, period):
            continue
        if zc.size and zc[0] <= z <= zc[-1] and abs(np.interp(z, zc, c["s"]) - s) <= COVERED_S:
            return i
    return None


def _end(curves, branch: dict, z: float, s: float) -> tuple:
    """What a stretch's end is: ("curve", i), ("bifurcation", what, z, s) (not continued) or ("edge",).

    ``branch``: its period, first point's s, the s-range's end and its bifurcations' (s, type,
    period). An end that is one of its bifurcations lies on a curve of that type and period, or is
    not continued. The first point of a period-2 branch (switched onto at its parent's doubling)
    lies on the curve through it. The first point of a period-1 branch (the cell's first orbit) and
    the range's end are edges. Any other end (stability changed between two points without a
    located bifurcation) is not continued.
    """
    mine = [b for b in branch["bifs"] if b[0] == s]
    if mine:
        i = _on_curve(curves, z, s, mine[0][1], mine[0][2]) if mine[0][1] in CURVE_TYPES else None
        return ("curve", i) if i is not None else ("bifurcation", mine[0][1], z, s)
    if s == branch["first"] and branch["period"] > 1:
        i = _on_curve(curves, z, s)
        return ("curve", i) if i is not None else ("bifurcation", "branch start", z, s)
    if s in (branch["first"], branch["end"]):
        return ("edge",)
    return ("bifurcation", "unlocated change", z, s)


def _stretches(root: zarr.Group, study, ip: int, curves: list[dict]) -> dict:
    """Stable stretches of every done cell of p index ``ip``, grouped by (period, lower end, upper end)."""
    g = root[ORBITS]
    done, period = np.asarray(g["done"][:, ip]), np.asarray(g["branch_period"][:, ip])
    lo, hi = np.asarray(g["stable_from"][:, ip]), np.asarray(g["stable_to"][:, ip])
    first = np.asarray(g["point_s"][:, ip, :, 0])
    s_end = study.orbits.cell_range(study.s)[1]
    bif_s, bif_type, bif_period, bif_branch = (np.asarray(g[n][:, ip]) for n in ("bif_s", "bif_type", "bif_period",
                                                                                "bif_branch"))
    groups: dict = {}
    for iz, z in enumerate(study.zeta0):
        if not done[iz]:
            continue
        for k in np.nonzero(period[iz] > 0)[0]:
            branch = {"period": int(period[iz, k]), "first": first[iz, k], "end": s_end,
                      "bifs": [(bif_s[iz, j], BIFURCATION_TYPES[bif_type[iz, j]], int(bif_period[iz, j]))
                               for j in np.nonzero(bif_branch[iz] == k)[0]]}
            for a, b in zip(lo[iz, k], hi[iz, k]):
                if np.isnan(a):
                    continue
                key = (int(period[iz, k]), _end(curves, branch, z, a), _end(curves, branch, z, b))
                groups.setdefault(key, []).append((float(z), float(a), float(b)))
    return groups


def _side(end: tuple, curves, seen: list, z: np.ndarray, which: int) -> np.ndarray:
    if end[0] == "curve":
        c = curves[end[1]]
        return np.interp(z, c["zeta0"], c["s"])
    zs = [q[0] for q in seen]
    return np.interp(z, zs, [q[which] for q in seen])


def _region(p: float, key: tuple, seen: list, curves: list[dict]) -> dict:
    """One region's outline on the zeta0 of its curves' points (module docstring)."""
    period, lower, upper = key
    seen = sorted(set(seen))
    ids = [e[1] for e in (lower, upper) if e[0] == "curve"]
    if "bifurcation" in (lower[0], upper[0]) or not ids:
        z = np.array(sorted({q[0] for q in seen}))
    else:
        z_lo = max(curves[i]["zeta0"][0] for i in ids)
        z_hi = min(curves[i]["zeta0"][-1] for i in ids)
        z = np.unique(np.concatenate([curves[i]["zeta0"] for i in ids] + [np.array([q[0] for q in seen])]))
        z = z[(z >= z_lo) & (z <= z_hi)]
    s_lo, s_hi = _side(lower, curves, seen, z, 1), _side(upper, curves, seen, z, 2)
    keep = s_lo < s_hi
    names = {"curve": lambda e: f"{curves[e[1]]['type']} curve {e[1]}", "edge": lambda e: "end of the s range",
             "bifurcation": lambda e: f"{e[1]} (not continued)"}
    return {"p": p, "period": period, "lower": names[lower[0]](lower), "upper": names[upper[0]](upper),
            "cells": [q[0] for q in seen], "zeta0": z[keep].tolist(), "s_lo": s_lo[keep].tolist(),
            "s_hi": s_hi[keep].tolist()}


def chart_data(root: zarr.Group, study) -> dict:
    """{"curves": [...], "regions": [...]} of every p whose chart is stored (the content of stability_chart.json)."""
    curves_all = read_curves(root)
    done = np.asarray(root[GROUP]["done"][...])
    out_curves, regions = [], []
    for ip, p in enumerate(study.p):
        if not done[ip]:
            continue
        curves = [c for c in curves_all if c["ip"] == ip]
        for i, c in enumerate(curves):
            out_curves.append({"p": p, "index": i, "type": c["type"], "period": c["period"], "stop_low": c["stop_low"],
                               "stop_high": c["stop_high"], "start": c["start"], "steps_per_rev": c["steps_per_rev"],
                               "step_error": None if np.isnan(c["step_error"]) else c["step_error"],
                               "points": np.column_stack([c["zeta0"], c["s"]]).tolist()})
        for key, seen in sorted(_stretches(root, study, ip, curves).items(), key=lambda kv: str(kv[0])):
            regions.append(_region(p, key, seen, curves))
    return {"curves": out_curves, "regions": regions}


def write_chart_report(root: zarr.Group, study, out: Path) -> tuple[list[Path], str]:
    """Write stability_chart.json; its path and the page's section."""
    data = chart_data(root, study)
    path = write_text(Path(out) / CHART_JSON, json.dumps(data, indent=1, allow_nan=False) + "\n")
    text = (f"{len(data['curves'])} bifurcation curves and {len(data['regions'])} stable regions over "
            f"{len(study.p)} values of p")
    return [path], ("<h2 id=\"chart\">Stability chart</h2>\n"
                    f"<p>{html.escape(text)}. File: <a href=\"{CHART_JSON}\">{CHART_JSON}</a>.</p>\n")
