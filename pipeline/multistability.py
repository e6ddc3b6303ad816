"""How multistable each cell of a census is: counts of points with several attractors.

Reads the census arrays the report collects (:class:`pipeline.census_report.CensusData`) and
writes ``multistability.md`` and ``multistability.json``. Counts are over every grid point of a
cell whose census was computed (the whole s-grid, not only the report's window). Two attractors
"of different kinds" have different labels (period-1 and period-2, a torus and a period-2 orbit);
attractors that share a label may be arcs of one slowly rotating torus that the grouping did not
merge (docs/census.md), so "several attractors" alone is an upper bound and "of different kinds"
the firm count.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class CellMultistability:
    """Census counts of one (zeta0, p) cell.

    points : grid points with a computed census.
    several : points with more than one attractor.
    different_kinds : points whose attractors carry at least two different labels.
    max_attractors : the most attractors at one point.
    up_down_differ : points where the upward and downward sweeps end with different labels
        (None without a downward sweep).
    diverged_starts : ensemble starts that diverged, over all points.
    """

    zeta0: float
    p: float
    points: int
    several: int
    different_kinds: int
    max_attractors: int
    up_down_differ: int | None
    diverged_starts: int


def cell_counts(zeta0: float, p: float, n_attractors: np.ndarray, labels: np.ndarray,
                n_diverged: np.ndarray, up_code: np.ndarray, down_code: np.ndarray | None) -> CellMultistability:
    """Counts of one cell from its arrays along s (``labels`` (ns, slots), -1 in unused slots)."""
    done = n_attractors >= 0
    kinds = np.array([len({int(c) for c in row if c >= 0}) for row in labels])
    differ = None
    if down_code is not None:
        both = done & (down_code >= 0) & (up_code >= 0)
        differ = int(np.sum(both & (down_code != up_code)))
    return CellMultistability(float(zeta0), float(p), int(done.sum()), int(np.sum(done & (n_attractors > 1))),
                              int(np.sum(done & (kinds > 1))), int(n_attractors.max(initial=0)), differ,
                              int(np.sum(np.where(done, n_diverged, 0))))


def multistability_rows(study, data, n_diverged: np.ndarray) -> list[CellMultistability]:
    """One row per cell of ``study``, from the report's census data (which has attractors)."""
    return [cell_counts(z, p, data.n_attractors[iz, ip], data.attractor_label[iz, ip], n_diverged[iz, ip],
                        data.up_code[iz, ip], None if data.down_code is None else data.down_code[iz, ip])
            for iz, z in enumerate(study.zeta0) for ip, p in enumerate(study.p)]


def _total(rows: list[CellMultistability], field: str) -> int:
    return sum(getattr(r, field) or 0 for r in rows)


def multistability_markdown(rows: list[CellMultistability]) -> str:
    """A markdown table, one line per cell, with a total line."""
    head = ("| zeta0 | p | points | several attractors | of different kinds | most at a point "
            "| up ≠ down | diverged starts |\n|---|---|---|---|---|---|---|---|\n")
    line = "| {} | {} | {} | {} | {} | {} | {} | {} |\n"
    body = "".join(line.format(f"{r.zeta0:g}", f"{r.p:g}", r.points, r.several, r.different_kinds,
                               r.max_attractors, "–" if r.up_down_differ is None else r.up_down_differ,
                               r.diverged_starts) for r in rows)
    total = line.format("all", "", _total(rows, "points"), _total(rows, "several"), _total(rows, "different_kinds"),
                        max((r.max_attractors for r in rows), default=0), _total(rows, "up_down_differ"),
                        _total(rows, "diverged_starts"))
    return ("# Multistability per cell\n\nCounts over every grid point with a census. \"Of different kinds\": "
            "attractors with different labels at one point (the firm count); \"several attractors\" also "
            "counts same-label groups that may be arcs of one slow torus (an upper bound).\n\n"
            + head + body + total)


def multistability_json(rows: list[CellMultistability]) -> str:
    """``{"cells": [...]}`` with the fields of :class:`CellMultistability`."""
    return json.dumps({"cells": [asdict(r) for r in rows]}, indent=2, sort_keys=True)
