"""Attractors of one point identified by their orbits: Newton for periodic groups, continuations for the rest.

The direct grouping of :func:`rotorkernel.attractors.group_attractors` counts what is left of
unfinished transients as attractors: records that the strict rule calls period-k may still be
converging slowly onto one weakly attracting orbit, or be arcs of a slowly rotating k-band torus.
This module decides those cases with the orbit itself:

1. Every period-k group goes to :func:`rotorkernel.orbits.periodic_orbit` from the final state of
   its representative (a point on the section, tau = 2 pi n), and so does every quasi-periodic
   group whose record returns after some k <= 8 revolutions to within :data:`NEWTON_BAND` of its
   size (a slow spiral onto a weakly attracting k-cycle looks quasi-periodic over 100
   revolutions). A group whose solve converges to an orbit of least period k with every
   multiplier inside the unit circle is that *periodic attractor*; groups that converge to one
   orbit are one attractor (:func:`same_orbit`).
2. A period-k group whose orbit is unstable is not a periodic attractor: it circles the unstable
   orbit, a *torus* with k bands. One whose solve does not converge (no root, the wall, a root of
   lower period) is a *transient*, and so is any group whose k-cycle solve ends at the bearing
   wall or that lies there itself (:func:`at_wall`; not solved then): it creeps towards the wall. Other
   non-periodic groups are tori (quasi-periodic), chaotic sets (chaotic) or transients
   (undetermined, nonperiodic), as the classifier labelled them.
3. Tori and chaotic sets are continued where two or more of them remain (transients are not:
   they are no attractor): all in SIMD lanes, :data:`rotorkernel.continued.CHUNK_REVS`
   revolutions at a time, up to ``extend_revs``. After each chunk a group joins an earlier one
   when its latest chunk lies within ``atol + gap_factor x scale`` of everything the other's continuation has visited (the rule
   of :func:`rotorkernel.attractors.visited_by`). The continuation stops once the merge decision
   is stable: when no two unmerged groups of one record period have latest chunks whose bounding
   boxes overlap (they are in different regions and none is moving into another's), or when one
   group is left.

Orbit identity (:data:`ORBIT_MATCH`): two solves of one orbit return the same point of the cycle
to the Newton residual (1e-10) divided by the distance of the multipliers from 1 when they run at
the same step count, and to the step error of each (the n/2n check, at most
:data:`rotorkernel.refine.TOLERANCE` = 1e-4 each) when they run at different ones. Two groups are one
orbit when one cycle's points lie within twice that tolerance of the other's, in solver coordinates
(phi taken modulo 2 pi, :mod:`rotorkernel.shooting`). Distinct orbits closer than that cannot be
told apart by the step count either.

Everything is deterministic and per point: lanes are bitwise independent of their batch
(:mod:`rotorkernel.ensemble`), Newton runs one orbit at a time, and the decisions are taken in the
order of the groups' first members.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .attractors import DEFAULT_GROUPING, SOURCES, GroupingSettings, group_attractors
from .bands import band_widths
from .continued import PointModel, continue_groups
from .classify import Label, section_features
from .kinds import KIND_ORBIT, KIND_TORUS, KIND_TRANSIENT, kind_name, kind_of_label
from .newton import solve_fixed_point
from .orbits import ORBIT_TOLERANCE, WALL_EPS, outside_wall, periodic_orbit
from .params import IEPS, N_STATE
from .refine import TOLERANCE
from .shooting import RotorMap, journal_eps, to_solver, to_state

#: Largest distance (solver coordinates, max norm) between the cycles of two solves of one orbit:
#: twice the step error each may carry (module docstring).
ORBIT_MATCH = 2.0 * TOLERANCE
@dataclass(frozen=True)
class Identified:
    """One attractor of a point with its evidence.

    Attributes
    ----------
    kind : KIND_* code.
    period : least period of the orbit (kind ORBIT); for a torus around an unstable period-k
        orbit its band count k; else 0.
    code, record_period, lyapunov, size, section : the representative record's label code and
        period, Lyapunov exponent, size and section.
    members, sources : indices (into the caller's starts) and their :data:`SOURCES`.
    orbit : (10,) a point of the periodic orbit (NaN unless kind ORBIT).
    multipliers : (10,) complex Floquet multipliers of that orbit (kind ORBIT), or of the unstable
        period-k orbit a torus circles (kind TORUS with period k); NaN otherwise.
    continued_revs : revolutions the group was continued to decide merges (0: none needed).
    """

    kind: int
    period: int
    code: int
    record_period: int
    lyapunov: float
    size: float
    members: tuple[int, ...]
    sources: tuple[str, ...]
    section: np.ndarray
    orbit: np.ndarray
    multipliers: np.ndarray
    continued_revs: int

    @property
    def reached_by(self) -> tuple[str, ...]:
        return tuple(s for s in SOURCES if s in self.sources)

    @property
    def starts(self) -> int:
        """Ensemble starts that reached it."""
        return self.sources.count("ensemble")

    @property
    def kind_text(self) -> str:
        return kind_name(self.kind, self.period)


@dataclass(frozen=True)
class PointIdentified:
    """The identified attractors of one point and the starts that diverged."""

    attractors: tuple[Identified, ...]
    diverged: tuple[int, ...]
    n_ensemble: int

    @property
    def count(self) -> int:
        return len(self.attractors)


def orbit_cycle(point: PointModel, state: np.ndarray, period: int) -> np.ndarray:
    """The ``period`` points (solver coordinates) of the cycle through ``state``."""
    rotor = RotorMap(point.zeta0, point.p, point.params, point.steps_per_rev)
    z = to_solver(state)
    out = [z]
    for _ in range(period - 1):
        nxt = rotor.evaluate(out[-1], point.s, 1, False)
        out.append(np.full(N_STATE, np.nan) if nxt is None else nxt[0])
    return np.stack(out)


def same_orbit(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two cycles (k, 10) are one orbit: every point of each within ORBIT_MATCH of the other."""
    if a.shape != b.shape or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return False
    d = np.max(np.abs(a[:, None, :] - b[None, :, :]), axis=2)
    return bool(max(d.min(axis=1).max(), d.min(axis=0).max()) <= ORBIT_MATCH)


def _orbit(point: PointModel, state: np.ndarray, period: int):
    """:func:`rotorkernel.orbits.periodic_orbit` from ``state``, or the status of a quick solve that
    found no root. A Newton solve of at most :data:`QUICK_ITERATIONS` at the first step count comes
    first; only a root it finds goes to the full solve (n/2n check; a root that fails the check
    is solved again with refinement up to ``max_steps_per_rev``)."""
    rotor = RotorMap(point.zeta0, point.p, point.params, point.steps_per_rev)
    quick = solve_fixed_point(rotor.evaluate, to_solver(state), point.s, period=period, tolerance=ORBIT_TOLERANCE,
                              max_iterations=QUICK_ITERATIONS, admissible=outside_wall)
    if not quick.converged:
        return "wall" if journal_eps(quick.x) > WALL_EPS - WALL_MARGIN else "no-root"
    args = (to_state(quick.x), point.s, point.zeta0, point.p, point.params)
    orbit = periodic_orbit(*args, period=period, steps_per_rev=point.steps_per_rev,
                           max_steps_per_rev=point.steps_per_rev)
    if orbit.status == "steps-unconverged" and point.max_steps_per_rev > point.steps_per_rev:
        orbit = periodic_orbit(*args, period=period, steps_per_rev=point.steps_per_rev,
                               max_steps_per_rev=point.max_steps_per_rev)
    return orbit


def _solve(point: PointModel, state: np.ndarray, period: int):
    """(kind, period, orbit state, multipliers, solver status) of a period-``period`` group from its
    final ``state``.

    The solve runs at the first step count with its n/2n check (one level); only a root that fails
    that check is refined further (up to ``max_steps_per_rev``), so a solve that finds no root or
    ends at the wall is not repeated at every level. A root of least period d < k is solved again
    as the d-cycle it is.
    """
    nan = np.full(N_STATE, np.nan)
    if not np.all(np.isfinite(state)) or not 0.0 < state[IEPS] < 1.0:
        return KIND_TRANSIENT, 0, nan, nan + 0j, "no-root"
    orbit = _orbit(point, state, period)
    if not isinstance(orbit, str) and orbit.status == "lower-period" and orbit.minimal_period < period:
        # a spiral onto a d-cycle can pass the strict rule as period k (a multiple of d)
        period = orbit.minimal_period
        orbit = _orbit(point, orbit.state, period)
    if isinstance(orbit, str):
        return KIND_TRANSIENT, 0, nan, nan + 0j, orbit
    if orbit.status not in ("converged", "steps-unconverged") or orbit.minimal_period != period:
        return KIND_TRANSIENT, 0, nan, nan + 0j, orbit.status
    if not orbit.stable:  # a torus around it: its multipliers give the rotation number (kinds.rotation_number)
        return KIND_TORUS, period, nan, orbit.multipliers, orbit.status
    return KIND_ORBIT, period, orbit.state, orbit.multipliers, orbit.status


def _kind_first(kinds: list[int]) -> int:
    """The kind of a merged group: its first member's that is not a transient, else transient."""
    return next((k for k in kinds if k != KIND_TRANSIENT), KIND_TRANSIENT)


#: Newton iterations of the quick solve before the full one (:func:`_orbit`). From a record within
#: 5 % of its cycle the solve converges in 2 or 3 iterations where the orbit is hyperbolic (the test
#: points, tests/rotorkernel/test_identify.py); at the wall motions it stalls after the solver's 40
#: iterations (1.6 s each at zeta0 = 0.05, p = 2, s = 3.0), and a multiplier within 1e-3 of 1 slows
#: it to linear convergence. 12 leaves a factor 4 over the hyperbolic case.
QUICK_ITERATIONS = 12
#: Margin below WALL_EPS within which a solve's end counts as the wall (rotorkernel.orbits._failed).
WALL_MARGIN = 1e-3
#: Band width (relative to the size, :func:`rotorkernel.bands.band_widths`) below which a
#: quasi-periodic record is also solved for a period-k orbit: a record that returns after k
#: revolutions to within a tenth of its size may be a slow spiral onto a weakly attracting k-cycle
#: (zeta0 = 0.01, p = 3, s = 4.35, docs/census.md). 0.1 is 5x the k-band fraction (0.02) and half
#: the best k-step return of a generic torus of the paper study (about a fifth of its size).
NEWTON_BAND = 0.1


def at_wall(state: np.ndarray) -> bool:
    """Whether a state lies where the orbit solver does not go: within 1e-3 of WALL_EPS or beyond
    (the status "wall" of :func:`rotorkernel.orbits.periodic_orbit`). There the map is the identity in
    eps to within a multiplier of 1 +- 4e-4 (measured at zeta0 = 0.05, p = 2, s = 3.0 and zeta0 = 0.01,
    p = 3, s = 4.35, docs/census.md): the journal creeps along the wall, and a record there is a
    transient that the census does not resolve, whatever its label."""
    return bool(np.isfinite(state[IEPS]) and state[IEPS] > WALL_EPS - WALL_MARGIN)


def band_period(att) -> int:
    """The period a non-periodic group is solved for: the least k <= 8 whose band width of a
    quasi-periodic record is <= NEWTON_BAND (0 if none); 1 for a record the classifier left
    undetermined or nonperiodic (still creeping: it may be spiralling onto a fixed point, whose
    1-step return is not small); 0 for a chaotic one."""
    if att.code in (Label.UNDETERMINED, Label.NONPERIODIC):
        return 1
    if att.code != Label.QUASI_PERIODIC:
        return 0
    w = band_widths(section_features(att.section))
    inside = np.flatnonzero(w <= NEWTON_BAND)
    return int(inside[0]) + 1 if inside.size else 0


@dataclass
class _Group:
    """A group being identified: its direct groups' members, kind, period, orbit and multipliers."""

    members: list[int]
    kinds: list[int]
    period: int
    orbit: np.ndarray
    multipliers: np.ndarray
    cycle: np.ndarray | None
    continued: int = 0


def _solved_groups(direct, finals: np.ndarray, point: PointModel) -> list[_Group]:
    """One _Group per direct group, periodic ones solved and merged by orbit."""
    out: list[_Group] = []
    for att in direct.attractors:
        k = att.period if att.period > 0 else band_period(att)
        nan, final = np.full(N_STATE, np.nan), finals[att.members[0]]
        kind, period, state, mu = kind_of_label(att.code), 0, nan, nan + 0j
        if at_wall(final):  # no orbit is solved there (the solver's wall)
            kind = KIND_TRANSIENT
        elif k > 0:
            kind, period, state, mu, status = _solve(point, final, k)
            if status == "wall":
                kind, period = KIND_TRANSIENT, 0
            elif att.period == 0 and kind != KIND_ORBIT:  # no stable k-cycle: the record's own label
                kind, period = kind_of_label(att.code), 0
        cycle = orbit_cycle(point, state, period) if kind == KIND_ORBIT else None
        twin = next((g for g in out if cycle is not None and g.cycle is not None and g.period == period
                     and same_orbit(g.cycle, cycle)), None)
        if twin is None:
            out.append(_Group(list(att.members), [kind], period, state, mu, cycle))
        else:
            twin.members = sorted(twin.members + list(att.members))
            twin.kinds.append(kind)
    return out


def _merge_continued(groups: list[_Group], direct, finals, classifications, point, settings) -> list[_Group]:
    """The groups that are no periodic attractor, continued and merged (:func:`continue_groups`)."""
    rest = [i for i, g in enumerate(groups) if g.cycle is None and _kind_first(g.kinds) != KIND_TRANSIENT]
    if len(rest) < 2:
        return groups
    starts = np.stack([finals[groups[i].members[0]] for i in rest])
    periods = [int(classifications[groups[i].members[0]].period) for i in rest]
    partition, revs = continue_groups(point, starts, periods, settings)
    merged = [g for i, g in enumerate(groups) if i not in rest]
    for part in partition:
        parts = [groups[rest[j]] for j in part]
        head = parts[0]
        members = sorted(m for g in parts for m in g.members)
        kinds = [k for g in parts for k in g.kinds]
        merged.append(_Group(members, kinds, head.period, head.orbit, head.multipliers, None, revs))
    return sorted(merged, key=lambda g: g.members[0])


def identify_attractors(sections, finals, classifications, sources, point: PointModel,
                        settings: GroupingSettings = DEFAULT_GROUPING) -> PointIdentified:
    """The attractors of one point, identified by their orbits (module docstring).

    Parameters
    ----------
    sections : (n, R, 10) recorded section of each start; finals : (n, 10) their final states.
    classifications, sources : as for :func:`rotorkernel.attractors.group_attractors`.
    point : the model point and the numerics of the orbit solves and continuations.
    """
    sections = np.asarray(sections, dtype=np.float64)
    finals = np.asarray(finals, dtype=np.float64)
    direct = group_attractors(sections, classifications, sources, settings)
    groups = _merge_continued(_solved_groups(direct, finals, point), direct, finals, classifications, point, settings)
    found = []
    for g in groups:
        rep = g.members[0]
        c = classifications[rep]
        kind = KIND_ORBIT if g.cycle is not None else _kind_first(g.kinds)
        found.append(Identified(kind, g.period if kind in (KIND_ORBIT, KIND_TORUS) else 0, int(c.code), int(c.period),
                                float(c.lyapunov), float(c.spread), tuple(g.members),
                                tuple(sources[m] for m in g.members), sections[rep].copy(),
                                np.array(g.orbit, dtype=np.float64), np.array(g.multipliers, dtype=np.complex128),
                                int(g.continued)))
    return PointIdentified(tuple(found), direct.diverged, direct.n_ensemble)
