"""Branches of the rotor's periodic orbits in s: continuation, bifurcations, the period-2 branches of doublings.

The generic machinery (:mod:`rotorkernel.continuation`, :mod:`rotorkernel.bifurcations`)
runs on the stroboscopic map of :mod:`rotorkernel.shooting` at one step count
per branch. Every point of a branch is then solved again at twice the steps and
must agree with it as a single orbit must (:func:`rotorkernel.orbits.periodic_orbit`:
x0, y0, x2, y2, eps within ``step_tolerance``, multipliers within
``multiplier_tolerance``). A branch with a point that fails, or that stopped
before the end of its s-range, is continued again at twice the steps, up to
``max_steps_per_rev``; the first level whose branch passes everywhere is kept,
else the finest. States are returned in the model's layout.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .bifurcations import PERIOD_DOUBLING
from .continuation import Branch, ContinuationSettings, continue_branch
from .switching import switch_period_doubling
from .integrate import sweep
from .newton import solve_fixed_point
from .orbits import (MULTIPLIER_TOLERANCE, ORBIT_TOLERANCE, multiplier_distance, outside_wall,
                     periodic_orbit, sorted_multipliers, state_distance)
from .params import ModelParams, static_state
from .refine import MAX_STEPS_PER_REV, TOLERANCE
from .shooting import RotorMap, to_solver, to_state

#: Largest step count a branch is continued at (3 doublings of the published
#: 600): a whole branch is recomputed per level, so the sweep's 76800 would
#: cost minutes per cell; single orbits (periodic_orbit) go to the sweep's limit.
BRANCH_MAX_STEPS_PER_REV = 4800
#: Revolutions of the sweep that finds the first orbit of a cell from the static state.
START_TRANSIENT_REVS = 1000
#: Grid step and number of the speed ratios tried for a cell's first orbit (the study's s-grid).
START_STEP = 0.05
START_TRIES = 10
#: A doubling counts as reached by a period-2 branch found before when a point of
#: that branch is this close to it in s and in the positions and velocities
#: (max norm): the switch amplitude is 0.02, the doubled orbit O(sqrt(ds)) from it.
COVERED_DISTANCE = 0.1


@dataclass(frozen=True)
class OrbitBranch:
    """A branch of period-``period`` orbits of one cell (zeta0, p).

    Attributes
    ----------
    zeta0, p : the cell.
    period : orbit period in revolutions.
    steps_per_rev : the step count the branch was continued at.
    branch : the points and bifurcations (states in the model's layout; tangents in solver coordinates).
    converged : (n_points,) each point agreed with its solve at 2 x steps_per_rev.
    """

    zeta0: float
    p: float
    period: int
    steps_per_rev: int
    branch: Branch
    converged: np.ndarray

    @property
    def all_converged(self) -> bool:
        """Every point passed and the branch ran to the end of its s-range."""
        return bool(self.converged.all()) and self.branch.stop == "s-bound"


def _check_point(rotor: RotorMap, z: np.ndarray, s: float, period: int, mu: np.ndarray, step_tolerance: float,
                 multiplier_tolerance: float) -> bool:
    """The branch point z (solver coordinates) agrees with its solve at twice the steps."""
    fine = solve_fixed_point(rotor.with_steps(2 * rotor.steps_per_rev).evaluate, z, s, period=period,
                             tolerance=ORBIT_TOLERANCE, admissible=outside_wall)
    if not fine.converged:
        return False
    return (state_distance(z, fine.x) <= step_tolerance
            and multiplier_distance(mu, sorted_multipliers(fine.jacobian)) <= multiplier_tolerance)


def _to_model(branch: Branch) -> Branch:
    """The branch with its points' and bifurcations' states in the model's layout."""
    points = tuple(dataclasses.replace(pt, state=to_state(pt.state)) for pt in branch.points)
    bifs = tuple(dataclasses.replace(b, state=to_state(b.state)) for b in branch.bifurcations)
    return Branch(branch.period, points, bifs, branch.stop)


def _finish(rotor: RotorMap, branch: Branch, step_tolerance, multiplier_tolerance) -> OrbitBranch:
    ok = np.array([_check_point(rotor, pt.state, pt.s, branch.period, pt.multipliers, step_tolerance,
                                multiplier_tolerance) for pt in branch.points], dtype=bool)
    return OrbitBranch(rotor.zeta0, rotor.p, branch.period, rotor.steps_per_rev, _to_model(branch), ok)


def refined_branch(run, rotor: RotorMap, *, max_steps_per_rev: int, step_tolerance: float,
                   multiplier_tolerance: float) -> OrbitBranch | None:
    """``run(rotor) -> Branch | None`` at rotor's steps, doubled until every point passes (module docstring)."""
    best = None
    while rotor.steps_per_rev <= max_steps_per_rev:
        branch = run(rotor)
        if branch is not None and branch.points:
            best = _finish(rotor, branch, step_tolerance, multiplier_tolerance)
            if best.all_converged:
                return best
        rotor = rotor.with_steps(2 * rotor.steps_per_rev)
    return best


def continue_orbit(state, s0: float, direction: int, zeta0: float, p: float, params: ModelParams = ModelParams(),
                   *, period: int = 1, settings: ContinuationSettings, steps_per_rev: int = 600,
                   max_steps_per_rev: int = BRANCH_MAX_STEPS_PER_REV, step_tolerance: float = TOLERANCE,
                   multiplier_tolerance: float = MULTIPLIER_TOLERANCE) -> OrbitBranch | None:
    """Continue the period-``period`` orbit through ``state`` at ``s0`` towards ``direction`` (+1: up in s).

    Starts at ``steps_per_rev`` (the orbit's own level); refines up to
    ``max_steps_per_rev`` or that level, whichever is larger. None if no branch point was solved.
    """
    z = to_solver(np.asarray(state, dtype=np.float64))

    def run(rotor):
        return continue_branch(rotor.evaluate, z, s0, direction, period=period, settings=settings,
                               admissible=outside_wall)

    return refined_branch(run, RotorMap(float(zeta0), float(p), params, int(steps_per_rev)),
                          max_steps_per_rev=max(max_steps_per_rev, int(steps_per_rev)), step_tolerance=step_tolerance,
                          multiplier_tolerance=multiplier_tolerance)


def doubled_branch(parent: OrbitBranch, index: int, params: ModelParams, *, settings: ContinuationSettings,
                   max_steps_per_rev: int = BRANCH_MAX_STEPS_PER_REV, step_tolerance: float = TOLERANCE,
                   multiplier_tolerance: float = MULTIPLIER_TOLERANCE) -> OrbitBranch | None:
    """The period-2k branch switched onto at bifurcation ``index`` (a period doubling) of ``parent``."""
    bif = parent.branch.bifurcations[index]
    bif_z = dataclasses.replace(bif, state=to_solver(bif.state))
    doublings = [b for b in parent.branch.bifurcations if b.type == PERIOD_DOUBLING]

    def run(rotor):
        return switch_period_doubling(rotor.evaluate, bif_z, settings=settings, admissible=outside_wall,
                                      doublings=doublings)

    return refined_branch(run, RotorMap(parent.zeta0, parent.p, params, parent.steps_per_rev),
                          max_steps_per_rev=max_steps_per_rev, step_tolerance=step_tolerance,
                          multiplier_tolerance=multiplier_tolerance)


def first_orbit(zeta0: float, p: float, params: ModelParams, s_grid: np.ndarray, steps_per_rev: int):
    """The first s of ``s_grid`` where the study's sweep (from the static state, continued upward)
    has reached a converged period-1 orbit: (s, Orbit), or None."""
    start = sweep(static_state(), s_grid, zeta0, p, params, steps_per_rev=steps_per_rev,
                  transient_revs=START_TRANSIENT_REVS, record_revs=1, lyapunov=False,
                  max_steps_per_rev=MAX_STEPS_PER_REV, after_divergence="continue")
    for i, s in enumerate(s_grid):
        if start.status[i] == 1:  # DIVERGED: no state to start from
            continue
        orbit = periodic_orbit(start.final_state[i], float(s), zeta0, p, params, steps_per_rev=steps_per_rev)
        if orbit.converged:
            return float(s), orbit
    return None


def cell_branches(zeta0: float, p: float, params: ModelParams = ModelParams(), *, s_start: float = 0.05,
                  s_end: float = 6.0, periods: tuple[int, ...] = (1, 2), steps_per_rev: int = 600,
                  settings: ContinuationSettings | None = None,
                  max_steps_per_rev: int = BRANCH_MAX_STEPS_PER_REV) -> list[OrbitBranch]:
    """The period-1 branch of a cell from its low-s orbit, and the period-2 branches of its doublings.

    The first orbit is the attractor the study's sweep reaches from the static
    state at the first s of s_start, s_start + START_STEP, ... (at most
    START_TRIES of them) where Newton converges: at p = 0.5 and the lowest s the
    housing velocity stays near 0, where |v|^0.5 makes the RK4 map non-smooth and
    the residual stalls above the tolerance. Returns [] if none is found.
    """
    s_grid = np.round(s_start + START_STEP * np.arange(START_TRIES), 10)
    found = first_orbit(zeta0, p, params, s_grid, steps_per_rev)
    if found is None:
        return []
    s0, orbit = found
    settings = settings or ContinuationSettings(s_min=s0, s_max=s_end)
    one = continue_orbit(orbit.state, s0, +1, zeta0, p, params, settings=settings,
                         steps_per_rev=orbit.steps_per_rev,
                         max_steps_per_rev=max(max_steps_per_rev, orbit.steps_per_rev))
    out = [one] if one is not None else []
    if one is not None and 2 in periods:
        for i, bif in enumerate(one.branch.bifurcations):
            if bif.type != PERIOD_DOUBLING or any(_passes_near(two, bif) for two in out[1:]):
                continue
            two = doubled_branch(one, i, params, settings=settings,
                                 max_steps_per_rev=max(max_steps_per_rev, one.steps_per_rev))
            if two is not None:
                out.append(two)
    return out


def _passes_near(branch: OrbitBranch, bif) -> bool:
    """A period-2 branch already found reaches the doubling ``bif`` (a closed loop joining two doublings)."""
    for pt in branch.branch.points:
        if abs(pt.s - bif.s) <= COVERED_DISTANCE and np.max(np.abs(pt.state[:8] - bif.state[:8])) <= COVERED_DISTANCE:
            return True
    return False


def bifurcation_rows(branches: list[OrbitBranch]) -> list[dict]:
    """One plain row per bifurcation of ``branches`` (for tables and JSON)."""
    rows = []
    for ob in branches:
        for b in ob.branch.bifurcations:
            rows.append({"zeta0": ob.zeta0, "p": ob.p, "period": b.period, "type": b.type, "s": b.s,
                         "bracket": list(b.bracket), "located": b.located,
                         "multiplier": [b.multiplier.real, b.multiplier.imag],
                         "rotation_number": None if math.isnan(b.rotation_number) else b.rotation_number,
                         "steps_per_rev": ob.steps_per_rev})
    return rows
