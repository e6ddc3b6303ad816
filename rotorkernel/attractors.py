"""Distinct attractors among the recorded sections of several starts at one point.

Several starts at one (zeta0, p, s) (the upward sweep, the downward sweep, an ensemble of random
starts) each end in a recorded section of ``R`` revolutions. This module groups those records into
distinct attractors by comparing the sections themselves, not only their labels: two period-2
orbits of different size are two attractors, and a torus and a k-cycle near it are two attractors.

Rule
----
Each record is reduced to the classifier's features ``x0, y0, x2, y2, eps, cos(phi), sin(phi)``
(:func:`rotorkernel.classify.section_features`; the unbounded attitude angle is compared only
through its cosine and sine). Two records ``A`` and ``B`` belong to the same attractor when

1. their classifications agree on the period: both period-k with the same k, or both
   non-periodic (a periodic record never joins a non-periodic one, so a torus hugging a k-cycle
   stays apart from the cycle). Non-periodic labels (quasi-periodic, chaotic, undetermined,
   nonperiodic) are not told apart here: they rest on a finite-time Lyapunov estimate that
   scatters between starts on the same torus by more than its zero tolerance, and
2. their point sets are close: the symmetric Hausdorff distance ``H(A, B)`` (max norm over
   features) is at most ``tolerance(A, B)``.

The tolerance depends on what kind of record is compared:

*Periodic records* are k points visited in turn; records of the same cycle differ only by what is
left of their transients. The classifier accepts a record as period-k while it is within
``creep_rtol`` (5 %) of its cycle (:class:`rotorkernel.classify.ClassifySettings`), so
``tolerance = atol + periodic_rtol * max(size_A, size_B)`` with ``periodic_rtol`` = 2 x 5 % (each
record may sit up to 5 % from the common cycle). Two period-2 orbits whose sizes differ by more
than 10 % are therefore different attractors.

*Non-periodic records* (tori, chaos, undetermined, nonperiodic) sample an invariant set at ``R``
points; two samplings of the same set do not share points, and their Hausdorff distance is of the
order of the sampling gap. The gap is measured on the records themselves: ``gap(A)`` is the
largest distance from a point of ``A`` to its nearest other point of ``A``. Then
``tolerance = atol + gap_factor * max(gap_A, gap_B)``, where ``gap_factor`` = 2 covers that a
point of one sampling can lie anywhere within a gap of the other (at most one gap away; the
factor 2 allows for the largest gap of a rotation being up to twice the nearest-neighbour gap,
three-gap theorem) -- and never more than ``max_rtol`` (25 %) of the larger size, so that a
sparse record cannot swallow a different attractor.

*Slow tori.* A record can meet the strict period-k rule over its ``R`` revolutions and still
drift: at zeta0 = 0.05, p = 2, s = 3.0 (600 steps per revolution) the 2-step return distance
stays at 4e-4 of the size for thousands of revolutions while the size of successive
100-revolution windows wanders between 1.48 and 2.0; five such records from different random
starts are 0.37..1.27 apart (Hausdorff), yet every point of each lies within 3.1e-4 of one
8000-revolution orbit of the first. They are arcs of one slowly rotating 2-band torus. Tori that
the rule calls quasi-periodic do the same when their rotation is slow (at s = 4.55 of the same
cell, 12 records of one size, 11.24, were 12 groups by the direct test). So when the caller
supplies an ``extension`` (a record continued for ``extend_revs`` revolutions from its final
state), every group is continued once, and two same-period groups are merged when the last
``TAIL_POINTS`` points of one continuation lie within ``atol + gap_factor * scale`` of the other
continuation, ``scale`` being its sampling scale along the attractor: its largest k-step return
for period k, or its nearest-neighbour gap for a non-periodic one. Comparing the tails of both
continuations, not the records, leaves what remains of the transients 8000 revolutions further
behind. Without an extension such records stay separate attractors (an over-count).

Records that diverged (non-finite rows) are not attractors; they are counted separately.

Grouping is the transitive closure of "same attractor" over all pairs (connected components), so it
does not depend on the order of the starts. An attractor's representative is its first member in
input order (the caller lists up, then down, then ensemble members), whose section, label and size
it reports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .classify import DEFAULT_SETTINGS, Classification, Label, section_features
from .defaults import DEFAULT_EXTEND_REVS
from .ensemble import ensemble
from .params import ModelParams

#: Where a start came from: the upward sweep, the downward sweep, or a random ensemble member.
SOURCES = ("up", "down", "ensemble")
#: Points of a continued orbit compared with another (its last ones: the furthest from any transient).
TAIL_POINTS = 1000
#: Points of a continued orbit its sampling scale is measured on (a 1000 x 1000 distance matrix).
SCALE_POINTS = 1000
#: Points compared at once with a whole continued orbit (bounds the memory of a distance block).
DISTANCE_CHUNK = 100


@dataclass(frozen=True)
class GroupingSettings:
    """Tolerances of :func:`group_attractors` (see the module docstring for their origin).

    Attributes
    ----------
    periodic_rtol : largest Hausdorff distance between two records of the same periodic
        attractor, relative to the larger size. 0.1 = 2 x the classifier's ``creep_rtol``.
    gap_factor : largest Hausdorff distance between two samplings of the same non-periodic
        attractor, in units of the larger of their nearest-neighbour gaps. 2 (three-gap theorem).
    max_rtol : cap on the non-periodic tolerance, relative to the larger size. 0.25.
    atol : absolute floor (clearance units), the classifier's ``atol`` (1e-6).
    """

    periodic_rtol: float = 2 * DEFAULT_SETTINGS.creep_rtol
    gap_factor: float = 2.0
    max_rtol: float = 0.25
    atol: float = DEFAULT_SETTINGS.atol

    def __post_init__(self) -> None:
        for name in ("periodic_rtol", "gap_factor", "max_rtol", "atol"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
                raise ValueError(f"GroupingSettings.{name} = {value!r}: must be a finite number > 0")


DEFAULT_GROUPING = GroupingSettings()


@dataclass(frozen=True)
class Attractor:
    """One distinct attractor at a point.

    Attributes
    ----------
    code, period : the representative's label (:mod:`rotorkernel.classify` codes).
    lyapunov : the representative's largest Lyapunov exponent (per revolution; NaN if none).
    size : the representative's size (classifier ``spread``, clearance units).
    members : indices (into the caller's list of starts) of the records in this attractor.
    sources : the source (:data:`SOURCES`) of each member, same order.
    section : (R, 10) the representative's recorded section.
    """

    code: int
    period: int
    lyapunov: float
    size: float
    members: tuple[int, ...]
    sources: tuple[str, ...]
    section: np.ndarray

    @property
    def reached_by(self) -> tuple[str, ...]:
        """The distinct sources that reached it, in :data:`SOURCES` order."""
        return tuple(s for s in SOURCES if s in self.sources)

    def share(self, n_ensemble: int) -> float:
        """Fraction of the ``n_ensemble`` ensemble starts that reached it (NaN if there were none)."""
        if n_ensemble <= 0:
            return math.nan
        return self.sources.count("ensemble") / n_ensemble


@dataclass(frozen=True)
class PointAttractors:
    """The distinct attractors of one point and the starts that diverged."""

    attractors: tuple[Attractor, ...]
    diverged: tuple[int, ...]
    n_ensemble: int

    @property
    def count(self) -> int:
        return len(self.attractors)


def hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric Hausdorff distance (max norm) between point sets ``a`` (n, m) and ``b`` (l, m)."""
    d = np.max(np.abs(a[:, None, :] - b[None, :, :]), axis=2)
    return float(max(d.min(axis=1).max(), d.min(axis=0).max()))


def sampling_gap(a: np.ndarray) -> float:
    """Largest distance (max norm) from a point of ``a`` to its nearest other point of ``a``."""
    d = np.max(np.abs(a[:, None, :] - a[None, :, :]), axis=2)
    np.fill_diagonal(d, np.inf)
    return float(d.min(axis=1).max())


def _tolerance(ca: Classification, cb: Classification, gap_a: float, gap_b: float,
               settings: GroupingSettings) -> float:
    size = max(ca.spread, cb.spread)
    if ca.period > 0:
        return settings.atol + settings.periodic_rtol * size
    return settings.atol + min(settings.gap_factor * max(gap_a, gap_b), settings.max_rtol * size)


def same_attractor(za: np.ndarray, zb: np.ndarray, ca: Classification, cb: Classification,
                   settings: GroupingSettings = DEFAULT_GROUPING) -> bool:
    """Whether two feature records (n, 7) with their classifications are one attractor."""
    if ca.period != cb.period:
        return False
    gaps = (0.0, 0.0) if ca.period > 0 else (sampling_gap(za), sampling_gap(zb))
    return hausdorff(za, zb) <= _tolerance(ca, cb, *gaps, settings)


def _components(n: int, linked) -> list[list[int]]:
    """Connected components of the graph on 0..n-1 with edges ``linked(i, j)``, by first member."""
    root = list(range(n))

    def find(i: int) -> int:
        while root[i] != i:
            root[i] = root[root[i]]
            i = root[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            if find(i) != find(j) and linked(i, j):
                root[find(j)] = find(i)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    return sorted(groups.values(), key=lambda g: g[0])


def orbit_scale(orbit: np.ndarray, k: int) -> float:
    """Sampling scale of a long feature orbit: its largest k-step return (period k > 0), or else the
    nearest-neighbour gap of its first :data:`SCALE_POINTS` points (an upper bound of the whole
    orbit's gap, which can only be smaller)."""
    if k > 0:
        return float(np.max(np.abs(orbit[k:] - orbit[:-k])))
    return sampling_gap(orbit[:SCALE_POINTS])


def visited_by(points: np.ndarray, orbit: np.ndarray, k: int, settings: GroupingSettings = DEFAULT_GROUPING) -> bool:
    """Whether every one of ``points`` lies within ``atol + gap_factor * orbit_scale(orbit, k)`` of ``orbit``."""
    if orbit.shape[0] <= max(k, 1) or not (np.all(np.isfinite(orbit)) and np.all(np.isfinite(points))):
        return False
    limit = settings.atol + settings.gap_factor * orbit_scale(orbit, k)
    for chunk in range(0, points.shape[0], DISTANCE_CHUNK):
        block = points[chunk:chunk + DISTANCE_CHUNK]
        nearest = np.max(np.abs(block[:, None, :] - orbit[None, :, :]), axis=2).min(axis=1)
        if nearest.max() > limit:
            return False
    return True


def _merge_extended(groups, classifications, live, extension, settings) -> list[list[int]]:
    """Merge same-period groups whose continued orbits meet (see the module docstring).

    Only groups with a same-period partner are continued, all in one ``extension`` call.
    """
    periods = [classifications[live[g[0]]].period for g in groups]
    need = [i for i, k in enumerate(periods) if periods.count(k) > 1]
    if not need:
        return [list(g) for g in groups]
    continued = np.asarray(extension([live[groups[i][0]] for i in need]), dtype=np.float64)
    orbits = {i: section_features(o) for i, o in zip(need, continued)}
    merged: list[list[int]] = []
    heads: list[int] = []  # index into groups of each merged group's first group
    for i, g in enumerate(groups):
        target = None
        if i in orbits:
            for m, h in enumerate(heads):
                if h in orbits and periods[h] == periods[i] and \
                        visited_by(orbits[i][-TAIL_POINTS:], orbits[h], periods[i], settings):
                    target = m
                    break
        if target is None:
            merged.append(list(g))
            heads.append(i)
        else:
            merged[target] = sorted(merged[target] + list(g))
    return merged


def group_attractors(sections, classifications, sources, settings: GroupingSettings = DEFAULT_GROUPING,
                     extension=None) -> PointAttractors:
    """Group the records of several starts at one point into distinct attractors.

    Parameters
    ----------
    sections : (n, R, 10) recorded section of each start.
    classifications : n :class:`Classification` of those records (same settings for all).
    sources : n entries of :data:`SOURCES`.
    settings : tolerances.
    extension : optional callable ``extension(indices) -> (len(indices), L, 10)`` giving the
        records ``indices`` continued for L revolutions from their final states (see "Slow tori"
        in the module docstring); :func:`ensemble_extension` makes one.

    Returns
    -------
    PointAttractors, attractors ordered by their first member.
    """
    sections = np.asarray(sections, dtype=np.float64)
    n = len(classifications)
    if sections.ndim != 3 or sections.shape[0] != n or len(sources) != n:
        raise ValueError(f"sections {sections.shape}, {n} classifications and {len(sources)} sources: "
                         "need (n, R, 10) sections with one classification and one source per start")
    bad = sorted(set(sources) - set(SOURCES))
    if bad:
        raise ValueError(f"sources {bad}: each must be one of {SOURCES}")
    live = [i for i in range(n) if classifications[i].code not in (Label.DIVERGED, Label.NOT_RUN)
            and np.all(np.isfinite(sections[i]))]
    feats = [section_features(sections[i]) for i in live]
    cls = [classifications[i] for i in live]
    gaps = [0.0 if c.period > 0 else sampling_gap(z) for z, c in zip(feats, cls)]  # once per record

    def linked(a: int, b: int) -> bool:
        return cls[a].period == cls[b].period and \
            hausdorff(feats[a], feats[b]) <= _tolerance(cls[a], cls[b], gaps[a], gaps[b], settings)

    groups = _components(len(live), linked)
    if extension is not None:
        groups = _merge_extended(groups, classifications, live, extension, settings)
    found = []
    for g in groups:
        members = tuple(live[k] for k in g)
        c = classifications[members[0]]
        found.append(Attractor(int(c.code), int(c.period), float(c.lyapunov), float(c.spread), members,
                               tuple(sources[m] for m in members), sections[members[0]].copy()))
    diverged = tuple(i for i in range(n) if i not in set(live))
    return PointAttractors(tuple(found), diverged, list(sources).count("ensemble"))


def ensemble_extension(final_states, s: float, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
                       steps_per_rev: int, extend_revs: int = DEFAULT_EXTEND_REVS):
    """An ``extension`` for :func:`group_attractors`: ``extend_revs`` revolutions recorded from the
    final states of the requested records, integrated together in SIMD lanes (:func:`ensemble`,
    without step refinement, as the study's sweeps)."""
    def extension(indices) -> np.ndarray:
        starts = np.asarray([final_states[i] for i in indices], dtype=np.float64)
        r = ensemble(starts, s, zeta0, p, params, steps_per_rev=steps_per_rev, transient_revs=0,
                     record_revs=extend_revs, lyapunov=False, max_steps_per_rev=steps_per_rev)
        return r.section
    return extension
