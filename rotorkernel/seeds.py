"""Branches started from periodic attractors ("seeds") that no followed branch passes through.

A seed is a periodic attractor found outside the continuation, with its k points on the
section (the model's layout): a grid point the sweep's classification labels period-k (the
last k section points of its record), or a stable period-k orbit the attractor census
identified (:func:`orbit_seed`: the cycle through the census's orbit point). It starts a new
branch when the orbit is on none of the branches already followed in its cell: its points are
compared, in solver coordinates (phi modulo 2 pi is automatic there), with each branch of a
period dividing k, between the branch points of every stretch of the branch that crosses the
seed's s, along the cubic through them with their tangents (:func:`near_track`). A seed off every branch is solved by Newton at its s
(:func:`rotorkernel.newton.solve_fixed_point`, P^k, at the step count the seed was computed at
if above the branches': near the wall the sweep refines), compared again as a solved orbit, and continued in both directions
(:func:`rotorkernel.branches.continue_orbit`); later seeds are compared with these branches
too, so an orbit gives one pair of branches however many grid points it covers. A seed's
branch is followed until it has been unstable for SEED_UNSTABLE_SPAN in s, and cut where it
joins a branch followed before it (:func:`until_joined`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .branch_data import ContinuationSettings
from .branches import OrbitBranch, continue_orbit
from .newton import solve_fixed_point
from .orbits import ORBIT_TOLERANCE, lower_period, outside_wall
from .params import N_STATE, ModelParams
from .shooting import RotorMap, differences_for, to_solver, to_state

#: A seed lies on a branch when one of its points is within this max-norm distance (solver
#: coordinates, clearance units and their tau-derivatives) of the branch interpolated at its s.
#: It covers the interpolation between branch points (a cubic with their tangents, fourth order
#: in arclength steps of up to 0.3) and a converged sweep's remaining transient (its n/2n tolerance is 1e-4);
#: distinct coexisting orbits of the study lie O(0.1) and more apart.
SEED_DISTANCE = 0.02
#: A seed's branch is followed in each direction until it has been unstable for this far in s
#: (ContinuationSettings.unstable_span): what a seed adds is an attractor, i.e. the stable
#: stretch of its branch and the bifurcations that end it; a quarter of a unit of s beyond
#: them (five grid steps) also catches a stretch that turns stable again soon after. The
#: unstable rest of the branch is not followed (it cost most of the stage's time: a seed below
#: a cell's first orbit retraced the whole period-1 branch, 0.05 to 6).
SEED_UNSTABLE_SPAN = 0.25
#: Newton iterations for a seed: a converged sweep attractor lies within its 1e-4 step tolerance
#: of the orbit, where Newton needs 3 to 5; the near-wall "period-2" labels of the paper study
#: (eps ~ 0.98, s 0.55 to 0.95), which end on the wall with residual 1.4e-5, used all 40.
SEED_NEWTON_ITERATIONS = 12
#: Slow Newton iterations in a row (:data:`rotorkernel.newton.SLOW_FACTOR`) after which a seed's solve
#: gives up. In the paper study the one seed off every branch that solves is a converged orbit of the
#: sweep, whose record repeats to 1e-10 and better, and it takes one iteration. Of the 496 that do not
#: (all period-2 labels: the near-wall ones above, and those of p >= 1 between s 2.35 and 4.55, whose
#: records repeat only to 1e-6 to 5e-3 and barely contract along the record), 15 start where the map
#: is not defined and 481 crept through all 12 iterations, their residual falling by 0.5 to 0.9 per
#: iteration or not at all. With this limit 480 stop "slow" after 3 to 11 Jacobians (467 after at
#: most 8) and one runs to the 12: their solves took 3.7 s against 18.4 s, one pass in one process, and
#: no seed's outcome changed (docs/orbits.md, "Seeds that do not solve").
SEED_SLOW_ITERATIONS = 2


@dataclass(frozen=True)
class Seed:
    """A periodic attractor at ``s``: its ``period`` points on the section (model layout; a sweep
    point's last ``period`` section points, or a census orbit's cycle) and the steps per revolution
    they were computed at (the sweep refines near the wall)."""

    s: float
    period: int
    points: np.ndarray
    steps_per_rev: int = 600


@dataclass(frozen=True)
class SeedOutcome:
    """What the seeds of a cell gave: new branches; how many seeds were on a branch, not solved, or
    left (off every branch, but the cell already had ``max_branches``)."""

    branches: tuple[OrbitBranch, ...]
    on_branch: int
    not_solved: int
    left: int = 0


def orbit_seed(state, s: float, period: int, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
               steps_per_rev: int) -> Seed | None:
    """The seed of the period-``period`` orbit through ``state`` (model layout, on the section: tau = 0)
    at ``s``: the rest of its cycle, each point one revolution of the map at ``steps_per_rev`` from
    the one before, then ``state`` itself, last (a seed's last point is where Newton starts).

    What a census orbit gives (the census stores one point of its cycle): a period-2 orbit's
    other point is where a branch's stored point may lie. None if the state is not finite or a
    revolution leaves the domain.
    """
    u = np.asarray(state, dtype=np.float64)
    if u.shape != (N_STATE,) or not np.all(np.isfinite(u)):
        return None
    rotor = RotorMap(float(zeta0), float(p), params, int(steps_per_rev))
    cycle = [to_solver(u)]
    for _ in range(int(period) - 1):
        nxt = rotor.evaluate(cycle[-1], float(s), 1, False)
        if nxt is None:
            return None
        cycle.append(nxt[0])
    points = np.vstack([to_state(np.stack(cycle[1:])), u[None, :]]) if period > 1 else u[None, :].copy()
    return Seed(float(s), int(period), points, int(steps_per_rev))


#: Largest imaginary part of a root of the cubic's s taken as real (:func:`_hermite_at`): a double
#: root, where the branch turns in s at a point, is found to about the square root of rounding.
ROOT_IMAG = 1e-6


def track(branch: OrbitBranch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The branch's points as (s, solver coordinates, unit tangents in (z, s)), what :func:`near_track`
    compares with."""
    pts = branch.branch.points
    return (np.array([pt.s for pt in pts]), to_solver(np.array([pt.state for pt in pts])),
            np.array([pt.tangent for pt in pts]))


def _hermite_at(y_a: np.ndarray, y_b: np.ndarray, t_a: np.ndarray, t_b: np.ndarray, s: float) -> list[np.ndarray]:
    """The points of the cubic Hermite curve from y_a to y_b (tangents t_a, t_b, scaled by the chord
    length) whose s (last component) is ``s``: its error is fourth order in the step, where the
    straight chord's is second order and reached SEED_DISTANCE at the smooth exponents' steps."""
    d = y_b - y_a
    h = float(np.linalg.norm(d))
    t_a = t_a if t_a @ d >= 0 else -t_a  # both along the chord: the branch's direction of travel
    t_b = t_b if t_b @ d >= 0 else -t_b
    # y(r) = y_a + r h t_a + r^2 (3 d - h (2 t_a + t_b)) + r^3 (h (t_a + t_b) - 2 d), r in [0, 1]
    c1, c2, c3 = h * t_a, 3.0 * d - h * (2.0 * t_a + t_b), h * (t_a + t_b) - 2.0 * d
    out = [y for y in (y_a, y_b) if y[-1] == s]  # an end at s (np.roots of a zero cubic gives none)
    roots = np.roots([c3[-1], c2[-1], c1[-1], y_a[-1] - s]) if h > 0 else np.array([])
    for r in roots:  # a double root (a fold at an end) comes back with a small imaginary part
        if abs(r.imag) <= ROOT_IMAG and -ROOT_IMAG <= r.real <= 1.0 + ROOT_IMAG:
            r = min(max(r.real, 0.0), 1.0)
            out.append(y_a + r * c1 + r * r * c2 + r ** 3 * c3)
    return out


def near_track(points_z: np.ndarray, s: float, tracked: tuple[np.ndarray, np.ndarray, np.ndarray]) -> bool:
    """One of ``points_z`` (solver coordinates) is within SEED_DISTANCE of the tracked branch at ``s``
    (the branch between its points: the cubic through them with their tangents, :func:`_hermite_at`)."""
    s_pts, z_pts, t_pts = tracked
    if len(s_pts) == 1:
        z = z_pts if s_pts[0] == s else z_pts[:0]
    else:
        lo, hi = s_pts[:-1], s_pts[1:]
        found = []
        for i in np.flatnonzero((lo - s) * (hi - s) <= 0):
            y_a, y_b = np.append(z_pts[i], s_pts[i]), np.append(z_pts[i + 1], s_pts[i + 1])
            found += [y[:-1] for y in _hermite_at(y_a, y_b, t_pts[i], t_pts[i + 1], s)]
        z = np.array(found).reshape(-1, z_pts.shape[1])
    if not len(z):
        return False
    return bool(np.min(np.max(np.abs(points_z[None, :, :] - z[:, None, :]), axis=2)) <= SEED_DISTANCE)


def on_branch(points_z: np.ndarray, s: float, branch: OrbitBranch) -> bool:
    """One of ``points_z`` (solver coordinates) is within SEED_DISTANCE of ``branch`` interpolated at ``s``."""
    return near_track(points_z, s, track(branch))


def _covered(points_z: np.ndarray, s: float, period: int, tracks) -> bool:
    """On one of ``tracks`` ((period, track) pairs) of a period dividing ``period``."""
    return any(period % k == 0 and near_track(points_z, s, t) for k, t in tracks)


def until_joined(ob: OrbitBranch, tracks) -> OrbitBranch:
    """``ob`` up to its first point on one of ``tracks`` (stop "joined"): from there on it would
    retrace that branch and report its bifurcations again. ``ob`` itself if it joins none."""
    pts = ob.branch.points
    z = to_solver(np.array([pt.state for pt in pts]))
    for i in range(1, len(pts)):
        if _covered(z[i:i + 1], pts[i].s, ob.period, tracks):
            branch = dataclasses.replace(ob.branch, points=pts[:i + 1], stop="joined",
                                         bifurcations=tuple(b for b in ob.branch.bifurcations if b.index < i))
            return dataclasses.replace(ob, branch=branch, converged=ob.converged[:i + 1],
                                       point_steps=ob.point_steps[:i + 1])
    return ob


def seed_branches(seeds, followed, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
                  settings: ContinuationSettings, steps_per_rev: int, max_steps_per_rev: int,
                  max_branches: int | None = None, origin: str = "seed") -> SeedOutcome:
    """The branches of the ``seeds`` (in their order) that lie on none of ``followed`` nor on each other,
    at most ``max_branches`` new ones (the seeds beyond are counted as ``left``), each followed
    until it has been unstable for SEED_UNSTABLE_SPAN in s (or to the s-range's ends).

    ``origin``: the new branches' :attr:`rotorkernel.branches.OrbitBranch.origin` ("seed" for the
    sweep's periodic points, "census" for the census's orbits)."""
    settings = dataclasses.replace(settings, unstable_span=SEED_UNSTABLE_SPAN)
    new: list[OrbitBranch] = []
    tracks = [(b.period, track(b)) for b in followed]
    on, failed, left = 0, 0, 0
    for seed in seeds:
        if max_branches is not None and len(new) + 2 > max_branches:
            left += 1
            continue
        z = to_solver(np.asarray(seed.points, dtype=np.float64))
        if _covered(z, seed.s, seed.period, tracks):
            on += 1
            continue
        rotor = RotorMap(float(zeta0), float(p), params, max(int(seed.steps_per_rev), int(steps_per_rev)),
                         differences_for(p))
        sol = solve_fixed_point(rotor.evaluate, z[-1], seed.s, period=seed.period, tolerance=ORBIT_TOLERANCE,
                                admissible=outside_wall, max_iterations=SEED_NEWTON_ITERATIONS,
                                slow_limit=SEED_SLOW_ITERATIONS)
        if not sol.converged:
            failed += 1
            continue
        period = lower_period(rotor, sol.x, seed.s, seed.period)
        if _covered(sol.x[None, :], seed.s, period, tracks):
            on += 1
            continue
        for direction in (+1, -1):
            ob = continue_orbit(to_state(sol.x), seed.s, direction, zeta0, p, params, period=period, settings=settings,
                                steps_per_rev=steps_per_rev, max_steps_per_rev=max_steps_per_rev,
                                start_steps_per_rev=rotor.steps_per_rev)
            if ob is not None and len(ob.branch.points) > 1:
                new.append(dataclasses.replace(until_joined(ob, tracks), origin=origin))
        tracks += [(b.period, track(b)) for b in new[len(tracks) - len(followed):]]
    return SeedOutcome(tuple(new), on, failed, left)
