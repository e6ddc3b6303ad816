"""How multistable each cell of a census is: points with 1, 2, 3, ... attractors, and of which kinds.

Reads the census arrays the report collects (:class:`pipeline.report.census.CensusData`) and
writes ``multistability.md`` and ``multistability.json``. Counts are over every grid point of a
cell whose census was computed (the whole s-grid, not only the report's window). An attractor is
an identified group of kind period-k (a stable periodic orbit), torus or chaotic
(:mod:`rotorkernel.identify`); groups of kind ``transient`` (a period-k record whose orbit solve
found no stable orbit inside the bearing, or a record the classifier could not decide) are not
attractors: they are counted apart, as points with unfinished transients. The identification
replaces the three bounds of the earlier direct grouping (several groups, groups of different
labels, groups of different sizes): groups of one orbit are merged by Newton, so a count is a count.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np

from rotorkernel.kinds import KIND_TRANSIENT, kind_name


@dataclass(frozen=True)
class CellMultistability:
    """Census counts of one (zeta0, p) cell.

    points : grid points with a computed census.
    by_count : number of attractors -> points with that many ("0" where only transients were found).
    by_kinds : for the points with two or more attractors, their kinds joined by " + " (sorted,
        repeated for two of a kind) -> points.
    max_attractors : the most attractors at one point.
    with_transients : points where at least one group is a transient (not counted as an attractor).
    up_down_differ : points where the upward and downward sweeps end with different labels
        (None without a downward sweep).
    diverged_starts : ensemble starts that diverged, over all points.
    """

    zeta0: float
    p: float
    points: int
    by_count: dict[str, int]
    by_kinds: dict[str, int]
    max_attractors: int
    with_transients: int
    up_down_differ: int | None
    diverged_starts: int

    def multistable(self) -> int:
        """Points with two or more attractors."""
        return sum(v for k, v in self.by_count.items() if int(k) >= 2)


def point_kinds(n: int, kinds: np.ndarray, periods: np.ndarray) -> list[str]:
    """The kind texts of the first ``n`` slots of one point (``periods``: the orbits' least
    periods), transients left out."""
    return [kind_name(int(kinds[k]), int(periods[k])) for k in range(max(n, 0)) if int(kinds[k]) != KIND_TRANSIENT]


def _kind_sort(text: str) -> tuple[int, int, str]:
    return (0, int(text.split("-")[1]), text) if text.startswith("period-") else (1, 0, text)


def cell_counts(zeta0: float, p: float, n_attractors: np.ndarray, kinds: np.ndarray, periods: np.ndarray,
                n_diverged: np.ndarray, up_code: np.ndarray, down_code: np.ndarray | None) -> CellMultistability:
    """Counts of one cell from its arrays along s (``kinds`` and the orbits' ``periods`` (ns, slots),
    -1 in unused slots)."""
    done = n_attractors >= 0
    by_count: dict[str, int] = {}
    by_kinds: dict[str, int] = {}
    transients = 0
    most = 0
    for i in np.flatnonzero(done):
        found = point_kinds(int(n_attractors[i]), kinds[i], periods[i])
        transients += int(len(found) < int(n_attractors[i]))
        by_count[str(len(found))] = by_count.get(str(len(found)), 0) + 1
        most = max(most, len(found))
        if len(found) >= 2:
            key = " + ".join(sorted(found, key=_kind_sort))
            by_kinds[key] = by_kinds.get(key, 0) + 1
    differ = None
    if down_code is not None:
        both = done & (down_code >= 0) & (up_code >= 0)
        differ = int(np.sum(both & (down_code != up_code)))
    counts = dict(sorted(by_count.items(), key=lambda kv: int(kv[0])))
    kinds_at = dict(sorted(by_kinds.items(), key=lambda kv: (-kv[1], kv[0])))
    return CellMultistability(float(zeta0), float(p), int(done.sum()), counts, kinds_at, most, transients, differ,
                              int(np.sum(np.where(done, n_diverged, 0))))


def multistability_rows(study, data, n_diverged: np.ndarray) -> list[CellMultistability]:
    """One row per cell of ``study``, from the report's census data (which has attractors)."""
    return [cell_counts(z, p, data.n_attractors[iz, ip], data.attractor_kind[iz, ip],
                        data.attractor_orbit_period[iz, ip], n_diverged[iz, ip], data.up_code[iz, ip],
                        None if data.down_code is None else data.down_code[iz, ip])
            for iz, z in enumerate(study.zeta0) for ip, p in enumerate(study.p)]


def count_columns(rows: list[CellMultistability]) -> list[int]:
    """The attractor counts that occur in any row, ascending (the table's columns)."""
    return sorted({int(k) for r in rows for k in r.by_count})


def _kinds_text(r: CellMultistability) -> str:
    return "; ".join(f"{k}: {v}" for k, v in r.by_kinds.items()) or "–"


def multistability_markdown(rows: list[CellMultistability]) -> str:
    """A markdown table, one line per cell (points per attractor count, kinds at the multistable
    points), with a total line."""
    cols = count_columns(rows)
    head = ("| zeta0 | p | points | " + " | ".join(f"{c} attractor{'s' if c != 1 else ''}" for c in cols)
            + " | kinds where 2 or more | most at a point | with transients | up ≠ down | diverged starts |\n"
            + "|---" * (len(cols) + 8) + "|\n")

    def line(cells) -> str:
        return "| " + " | ".join(str(c) for c in cells) + " |\n"

    body = "".join(line([f"{r.zeta0:g}", f"{r.p:g}", r.points, *(r.by_count.get(str(c), 0) for c in cols),
                         _kinds_text(r), r.max_attractors, r.with_transients,
                         "–" if r.up_down_differ is None else r.up_down_differ, r.diverged_starts]) for r in rows)
    total_kinds: dict[str, int] = {}
    for r in rows:
        for k, v in r.by_kinds.items():
            total_kinds[k] = total_kinds.get(k, 0) + v
    kinds = "; ".join(f"{k}: {v}" for k, v in sorted(total_kinds.items(), key=lambda kv: (-kv[1], kv[0]))) or "–"
    total = line(["all", "", sum(r.points for r in rows), *(sum(r.by_count.get(str(c), 0) for r in rows) for c in cols),
                  kinds, max((r.max_attractors for r in rows), default=0), sum(r.with_transients for r in rows),
                  sum(r.up_down_differ or 0 for r in rows), sum(r.diverged_starts for r in rows)])
    return ("# Multistability per cell\n\nPoints per number of attractors, over every grid point with a census. "
            "An attractor is a stable periodic orbit (period-k: Newton converged to it from its group, "
            "groups of one orbit merged), a torus or a chaotic set; transients (groups whose orbit solve "
            "found no stable orbit and that the classifier does not call a torus or chaos) are not "
            "attractors and are counted in \"with transients\". \"Kinds where 2 or more\": the kinds of "
            "the attractors at each multistable point, and at how many points.\n\n" + head + body + total)


def multistability_json(rows: list[CellMultistability]) -> str:
    """``{"cells": [...]}`` with the fields of :class:`CellMultistability`."""
    return json.dumps({"cells": [asdict(r) for r in rows]}, indent=2, sort_keys=True)
