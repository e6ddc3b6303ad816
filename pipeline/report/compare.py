"""Our Table 1 layers beside the published Table 1, cell by cell.

This comparison is a report, not a target: nothing in the model, the numerics or the classifier
is tuned to it.

*Agreement.* For each cell the published intervals and each of our layers are turned into sets of
grid points of the study's s-grid inside the table's window; their agreement is the Jaccard index
``|A & B| / |A | B|`` (1 when both are empty). Unreadable published cells are left out.

*Explanation.* Each grid point where the published table and our strict upward table disagree is
explained from the data at that point, by the first rule that holds, in this order:

1. ``coexisting attractor``: a start other than the upward sweep (the downward sweep or the
   ensemble) reached an attractor whose periodicity matches the published label there (periodic
   where the paper says periodic, non-periodic where it does not); its share of the ensemble is
   reported;
2. ``k-band torus``: the paper says periodic, and our upward record is a k-band quasi-periodic
   torus (``rotorkernel.bands``); its k and band width are reported;
3. ``refined near-wall path``: the upward path needed step refinement (a near-wall transient) at
   this point or at an earlier point of the same run of disagreeing points, or just before it;
4. ``unexplained``.

*Orbit evidence.* With the store's periodic orbits (an ``orbits`` section), every disagreeing
point also names what the orbits say there, and the published onsets are read against the
attractor's size relative to its orbit (:mod:`pipeline.report.orbit_evidence`); every point the
strict layer calls periodic without a stable orbit there gets how closely its record repeats
(:mod:`pipeline.report.record_drift`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from ..study.grid import EDGE_RTOL
from ..study.published import PublishedTable, load_published  # noqa: F401  (the comparison reads it)
from .orbit_evidence import (Onset, OrbitEvidence, best_threshold, cell_onsets, evidence_markdown,
                             small_torus_markdown)
from .record_drift import RecordDrift, drift_markdown
from .table import Interval, format_intervals, grid_decimals, window_text

#: The explanation kinds, in the order they are tried.
REASONS = ("coexisting attractor", "k-band torus", "refined near-wall path", "unexplained")


def interval_mask(s: np.ndarray, intervals, window: tuple[float, float]) -> np.ndarray:
    """Grid points of ``s`` inside ``window`` and inside any of ``intervals`` (inclusive)."""
    s = np.asarray(s, dtype=np.float64)
    eps = EDGE_RTOL * max(1.0, float(np.max(np.abs(s), initial=0.0)))
    inside = np.zeros(s.shape, dtype=bool)
    for a, b in intervals:
        inside |= (s >= a - eps) & (s <= b + eps)
    return inside & (s >= window[0] - eps) & (s <= window[1] + eps)


def jaccard(a: np.ndarray, b: np.ndarray) -> float:
    """Jaccard index of two boolean masks; 1.0 when both are empty."""
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    union = int(np.count_nonzero(a | b))
    return 1.0 if union == 0 else int(np.count_nonzero(a & b)) / union


@dataclass(frozen=True)
class CellEvidence:
    """What the data say at the grid points of one cell inside the window (arrays of length n).

    s : grid values. published : the paper says periodic. strict : our upward strict label is
    periodic. periodic_share / nonperiodic_share : fraction of the ensemble that reached a periodic /
    non-periodic attractor (NaN without an ensemble). down_periodic / down_nonperiodic : the
    downward sweep's attractor there is periodic / non-periodic (both False without one).
    band_k, band_width : the upward record's k-band (0 and NaN if none). refined : the upward
    sweep refined its steps at that point. census : other starts (downward sweep or ensemble)
    were computed for this cell, so "no other attractor" was actually looked for.
    """

    s: np.ndarray
    published: np.ndarray
    strict: np.ndarray
    periodic_share: np.ndarray
    nonperiodic_share: np.ndarray
    down_periodic: np.ndarray
    down_nonperiodic: np.ndarray
    band_k: np.ndarray
    band_width: np.ndarray
    refined: np.ndarray
    census: bool = True


@dataclass(frozen=True)
class Explanation:
    """One reason and the grid points it explains, with a detail text derived from the data."""

    reason: str
    s: tuple[float, ...]
    detail: str

    def as_json(self) -> dict:
        return {"reason": self.reason, "s": list(self.s), "detail": self.detail}


def _run_starts(disagree: np.ndarray) -> np.ndarray:
    """Index of the first point of the run of disagreeing points each point belongs to."""
    start = np.zeros(disagree.size, dtype=np.int64)
    for i in range(disagree.size):
        start[i] = start[i - 1] if i > 0 and disagree[i - 1] and disagree[i] else i
    return start


def _finite_share(x: float) -> float:
    return float(x) if np.isfinite(x) else 0.0


def point_reason(ev: CellEvidence, i: int, run_start: int) -> tuple[str, float, float]:
    """(reason, value, value2) for disagreeing point ``i``; see the module docstring for the order.

    Values: coexisting -> (ensemble share, 1.0 if the downward sweep reached it else 0.0);
    k-band -> (k, band width); the others -> (NaN, NaN).
    """
    if ev.published[i]:
        share, down = _finite_share(ev.periodic_share[i]), bool(ev.down_periodic[i])
    else:
        share, down = _finite_share(ev.nonperiodic_share[i]), bool(ev.down_nonperiodic[i])
    if share > 0 or down:
        return REASONS[0], share, float(down)
    if ev.published[i] and ev.band_k[i] > 0:
        return REASONS[1], float(ev.band_k[i]), float(ev.band_width[i])
    if np.any(ev.refined[max(run_start - 1, 0): i + 1]):
        return REASONS[2], math.nan, math.nan
    return REASONS[3], math.nan, math.nan


def _span(values: list[float], digits: int) -> str:
    lo, hi = f"{min(values):.{digits}f}", f"{max(values):.{digits}f}"
    return lo if lo == hi else f"{lo}-{hi}"


def _detail(reason: str, published: list[bool], a: list[float], b: list[float], census: bool) -> str:
    """One summary line of the values behind the points of one reason."""
    if reason == REASONS[0]:
        kinds = sorted({"periodic" if x else "non-periodic" for x in published})
        text = " and ".join(kinds) + " attractor"
        if any(x > 0 for x in a):
            text += f", share of the ensemble {_span(a, 2)}"
        if any(b):
            text += f", reached by the downward sweep at {int(sum(b))} of {len(b)} points"
        return text
    if reason == REASONS[1]:
        ks = ", ".join(str(int(k)) for k in sorted(set(a)))
        return f"k = {ks}; band width {_span(b, 4)} of the attractor's size"
    if reason == REASONS[2]:
        return "the upward sweep refined its steps on this stretch of the path"
    if census:
        return "no other attractor, k-band or step refinement at these points"
    return "no k-band or step refinement at these points (no census: other attractors not looked for)"


def explain_cell(ev: CellEvidence) -> tuple[Explanation, ...]:
    """Explanations of the disagreeing points of one cell, grouped by reason (in :data:`REASONS` order)."""
    disagree = np.asarray(ev.published, dtype=bool) != np.asarray(ev.strict, dtype=bool)
    starts = _run_starts(disagree)
    found: dict[str, list[tuple[float, bool, float, float]]] = {}
    for i in np.flatnonzero(disagree):
        reason, a, b = point_reason(ev, int(i), int(starts[i]))
        found.setdefault(reason, []).append((float(ev.s[i]), bool(ev.published[i]), a, b))
    out = []
    for reason in REASONS:
        if reason in found:
            s, pub, a, b = (list(col) for col in zip(*found[reason]))
            out.append(Explanation(reason, tuple(s), _detail(reason, pub, a, b, ev.census)))
    return tuple(out)


# ------------------------------------------------------------------- comparison rows
@dataclass(frozen=True)
class LayerAgreement:
    """One of our layers in one cell: its intervals and its Jaccard index against the paper."""

    layer: str
    intervals: tuple[Interval, ...]
    jaccard: float | None


@dataclass(frozen=True)
class CellComparison:
    """One cell of the comparison; ``published`` None where the source is unreadable."""

    zeta0: float
    p: float
    published: tuple[Interval, ...] | None
    layers: tuple[LayerAgreement, ...]
    explanations: tuple[Explanation, ...]
    orbit_evidence: tuple[OrbitEvidence, ...] | None = None
    onsets: tuple[Onset, ...] = ()
    drifts: tuple[RecordDrift, ...] = ()

    def as_json(self) -> dict:
        doc = {
            "zeta0": self.zeta0, "p": self.p,
            "published": None if self.published is None else [list(iv) for iv in self.published],
            "layers": [{"layer": a.layer, "intervals": [list(iv) for iv in a.intervals], "jaccard": a.jaccard}
                       for a in self.layers],
            "explanations": [e.as_json() for e in self.explanations],
        }
        if self.orbit_evidence is not None:
            doc["orbit_evidence"] = [e.as_json() for e in self.orbit_evidence]
            doc["onsets"] = [o.as_json() for o in self.onsets]
            doc["periodic_without_orbit"] = [d.as_json() for d in self.drifts]
        return doc


def compare_cell(zeta0: float, p: float, published: tuple[Interval, ...] | None, s: np.ndarray,
                 window: tuple[float, float], layers: dict[str, tuple[tuple[Interval, ...], np.ndarray]],
                 evidence: CellEvidence | None, orbits: list[OrbitEvidence] | None = None,
                 drifts: tuple[RecordDrift, ...] = ()) -> CellComparison:
    """Compare one cell: ``layers`` maps a layer name to (its intervals, its periodic mask on ``s``).

    ``evidence`` (on the grid points inside ``window``) is needed for a readable cell; ``orbits``,
    the orbit evidence at those points where the store holds the cell's orbits; ``drifts``, the
    records of its periodic points without a stable orbit (:func:`pipeline.report.record_drift.cell_drifts`).
    """
    if published is None:
        rows = tuple(LayerAgreement(name, iv, None) for name, (iv, _) in layers.items())
        return CellComparison(zeta0, p, None, rows, ())
    ref = interval_mask(s, published, window)
    inside = interval_mask(s, [window], window)
    rows = tuple(LayerAgreement(name, iv, jaccard(ref, np.asarray(mask, dtype=bool) & inside))
                 for name, (iv, mask) in layers.items())
    if evidence is None:
        raise ValueError(f"cell zeta0 = {zeta0:g}, p = {p:g}: a readable cell needs its evidence")
    if orbits is None:
        return CellComparison(zeta0, p, tuple(published), rows, explain_cell(evidence))
    disagree = np.asarray(evidence.published, dtype=bool) != np.asarray(evidence.strict, dtype=bool)
    eps = EDGE_RTOL * max(1.0, float(np.max(np.abs(s), initial=0.0)))
    onsets = cell_onsets(zeta0, p, published, np.asarray(evidence.s), window, orbits, eps)
    return CellComparison(zeta0, p, tuple(published), rows, explain_cell(evidence),
                          tuple(orbits[i] for i in np.flatnonzero(disagree)), tuple(onsets), tuple(drifts))


def all_onsets(rows: list[CellComparison]) -> list[Onset]:
    """The published onsets of every cell with orbit evidence, in the rows' order."""
    return [o for r in rows for o in r.onsets]


