"""How multistable each cell of a census is: counts of points with several attractors.

Reads the census arrays the report collects (:class:`pipeline.report.census.CensusData`) and
writes ``multistability.md`` and ``multistability.json``. Counts are over every grid point of a
cell whose census was computed (the whole s-grid, not only the report's window), from the
loosest to the firmest:

- "several attractors": more than one group. Groups that share a label may be arcs of one slowly
  rotating torus that the grouping did not merge (docs/census.md): an upper bound.
- "of different kinds": groups with different labels (period-k and a torus, say). Firmer, but
  in the paper study's period-2 stretches a slow 2-band torus is labelled period-2 in one record
  and quasi-periodic in another at nearly the same size, so this still counts some such points.
- "of different sizes": the largest group is more than :data:`SIZE_RATIO` times the smallest (a
  large torus beside a small period-2 orbit). Two motions that far apart cannot be arcs of one
  torus, so these points certainly hold two attractors; a lower bound, since two distinct
  attractors of similar size are not counted.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np

#: Size ratio above which two groups at one point are counted as different motions. Read off the
#: paper census (docs/census.md), not the published table: at its 814 points with several groups,
#: the ratio of the largest group's size to the smallest is below 1.41 at 171 points (period-2
#: records of 1.42 to 2.00 clearances that stay apart, as arcs of one slow torus do), between 1.41
#: and 2 at only 25, and above 2 at 618 (a torus of 7 to 17 clearances beside small motions of
#: 1.4 to 4): a factor of 2 sits in the dip between the two.
SIZE_RATIO = 2.0


@dataclass(frozen=True)
class CellMultistability:
    """Census counts of one (zeta0, p) cell.

    points : grid points with a computed census.
    several : points with more than one attractor.
    different_kinds : points whose attractors carry at least two different labels.
    different_sizes : points whose largest attractor is more than SIZE_RATIO times the smallest.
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
    different_sizes: int
    max_attractors: int
    up_down_differ: int | None
    diverged_starts: int


def _size_ratio(sizes: np.ndarray, n: int) -> float:
    """Largest over smallest size among the first ``n`` slots (1 for fewer than two, or a zero size)."""
    x = sizes[:max(n, 0)]
    x = x[np.isfinite(x)]
    if x.size < 2 or x.min() <= 0.0:
        return 1.0
    return float(x.max() / x.min())


def cell_counts(zeta0: float, p: float, n_attractors: np.ndarray, labels: np.ndarray, sizes: np.ndarray,
                n_diverged: np.ndarray, up_code: np.ndarray, down_code: np.ndarray | None) -> CellMultistability:
    """Counts of one cell from its arrays along s (``labels`` and ``sizes`` (ns, slots); -1 and NaN
    in unused slots)."""
    done = n_attractors >= 0
    kinds = np.array([len({int(c) for c in row if c >= 0}) for row in labels])
    spread = np.array([_size_ratio(row, int(n)) for row, n in zip(sizes, n_attractors)])
    differ = None
    if down_code is not None:
        both = done & (down_code >= 0) & (up_code >= 0)
        differ = int(np.sum(both & (down_code != up_code)))
    return CellMultistability(float(zeta0), float(p), int(done.sum()), int(np.sum(done & (n_attractors > 1))),
                              int(np.sum(done & (kinds > 1))), int(np.sum(done & (spread > SIZE_RATIO))),
                              int(n_attractors.max(initial=0)), differ,
                              int(np.sum(np.where(done, n_diverged, 0))))


def multistability_rows(study, data, n_diverged: np.ndarray) -> list[CellMultistability]:
    """One row per cell of ``study``, from the report's census data (which has attractors)."""
    return [cell_counts(z, p, data.n_attractors[iz, ip], data.attractor_label[iz, ip], data.attractor_size[iz, ip],
                        n_diverged[iz, ip],
                        data.up_code[iz, ip], None if data.down_code is None else data.down_code[iz, ip])
            for iz, z in enumerate(study.zeta0) for ip, p in enumerate(study.p)]


def _total(rows: list[CellMultistability], field: str) -> int:
    return sum(getattr(r, field) or 0 for r in rows)


def multistability_markdown(rows: list[CellMultistability]) -> str:
    """A markdown table, one line per cell, with a total line."""
    head = ("| zeta0 | p | points | several attractors | of different kinds | of different sizes "
            "| most at a point | up ≠ down | diverged starts |\n|---|---|---|---|---|---|---|---|---|\n")
    line = "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n"
    body = "".join(line.format(f"{r.zeta0:g}", f"{r.p:g}", r.points, r.several, r.different_kinds,
                               r.different_sizes, r.max_attractors,
                               "–" if r.up_down_differ is None else r.up_down_differ, r.diverged_starts)
                   for r in rows)
    total = line.format("all", "", *(_total(rows, f) for f in ("points", "several", "different_kinds",
                                                               "different_sizes")),
                        max((r.max_attractors for r in rows), default=0), _total(rows, "up_down_differ"),
                        _total(rows, "diverged_starts"))
    return ("# Multistability per cell\n\nCounts over every grid point with a census. \"Several attractors\": "
            "more than one group, counting same-label groups that may be arcs of one slow torus (an upper "
            "bound). \"Of different kinds\": groups with different labels (firmer; a slow 2-band torus can "
            "still be period-2 in one record and quasi-periodic in another). \"Of different sizes\": the "
            f"largest group more than {SIZE_RATIO:g} times the size of the smallest, which arcs of one torus "
            "cannot be (a lower bound).\n\n"
            + head + body + total)


def multistability_json(rows: list[CellMultistability]) -> str:
    """``{"cells": [...]}`` with the fields of :class:`CellMultistability`."""
    return json.dumps({"cells": [asdict(r) for r in rows]}, indent=2, sort_keys=True)
