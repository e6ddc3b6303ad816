"""Branches of the rotor's periodic orbits in s: continuation, bifurcations, the period-2 branches of doublings.

The generic machinery (:mod:`rotorkernel.continuation`, :mod:`rotorkernel.bifurcations`)
runs on the stroboscopic map of :mod:`rotorkernel.shooting`. A branch is continued at
the study's step count; every point is then solved again at twice its steps and must
agree with it as a single orbit must (x0, y0, x2, y2, eps within ``step_tolerance``,
multipliers within ``multiplier_tolerance``, the same stability and test-function signs).
Only the stretches whose failures decide something, or where the continuation stalled,
are continued again at more steps, up to ``max_steps_per_rev``
(:mod:`rotorkernel.stretches`). States are returned in the model's layout.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .bifurcations import PERIOD_DOUBLING
from .continuation import Branch, ContinuationSettings, continue_branch
from .defaults import BRANCH_MAX_STEPS_PER_REV
from .stretches import LOCAL_POINTS, refine_stretches
from .switching import switch_period_doubling, without_parent_doublings
from .integrate import sweep
from .orbits import multiplier_tolerance_for, outside_wall, periodic_orbit
from .params import ModelParams, static_state
from .refine import MAX_STEPS_PER_REV, TOLERANCE
from .shooting import SMOOTH_P, RotorMap, differences_for, to_solver, to_state
from .status import DIVERGED

#: Revolutions of the sweep that finds the first orbit of a cell from the static state.
START_TRANSIENT_REVS = 1000
#: Grid step and number of the speed ratios tried for a cell's first orbit (the paper's s-grid; the
#: orbits stage tries the study's grid speeds over the same span, pipeline.stages.orbits).
START_STEP = 0.05
START_TRIES = 10
#: A doubling counts as reached by a period-2 branch found before when a point of
#: that branch, or the point of one of its steps nearest to it, is this close to it in s
#: and in the positions and velocities (max norm): the switch amplitude is 0.02, the
#: doubled orbit O(sqrt(ds)) from it.
COVERED_DISTANCE = 0.1
#: Largest arclength step in (x, s) of the rotor's branches where the map is smooth in the state
#: (p >= SMOOTH_P); below it ContinuationSettings' 0.1. On the paper's branches the state moves far
#: more than s (median step in s 0.004 at arclength 0.1, (0.05, 3)), so steps were held at the bound
#: where the corrector would have taken longer ones. Measured at (0.05, 3), (0.01, 2), (0.1, 1):
#: period-1 points 387, 405, 161 -> 224, 230, 117 with the same 24 bifurcations (each within 2.5e-5 of
#: its place at 0.1) and stable stretches; at p = 0.5 longer steps cost more than they save, since a
#: locally refined stretch (LOCAL_POINTS points at up to 76800 steps) then spans more s
#: (docs/orbits.md, "Measured").
SMOOTH_DS_MAX = 0.3
#: ... and at p < SMOOTH_P, where longer steps cost more than they save (above).
ROUGH_DS_MAX = 0.1
#: Largest advance in s of one step on every rotor branch: the paper's s-grid step times two, the
#: bound ds_max 0.1 gave, so that every grid speed lies within S_STEP_MAX / 2 of a branch point
#: (pipeline.report.orbit_evidence takes the nearest point within S_STEP_MAX).
S_STEP_MAX = 0.1
#: Why a branch may stop and be complete: at the end of its s-range, closed on itself, at
#: the lower-period branch it doubled from (a period-2 loop at its second doubling), or
#: unstable for settings.unstable_span (a seed's branch).
COMPLETE_STOPS = ("s-bound", "closed", "lower-period", "left-stable")


@dataclass(frozen=True)
class OrbitBranch:
    """A branch of period-``period`` orbits of one cell (zeta0, p).

    Attributes
    ----------
    zeta0, p : the cell.
    period : orbit period in revolutions.
    steps_per_rev : the step count the branch was continued at.
    branch : the points and bifurcations (states in the model's layout; tangents in solver coordinates).
    converged : (n_points,) each point agreed with its solve at twice its steps.
    point_steps : (n_points,) steps per revolution each point was solved at: ``steps_per_rev``, or
        more on a locally refined stretch (:mod:`rotorkernel.stretches`).
    origin : where it started: "low-s" (the cell's first orbit), "doubling" (switched onto at a
        period doubling of its parent), "seed" (a periodic attractor of the sweep) or "census" (a
        stable periodic orbit the attractor census identified; both rotorkernel.seeds).
    """

    zeta0: float
    p: float
    period: int
    steps_per_rev: int
    branch: Branch
    converged: np.ndarray
    point_steps: np.ndarray
    origin: str = "low-s"

    @property
    def all_converged(self) -> bool:
        """Every point passed and the branch is complete (:data:`COMPLETE_STOPS`)."""
        return bool(self.converged.all()) and self.branch.stop in COMPLETE_STOPS


def continuation_settings(p: float, s_min: float, s_max: float) -> ContinuationSettings:
    """The continuation numerics of a rotor branch over [s_min, s_max] at exponent ``p``:
    :data:`SMOOTH_DS_MAX` where p >= SMOOTH_P, and the advance in s bounded by :data:`S_STEP_MAX`."""
    smooth = float(p) >= SMOOTH_P
    return ContinuationSettings(s_min=float(s_min), s_max=float(s_max), ds_max=SMOOTH_DS_MAX if smooth else ROUGH_DS_MAX,
                                s_step_max=S_STEP_MAX)


def _to_model(branch: Branch) -> Branch:
    """The branch with its points' and bifurcations' states in the model's layout."""
    points = tuple(dataclasses.replace(pt, state=to_state(pt.state)) for pt in branch.points)
    bifs = tuple(dataclasses.replace(b, state=to_state(b.state)) for b in branch.bifurcations)
    return Branch(branch.period, points, bifs, branch.stop)


def refined_branch(run, rotor: RotorMap, *, settings: ContinuationSettings, max_steps_per_rev: int,
                   step_tolerance: float, multiplier_tolerance: float, start_steps_per_rev: int = 0,
                   tidy=None) -> OrbitBranch | None:
    """``run(rotor, settings) -> Branch | None`` at rotor's steps, its failing and stalled stretches
    refined (:func:`rotorkernel.stretches.refine_stretches`); None if it gave no point.

    ``start_steps_per_rev`` above rotor's: the branch's first LOCAL_POINTS points are continued at
    it, as a refined stretch (the level its first orbit needed), then it goes on at rotor's.
    ``tidy(branch) -> branch``: applied to the refined branch (solver coordinates).
    """
    level = max(start_steps_per_rev, rotor.steps_per_rev)
    first = settings if level == rotor.steps_per_rev else dataclasses.replace(settings, max_points=LOCAL_POINTS)
    branch = run(rotor.with_steps(level), first)
    if branch is None or not branch.points:
        return None
    branch, steps, ok = refine_stretches(rotor, branch, settings=settings, max_steps_per_rev=max_steps_per_rev,
                                         step_tolerance=step_tolerance, multiplier_tolerance=multiplier_tolerance,
                                         level=level, one_step=float(rotor.p) >= SMOOTH_P)
    branch = tidy(branch) if tidy is not None else branch
    return OrbitBranch(rotor.zeta0, rotor.p, branch.period, rotor.steps_per_rev, _to_model(branch), ok, steps)


def _tolerance(multiplier_tolerance: float | None, p: float) -> float:
    return multiplier_tolerance_for(float(p)) if multiplier_tolerance is None else float(multiplier_tolerance)


def continue_orbit(state, s0: float, direction: int, zeta0: float, p: float, params: ModelParams = ModelParams(),
                   *, period: int = 1, settings: ContinuationSettings, steps_per_rev: int = 600,
                   max_steps_per_rev: int = BRANCH_MAX_STEPS_PER_REV, step_tolerance: float = TOLERANCE,
                   multiplier_tolerance: float | None = None, start_steps_per_rev: int = 0) -> OrbitBranch | None:
    """Continue the period-``period`` orbit through ``state`` at ``s0`` towards ``direction`` (+1: up in s).

    Continued at ``steps_per_rev`` (its first stretch at ``start_steps_per_rev`` if larger, e.g. the
    level the orbit was found at), stretches refined up to ``max_steps_per_rev``.
    ``multiplier_tolerance`` None: :func:`rotorkernel.orbits.multiplier_tolerance_for` of p.
    None if no branch point was solved.
    """
    z = to_solver(np.asarray(state, dtype=np.float64))

    def run(rotor, local):
        return continue_branch(rotor.evaluate, z, s0, direction, period=period, settings=local,
                               admissible=outside_wall)

    rotor = RotorMap(float(zeta0), float(p), params, int(steps_per_rev), differences_for(p))
    return refined_branch(run, rotor, settings=settings,
                          max_steps_per_rev=max(max_steps_per_rev, int(steps_per_rev)), step_tolerance=step_tolerance,
                          multiplier_tolerance=_tolerance(multiplier_tolerance, p),
                          start_steps_per_rev=start_steps_per_rev)


def doubled_branch(parent: OrbitBranch, index: int, params: ModelParams, *, settings: ContinuationSettings,
                   max_steps_per_rev: int = BRANCH_MAX_STEPS_PER_REV, step_tolerance: float = TOLERANCE,
                   multiplier_tolerance: float | None = None) -> OrbitBranch | None:
    """The period-2k branch switched onto at bifurcation ``index`` (a period doubling) of ``parent``."""
    bif = parent.branch.bifurcations[index]
    bif_z = dataclasses.replace(bif, state=to_solver(bif.state))
    doublings = [b for b in parent.branch.bifurcations if b.type == PERIOD_DOUBLING]

    def run(rotor, local):
        return switch_period_doubling(rotor.evaluate, bif_z, settings=local, admissible=outside_wall,
                                      doublings=doublings)

    rotor = RotorMap(parent.zeta0, parent.p, params, parent.steps_per_rev, differences_for(parent.p))

    def tidy(branch):  # the refined stretches' crossings where the branch meets its parent, and repeats
        return without_parent_doublings(rotor.evaluate, branch, bif.period, doublings, settings)

    two = refined_branch(run, rotor, settings=settings, max_steps_per_rev=max_steps_per_rev,
                         step_tolerance=step_tolerance, multiplier_tolerance=_tolerance(multiplier_tolerance, parent.p),
                         tidy=tidy)
    return None if two is None else dataclasses.replace(two, origin="doubling")


def first_orbit(zeta0: float, p: float, params: ModelParams, s_grid: np.ndarray, steps_per_rev: int,
                sweep_states=None):
    """The first s of ``s_grid`` where the study's sweep (from the static state, continued upward)
    has reached a converged period-1 orbit: (s, Orbit), or None.

    ``sweep_states``: the sweep already computed, ``(s, final state or None where it diverged)`` per
    grid point in s order (a study's stored sweep, with the study's initial state, transient and
    refinement, continued from its grid's first speed): Newton starts from those states at their
    speeds, ``s_grid`` is not used and nothing is integrated. None: the sweep is integrated one point at a time, and only up to that s: a chain
    of one-point segments, each continued from the last by the sweep's own rule (from the final
    state, or after a divergence from that point's start state, flagged), is bitwise the sweep of
    the whole grid (the sweep's segments are chained by the same rule), and the points beyond the
    first orbit were never used.
    """
    if sweep_states is not None:
        for s, u in sweep_states:
            orbit = None if u is None else periodic_orbit(u, float(s), zeta0, p, params, steps_per_rev=steps_per_rev)
            if orbit is not None and orbit.converged:
                return float(s), orbit
        return None
    u, restarted = static_state(), False
    for s in s_grid:
        start = sweep(u, [float(s)], zeta0, p, params, steps_per_rev=steps_per_rev,
                      transient_revs=START_TRANSIENT_REVS, record_revs=1, lyapunov=False,
                      restart_state=static_state(), restarted=restarted,
                      max_steps_per_rev=MAX_STEPS_PER_REV, after_divergence="continue")
        restarted = bool(start.status[0] == DIVERGED)
        if restarted:  # no state to start from: the next point goes on from this one's start state
            u = start.start_state[0]
            continue
        u = start.final_state[0]
        orbit = periodic_orbit(u, float(s), zeta0, p, params, steps_per_rev=steps_per_rev)
        if orbit.converged:
            return float(s), orbit
    return None


def cell_branches(zeta0: float, p: float, params: ModelParams = ModelParams(), *, s_start: float = 0.05,
                  s_end: float = 6.0, periods: tuple[int, ...] = (1, 2), steps_per_rev: int = 600,
                  settings: ContinuationSettings | None = None,
                  max_steps_per_rev: int = BRANCH_MAX_STEPS_PER_REV, sweep_states=None) -> list[OrbitBranch]:
    """The period-1 branch of a cell from its low-s orbit, and the period-2 branches of its doublings.

    The first orbit is the attractor the study's sweep reaches from the static
    state at the first s of s_start, s_start + START_STEP, ... (at most
    START_TRIES of them, none beyond s_end) where Newton converges: at p = 0.5 and the lowest s the
    housing velocity stays near 0, where |v|^0.5 makes the RK4 map non-smooth and
    the residual stalls above the tolerance. ``sweep_states``: the study's stored sweep at its grid
    speeds of that span instead (:func:`first_orbit`; at p = 0.5 the refined sweep of the lowest
    speeds is most of a cell's cost when integrated again). The branch's first stretch is continued
    at the level the first orbit passed at, the rest at ``steps_per_rev`` with its failing
    stretches refined. Returns [] if none is found.
    """
    s_grid = np.round(s_start + START_STEP * np.arange(START_TRIES), 10)
    s_grid = s_grid[s_grid <= s_end]  # a branch starts inside its range
    found = first_orbit(zeta0, p, params, s_grid, steps_per_rev, sweep_states)
    if found is None:
        return []
    s0, orbit = found
    settings = settings or continuation_settings(p, s0, s_end)
    one = continue_orbit(orbit.state, s0, +1, zeta0, p, params, settings=settings, steps_per_rev=steps_per_rev,
                         max_steps_per_rev=max_steps_per_rev, start_steps_per_rev=orbit.steps_per_rev)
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
    """A period-2 branch already found reaches the doubling ``bif`` (a closed loop joining two doublings):
    one of its points, or the point of one of its steps nearest to the doubling (the steps reach
    0.3 in arclength where p >= 1, three times COVERED_DISTANCE), is within COVERED_DISTANCE of it
    in s and in the positions and velocities."""
    q = np.append(bif.state[:8], bif.s)
    ys = np.array([np.append(pt.state[:8], pt.s) for pt in branch.branch.points])
    near = [ys]
    if len(ys) > 1:
        a, d = ys[:-1], np.diff(ys, axis=0)
        length2 = np.sum(d * d, axis=1)
        w = np.clip(np.divide(np.sum((q - a) * d, axis=1), length2, out=np.zeros(len(d)), where=length2 > 0), 0.0, 1.0)
        near.append(a + w[:, None] * d)
    return any(bool(np.any(np.max(np.abs(y - q), axis=1) <= COVERED_DISTANCE)) for y in near)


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