def _with_orbits(rows: list[CellComparison]) -> bool:
    return any(r.orbit_evidence is not None for r in rows)


def layer_summary(rows: list[CellComparison], layer: str) -> tuple[float, int, int]:
    """(mean Jaccard, cells with Jaccard 1, readable cells) of one layer."""
    values = [a.jaccard for r in rows if r.published is not None for a in r.layers if a.layer == layer]
    return (float(np.mean(values)) if values else math.nan, sum(v == 1.0 for v in values), len(values))


def compare_json(rows: list[CellComparison], published: PublishedTable) -> str:
    """``{"source", "s_window", "summary": [{"layer", "mean_jaccard", "exact", "cells"}], "cells": [...]}``."""
    names = [a.layer for a in rows[0].layers] if rows else []
    summary = []
    for name in names:
        mean, exact, n = layer_summary(rows, name)
        summary.append({"layer": name, "mean_jaccard": mean, "exact": exact, "cells": n})
    doc = {"source": published.source, "s_window": list(published.s_window), "summary": summary,
           "cells": [r.as_json() for r in rows]}
    if _with_orbits(rows):
        th = best_threshold(all_onsets(rows))
        doc["small_torus"] = None if th is None else {
            "threshold": th.value, "explained": th.explained, "onsets": th.n, "all_explained": th.all_explained,
            "max_inside_ratio": th.max_inside, "min_outside_ratio": th.min_outside}
    return json.dumps(doc, indent=2, sort_keys=True)


