"""How closely a periodic record repeats, where the strict layer says periodic and no stable orbit exists.

A record that approaches a stable period-k orbit repeats ever more closely: the distance between
its section points k revolutions apart shrinks like max|mu|^j along it. A record that drifts (a
slow motion the classifier's tolerance reads as periodic) repeats to a distance that does not
shrink. For every grid point inside Table 1's window that the strict layer calls periodic (with
period k, the label's) and where the stored branches hold no stable orbit
(:mod:`pipeline.report.orbit_evidence`: the case is not "stable orbit", so the stable-orbit layer
leaves the point out), compare.md gives that distance over the record's first and last
:data:`DRIFT_REVS` revolutions: the max-norm of z_{j+k} - z_j in solver coordinates
(:func:`rotorkernel.shooting.to_solver`: the journal's Cartesian offset in place of (eps, phi), so
phi's turns do not count).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rotorkernel.shooting import to_solver

#: Revolutions at each end of the record the distance is taken over (the paper's record has 100).
DRIFT_REVS = 10


@dataclass(frozen=True)
class RecordDrift:
    """A periodic point without a stable orbit: its s, its label's period k, and the mean distance
    between section points k revolutions apart over the record's first and last DRIFT_REVS."""

    s: float
    period: int
    first: float
    last: float

    @property
    def ratio(self) -> float:
        """last / first: 1 for a record that drifts at a steady rate, far below 1 for one settling."""
        return self.last / self.first if self.first > 0 else math.nan

    def as_json(self) -> dict:
        def num(x):
            return float(x) if math.isfinite(x) else None
        return {"s": self.s, "period": self.period, "first": num(self.first), "last": num(self.last)}


def record_drift(section: np.ndarray, s: float, period: int) -> RecordDrift:
    """The drift of the record ``section`` (R, 10), model layout, at ``period`` (>= 1). A revolution
    that is not finite leaves out the distances it takes part in; an end of the record without a
    finite distance (a record shorter than DRIFT_REVS + period revolutions, say) gives NaN there."""
    z = to_solver(np.asarray(section, dtype=np.float64))
    k = int(period)
    d = np.max(np.abs(z[k:] - z[:-k]), axis=1) if len(z) > k else np.empty(0)
    if len(d) < DRIFT_REVS:
        return RecordDrift(float(s), k, math.nan, math.nan)
    first, last = (float(np.nanmean(e)) if np.isfinite(e).any() else math.nan
                   for e in (d[:DRIFT_REVS], d[-DRIFT_REVS:]))
    return RecordDrift(float(s), k, first, last)


def cell_drifts(s: np.ndarray, period: np.ndarray, evidence, sections: np.ndarray) -> tuple[RecordDrift, ...]:
    """The drifts of a cell's periodic points (``period`` > 0, the labels' periods) whose evidence is
    not a stable orbit; ``s``, ``period``, ``evidence`` and ``sections`` (n, R, 10) over the window's
    points."""
    return tuple(record_drift(sections[i], float(s[i]), int(period[i]))
                 for i in np.flatnonzero(np.asarray(period) > 0) if evidence[i].case != "stable orbit")


def _range(values: list[float]) -> str:
    values = [v for v in values if math.isfinite(v)]
    if not values:
        return "–"
    lo, hi = f"{min(values):.1e}", f"{max(values):.1e}"
    return lo if lo == hi else f"{lo} to {hi}"


def drift_markdown(rows, runs) -> list[str]:
    """compare.md's section over the comparison's ``rows`` (their ``drifts``); ``runs(points)`` writes
    grid points as runs of neighbours."""
    with_drifts = [r for r in rows if r.drifts]
    if not with_drifts:
        return []
    lines = ["", "## Periodic in the strict layer, without a stable orbit", "",
             "Every grid point inside the window that the strict layer calls periodic where the stored branches hold "
             "no stable orbit (so the stable-orbit layer leaves it out), with how closely its record repeats: the "
             "distance between section points k revolutions apart (max-norm, solver coordinates: the journal's "
             "Cartesian offset in place of (ε, φ)), k the label's period, over the record's first and last "
             f"{DRIFT_REVS} revolutions. A record that approaches a stable orbit repeats ever more closely (last / "
             "first far below 1); one that drifts does not. Periods the orbits section does not continue have no "
             "branch here. The orbits stage's run line counts the sweep's periodic points whose Newton solve found "
             "no orbit.", "",
             "| ζ0 | p | s | points | period | first | last | last / first (median) |", "|---|---|---|---|---|---|---|---|"]
    for r in with_drifts:
        d = r.drifts
        ratios = [x.ratio for x in d if math.isfinite(x.ratio)]
        ratio = ("–" if not ratios else f"{ratios[0]:.2f}" if len(ratios) == 1 else
                 f"{min(ratios):.2f} to {max(ratios):.2f} ({float(np.median(ratios)):.2f})")
        periods = ", ".join(str(k) for k in sorted({x.period for x in d}))
        lines.append(f"| {r.zeta0:g} | {r.p:g} | {runs(tuple(x.s for x in d))} | {len(d)} | {periods} | "
                     f"{_range([x.first for x in d])} | {_range([x.last for x in d])} | {ratio} |")
    return lines
