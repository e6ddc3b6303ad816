"""Continuations of a point's tori and chaotic sets, merged once their merge decision is stable.

Used by :mod:`rotorkernel.identify` (its module docstring gives the rule): the groups are continued
together in SIMD lanes (:func:`rotorkernel.ensemble`), :data:`CHUNK_REVS` revolutions at a time; after
each chunk a group joins an earlier one whose continuation its latest chunk lies on; the
continuation stops when no two unmerged groups could still meet, or at ``extend_revs``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .attractors import DEFAULT_GROUPING, SCALE_POINTS, GroupingSettings
from .classify import section_features
from .ensemble import ensemble
from .params import IEPS, ModelParams

#: Revolutions of one continuation chunk; 1000: the slow 2-band torus at zeta0 = 0.05, p = 2,
#: s = 3.0 changes the size of its 100-revolution windows over ~1000-2000 revolutions
#: (docs/census.md), so a chunk shorter than that cannot show two of its arcs meeting.
CHUNK_REVS = 1000

@dataclass(frozen=True)
class PointModel:
    """The model point and numerics the orbits and continuations run at."""

    s: float
    zeta0: float
    p: float
    params: ModelParams
    steps_per_rev: int
    max_steps_per_rev: int
    extend_revs: int


def _bbox_overlap(a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    """Whether the bounding boxes of ``a`` and ``b``, widened by ``margin``, overlap."""
    return bool(np.all(np.maximum(a.min(axis=0), b.min(axis=0)) <= np.minimum(a.max(axis=0), b.max(axis=0)) + margin))


def _bbox_within(a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    """Whether the bounding box of ``a`` lies within that of ``b`` widened by ``margin`` (a cheap
    necessary condition of :func:`rotorkernel.attractors.visited_by`)."""
    return bool(np.all(a.min(axis=0) >= b.min(axis=0) - margin) and np.all(a.max(axis=0) <= b.max(axis=0) + margin))


@njit(cache=True)
def within_kernel(points, orbit, limit):
    """1 if every row of ``points`` (n, m) lies within ``limit`` (max norm) of some row of ``orbit``, else 0.

    Stops at the first point with no row of ``orbit`` near it, and scans ``orbit`` for a point only
    until a near row is found.
    """
    for i in range(points.shape[0]):
        found = False
        for j in range(orbit.shape[0]):
            d = 0.0
            for c in range(points.shape[1]):
                d = max(d, abs(points[i, c] - orbit[j, c]))
                if d > limit:
                    break
            if d <= limit:
                found = True
                break
        if not found:
            return 0
    return 1


@njit(cache=True)
def gap_kernel(a):
    """Largest distance (max norm) from a row of ``a`` (n, m) to its nearest other row (0 for n < 2)."""
    worst = 0.0
    for i in range(a.shape[0]):
        best = np.inf
        for j in range(a.shape[0]):
            if j == i:
                continue
            d = 0.0
            for c in range(a.shape[1]):
                d = max(d, abs(a[i, c] - a[j, c]))
                if d >= best:
                    break
            best = min(best, d)
        if a.shape[0] > 1:
            worst = max(worst, best)
    return worst


def _within(points: np.ndarray, orbit: np.ndarray, limit: float) -> bool:
    """Whether every one of ``points`` lies within ``limit`` (max norm) of ``orbit``
    (:func:`rotorkernel.attractors.visited_by` with its limit given)."""
    return bool(within_kernel(np.ascontiguousarray(points), np.ascontiguousarray(orbit), float(limit)))


def continuation_scale(orbit: np.ndarray, k: int) -> float:
    """:func:`rotorkernel.attractors.orbit_scale` with the nearest-neighbour gap in a kernel."""
    if k > 0:
        return float(np.max(np.abs(orbit[k:] - orbit[:-k])))
    return float(gap_kernel(np.ascontiguousarray(orbit[:SCALE_POINTS])))


def _partition(latest, visited, margins, periods) -> list[list[int]]:
    """Groups of continued orbits: ``i`` joins the first earlier group one of whose members' whole
    continuation ``visited`` its ``latest`` chunk lies on, within that member's ``margins``
    (same record period only)."""
    out: list[list[int]] = []
    for i in range(len(latest)):
        target = None
        for m, group in enumerate(out):
            if any(periods[h] == periods[i] and latest[i] is not None and visited[h] is not None
                   and _bbox_within(latest[i], visited[h], margins[h]) and _within(latest[i], visited[h], margins[h])
                   for h in group):
                target = m
                break
        if target is None:
            out.append([i])
        else:
            out[target].append(i)
    return out


def _undecided(partition, latest, margins, periods) -> bool:
    """Whether two groups of ``partition`` with the same record period could still merge: the
    bounding boxes of their latest chunks overlap (widened by the larger merge margin). Groups
    in disjoint regions, or of different periods, are decided apart."""
    live = [[i for i in part if latest[i] is not None] for part in partition]
    return any(periods[i] == periods[j] and _bbox_overlap(latest[i], latest[j], max(margins[i], margins[j]))
               for a in range(len(live)) for b in range(a + 1, len(live)) for i in live[a] for j in live[b])


def continue_groups(point: PointModel, starts: np.ndarray, periods: list[int],
                    settings: GroupingSettings = DEFAULT_GROUPING) -> tuple[list[list[int]], int]:
    """Continue the groups starting at ``starts`` (G, 10) in lanes, CHUNK_REVS at a time, while two
    unmerged groups could still merge (:func:`_undecided`), up to ``extend_revs``.
    Returns (partition of 0..G-1, revolutions run)."""
    g = starts.shape[0]
    state = np.array(starts, dtype=np.float64)
    visited: list[np.ndarray | None] = [None] * g
    partition, revs, undecided = [[i] for i in range(g)], 0, True
    margins = [math.inf] * g
    while revs < point.extend_revs and len(partition) > 1 and undecided:
        chunk = min(CHUNK_REVS, point.extend_revs - revs)
        live = [i for i in range(g) if np.all(np.isfinite(state[i])) and 0.0 < state[i, IEPS] < 1.0]
        latest: list[np.ndarray | None] = [None] * g
        if live:
            r = ensemble(state[live], point.s, point.zeta0, point.p, point.params,
                         steps_per_rev=point.steps_per_rev, transient_revs=0, record_revs=chunk,
                         lyapunov=False, max_steps_per_rev=point.steps_per_rev)
            for j, i in enumerate(live):
                state[i] = r.final_state[j]
                if np.all(np.isfinite(r.section[j])):
                    latest[i] = section_features(r.section[j])
                    visited[i] = latest[i] if visited[i] is None else np.concatenate([visited[i], latest[i]])
        revs += chunk
        # a non-periodic orbit's scale is measured on its first SCALE_POINTS points: computed once
        margins = [margins[i] if k == 0 and math.isfinite(margins[i]) else
                   math.inf if v is None else settings.atol + settings.gap_factor * continuation_scale(v, k)
                   for i, (v, k) in enumerate(zip(visited, periods))]
        partition = _partition(latest, visited, margins, periods)
        undecided = _undecided(partition, latest, margins, periods)
    return partition, revs
