"""Branches started from the sweep's periodic attractors ("seeds") that no followed branch passes through.

A seed is a grid point the sweep's classification labels period-k, with the last k section
points of its record (the model's layout). It starts a new branch when the orbit is on none
of the branches already followed in its cell: its points are compared, in solver coordinates
(phi modulo 2 pi is automatic there), with each branch of a period dividing k, interpolated
linearly in s on every stretch of the branch that crosses the seed's s. A seed off every
branch is solved by Newton at its s (:func:`rotorkernel.newton.solve_fixed_point`, P^k, the
study's step count), compared again as a solved orbit, and continued in both directions
(:func:`rotorkernel.branches.continue_orbit`); later seeds are compared with these branches
too, so an orbit gives one pair of branches however many grid points it covers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .branch_data import ContinuationSettings
from .branches import OrbitBranch, continue_orbit
from .newton import solve_fixed_point
from .orbits import ORBIT_TOLERANCE, lower_period, outside_wall
from .params import ModelParams
from .shooting import RotorMap, to_solver, to_state

#: A seed lies on a branch when one of its points is within this max-norm distance (solver
#: coordinates, clearance units and their tau-derivatives) of the branch interpolated at its s.
#: It covers the linear interpolation between branch points (arclength steps <= 0.05, O(1e-3)
#: off the curve) and a converged sweep's remaining transient (its n/2n tolerance is 1e-4);
#: distinct coexisting orbits of the study lie O(0.1) and more apart.
SEED_DISTANCE = 0.02


@dataclass(frozen=True)
class Seed:
    """A sweep point labelled period-``period``: its s and the last ``period`` section points (model layout)."""

    s: float
    period: int
    points: np.ndarray


@dataclass(frozen=True)
class SeedOutcome:
    """What the seeds of a cell gave: new branches; how many seeds were on a branch, not solved, or
    left (off every branch, but the cell already had ``max_branches``)."""

    branches: tuple[OrbitBranch, ...]
    on_branch: int
    not_solved: int
    left: int = 0


def on_branch(points_z: np.ndarray, s: float, branch: OrbitBranch) -> bool:
    """One of ``points_z`` (solver coordinates) is within SEED_DISTANCE of ``branch`` at ``s``."""
    pts = branch.branch.points
    s_pts = np.array([pt.s for pt in pts])
    z_pts = to_solver(np.array([pt.state for pt in pts]))
    if len(pts) == 1:
        crossings = [(0, 0.0)] if s_pts[0] == s else []
    else:
        crossings = [(i, (s - s_pts[i]) / (s_pts[i + 1] - s_pts[i]) if s_pts[i + 1] != s_pts[i] else 0.0)
                     for i in range(len(pts) - 1) if (s_pts[i] - s) * (s_pts[i + 1] - s) <= 0]
    for i, w in crossings:
        z = z_pts[i] + w * (z_pts[min(i + 1, len(pts) - 1)] - z_pts[i])
        if np.min(np.max(np.abs(points_z - z[None, :]), axis=1)) <= SEED_DISTANCE:
            return True
    return False


def _covered(points_z: np.ndarray, s: float, period: int, branches) -> bool:
    return any(period % b.period == 0 and on_branch(points_z, s, b) for b in branches)


def seed_branches(seeds, followed, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
                  settings: ContinuationSettings, steps_per_rev: int, max_steps_per_rev: int,
                  max_branches: int | None = None) -> SeedOutcome:
    """The branches of the ``seeds`` (in their order) that lie on none of ``followed`` nor on each other,
    at most ``max_branches`` new ones (the seeds beyond are counted as ``left``)."""
    rotor = RotorMap(float(zeta0), float(p), params, int(steps_per_rev))
    new: list[OrbitBranch] = []
    on, failed, left = 0, 0, 0
    for seed in seeds:
        if max_branches is not None and len(new) + 2 > max_branches:
            left += 1
            continue
        z = to_solver(np.asarray(seed.points, dtype=np.float64))
        if _covered(z, seed.s, seed.period, list(followed) + new):
            on += 1
            continue
        sol = solve_fixed_point(rotor.evaluate, z[-1], seed.s, period=seed.period, tolerance=ORBIT_TOLERANCE,
                                admissible=outside_wall)
        if not sol.converged:
            failed += 1
            continue
        period = lower_period(rotor, sol.x, seed.s, seed.period)
        if _covered(sol.x[None, :], seed.s, period, list(followed) + new):
            on += 1
            continue
        for direction in (+1, -1):
            ob = continue_orbit(to_state(sol.x), seed.s, direction, zeta0, p, params, period=period, settings=settings,
                                steps_per_rev=steps_per_rev, max_steps_per_rev=max_steps_per_rev)
            if ob is not None and len(ob.branch.points) > 1:
                new.append(ob)
    return SeedOutcome(tuple(new), on, failed, left)