def _point_runs(points: tuple[float, ...], grid: np.ndarray, decimals: int) -> str:
    """Grid points as runs of neighbours, e.g. ``"2.35–2.50, 3.10"``."""
    idx = sorted(int(np.argmin(np.abs(grid - x))) for x in points)
    runs: list[list[int]] = []
    for i in idx:
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return format_intervals([(float(grid[a]), float(grid[b])) for a, b in runs], decimals)


def compare_markdown(rows: list[CellComparison], published: PublishedTable, grid: np.ndarray) -> str:
    """The comparison as Markdown: a summary per layer, then one line per cell."""
    d = grid_decimals(grid)
    names = [a.layer for a in rows[0].layers] if rows else []
    lines = [f"# Table 1 compared with the published one (s in {window_text(published.s_window, d)})", "",
             f"Published: {published.source}", "",
             "Agreement is the Jaccard index over the grid points of s inside the window. "
             "This is a report, not a target: nothing was tuned to it.", "",
             "| layer | mean Jaccard | exact cells | readable cells |", "|---|---|---|---|"]
    for name in names:
        mean, exact, n = layer_summary(rows, name)
        lines.append(f"| {name} | {mean:.3f} | {exact} | {n} |")
    header = ["ζ0", "p", "published"] + names + ["explanation of the strict layer's differences"]
    lines += ["", "| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        pub = "(unreadable)" if r.published is None else format_intervals(r.published, d)
        cells = [f"{format_intervals(a.intervals, d)} ({'' if a.jaccard is None else f'J = {a.jaccard:.2f}'})"
                 .replace(" ()", "") for a in r.layers]
        why = "; ".join(f"{e.reason} at s = {_point_runs(e.s, grid, d)}: {e.detail}" for e in r.explanations)
        if r.published is not None and not r.explanations:
            why = "agrees"
        lines.append("| " + " | ".join([f"{r.zeta0:g}", f"{r.p:g}", pub] + cells + [why]) + " |")
    if _with_orbits(rows):
        lines += evidence_markdown(rows, d) + small_torus_markdown(all_onsets(rows), best_threshold(all_onsets(rows)))
        lines += drift_markdown(rows, lambda points: _point_runs(points, grid, d))
    return "\n".join(lines) + "\n"
