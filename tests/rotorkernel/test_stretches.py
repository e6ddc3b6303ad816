"""Local step refinement of a branch (rotorkernel.stretches) on a map whose step error is known.

The map: x0 -> s x0 (1 - x0) + A(s) / n^2 (the logistic map with a step-count error that is
large only near s = 2.7), every other coordinate -> 0.5 z + 0.05 (fixed at 0.1, inside the
wall), n the steps per revolution. Its period doubling is at s = 3 exactly (A(3) ~ 1e-4 / n^2).
A correct local refinement continues again only the stretch near 2.7, to the step count whose
n/2n state change is below 1e-4, keeps 600 elsewhere, and locates the doubling at 3.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from dataclasses import dataclass

import numpy as np
import pytest

from pipeline.report.orbit_evidence import NEAREST_DS
from rotorkernel.bifurcations import PERIOD_DOUBLING
from rotorkernel.branches import (ROUGH_DS_MAX, S_STEP_MAX, SMOOTH_DS_MAX, OrbitBranch, _passes_near,
                                  continuation_settings)
from rotorkernel.branch_data import Branch, BranchPoint, ContinuationSettings
from rotorkernel.continuation import continue_branch
from rotorkernel.orbits import outside_wall
from rotorkernel.params import N_STATE
from rotorkernel.refine import TOLERANCE
from rotorkernel.stretches import LOCAL_POINTS, refine_stretches

#: Amplitude and centre of the step error: at n = 600 the fixed point moves by ~2e-3 from n to 2n
#: at s = 2.7 (fails the 1e-4 state check); at 4800 by 3e-5 (passes).
AMPLITUDE, CENTRE, WIDTH = 1e3, 2.7, 0.05


def error(s: float, n: int) -> float:
    return AMPLITUDE * math.exp(-((s - CENTRE) / WIDTH) ** 2) / n ** 2


@dataclass(frozen=True)
class StepMap:
    """A map with a RotorMap's interface (steps_per_rev, with_steps, evaluate)."""

    steps_per_rev: int

    def with_steps(self, n: int) -> "StepMap":
        return StepMap(int(n))

    def evaluate(self, z, s, period=1, jacobian=True):
        x = np.array(z, dtype=np.float64)
        jac = np.eye(N_STATE)
        for _ in range(period):
            d = np.full(N_STATE, 0.5)
            d[0] = s * (1.0 - 2.0 * x[0])
            x = np.concatenate([[s * x[0] * (1.0 - x[0]) + error(s, self.steps_per_rev)], 0.5 * x[1:] + 0.05])
            jac = np.diag(d) @ jac
        return x, (jac if jacobian else None)


@pytest.fixture(scope="module")
def refined():
    # steps of at most 0.05: a refined stretch (LOCAL_POINTS points from the last good one) ends before 3.0
    settings = ContinuationSettings(s_min=2.5, s_max=3.2, ds_max=0.05)
    rotor = StepMap(600)
    x0 = np.full(N_STATE, 0.1)
    x0[0] = 1.0 - 1.0 / 2.5
    coarse = continue_branch(rotor.evaluate, x0, 2.5, +1, settings=settings, admissible=outside_wall)
    branch, steps, ok = refine_stretches(rotor, coarse, settings=settings, max_steps_per_rev=76800,
                                         step_tolerance=TOLERANCE, multiplier_tolerance=3e-4)
    return coarse, branch, steps, ok


def test_only_the_stretch_with_the_step_error_is_refined(refined):
    coarse, branch, steps, ok = refined
    s = branch.s
    assert branch.stop == "s-bound" and len(steps) == len(s)
    near = np.abs(s - CENTRE) <= 0.02
    far = (s < CENTRE - 0.15) | (s > 3.0)  # a refined stretch starts at the last good point, runs LOCAL_POINTS
    assert near.any() and np.all(steps[near] >= 2400)
    assert np.all(steps[far] == 600) and ok[far].all()
    # every point's state is converged at its own level: its n/2n change of x0 (the fixed point
    # moves by the error over 1 - f' = s - 1) is below the state tolerance ...
    change = np.array([abs(error(v, n) - error(v, 2 * n)) / (v - 1.0) for v, n in zip(s, steps)])
    assert np.all(change <= TOLERANCE)
    # ... and a point kept as not converged failed on its multiplier alone (mu = s (1 - 2 x0)
    # moves by 2 s times that change), which decides nothing away from the doubling
    assert np.all(2.0 * s[~ok] * change[~ok] > 3e-4) and np.all(np.abs(s[~ok] - 3.0) > 0.1)
    # every refined stretch is short, the branch goes back to 600 after it
    runs = np.diff(np.flatnonzero(np.diff(steps) != 0))
    assert runs.size == 0 or runs.max() <= 4 * LOCAL_POINTS
    assert (np.diff(s) > 0).all()  # s increases along the branch: no point repeated at a join


def test_the_doubling_is_located_at_three(refined):
    _, branch, _, _ = refined
    pds = [b for b in branch.bifurcations if b.type == PERIOD_DOUBLING]
    assert len(pds) == 1 and abs(pds[0].s - 3.0) <= 1e-3 and pds[0].located
    assert all(0 <= b.index < len(branch.points) - 1 for b in branch.bifurcations)
    lo, hi = branch.points[pds[0].index].s, branch.points[pds[0].index + 1].s
    assert lo <= pds[0].s <= hi


def _point(rotor: StepMap, s: float):
    """(z, s, period, multipliers, Jacobian) of the fixed point at ``s``, solved at rotor's steps."""
    from rotorkernel.newton import solve_fixed_point
    from rotorkernel.orbits import sorted_multipliers

    x0 = np.full(N_STATE, 0.1)
    x0[0] = 1.0 - 1.0 / s
    sol = solve_fixed_point(rotor.evaluate, x0, s, tolerance=1e-12)
    return sol.x, s, 1, sorted_multipliers(sol.jacobian), sol.jacobian


def test_the_chord_check_gives_the_trust_region_checks_verdicts():
    """check_point with the point's own Jacobian as chord matrix: the same verdicts and multiplier
    distances as the trust-region solve at 2n, on both sides of the failing stretch near 2.7."""
    from rotorkernel.stretches import check_point

    rotor = StepMap(600)
    verdicts = []
    for s in (2.55, 2.68, 2.7, 2.9, 3.1):
        z, s, period, mu, jac = _point(rotor, s)
        plain = check_point(rotor, z, s, period, mu, TOLERANCE)
        chord = check_point(rotor, z, s, period, mu, TOLERANCE, jac)
        assert plain[0] == chord[0] and plain[1] == pytest.approx(chord[1], abs=1e-9)
        verdicts.append(chord[0])
    assert verdicts == [True, False, False, True, True]


@pytest.mark.parametrize("s", [0.4, 2.0, 4.4])
def test_the_one_step_check_gives_the_solved_checks_verdict_on_the_rotor(s):
    """On the rotor at p = 2 (a smooth map), the check's one Newton step at 2n gives the verdict and
    the multiplier distance of the check that solves the fine point, to far below the tolerance."""
    from rotorkernel import ModelParams
    from rotorkernel.newton import solve_fixed_point
    from rotorkernel.orbits import MULTIPLIER_TOLERANCE, ORBIT_TOLERANCE, periodic_orbit, sorted_multipliers
    from rotorkernel.shooting import RotorMap, to_solver
    from rotorkernel.stretches import ONE_STEP_MAX, _one_step, check_point

    rotor = RotorMap(0.05, 2.0, ModelParams(), 600)
    orbit = periodic_orbit(_settled(rotor, s), s, rotor.zeta0, rotor.p, rotor.params, steps_per_rev=600)
    assert orbit.converged
    sol = solve_fixed_point(rotor.evaluate, to_solver(orbit.state), s, tolerance=ORBIT_TOLERANCE)
    mu = sorted_multipliers(sol.jacobian)
    fine = rotor.with_steps(1200)
    assert _one_step(fine.evaluate, sol.x, s, 1)[0] is not None, "the step was not accepted: nothing tested"
    solved = check_point(rotor, sol.x, s, 1, mu, TOLERANCE, sol.jacobian)
    stepped = check_point(rotor, sol.x, s, 1, mu, TOLERANCE, sol.jacobian, one_step=True)
    assert solved[0] and stepped[0]
    assert abs(stepped[1] - solved[1]) <= 1e-3 * MULTIPLIER_TOLERANCE
    # a point moved by more than ONE_STEP_MAX is solved, not stepped: the same result as without the step
    off = sol.x + 5 * ONE_STEP_MAX
    assert check_point(rotor, off, s, 1, mu, TOLERANCE, sol.jacobian, one_step=True)[0] == \
        check_point(rotor, off, s, 1, mu, TOLERANCE, sol.jacobian)[0]


def _settled(rotor, s: float) -> np.ndarray:
    """The model state after 300 revolutions from the static state at ``s`` (near its stable orbit)."""
    from rotorkernel.integrate import sweep
    from rotorkernel.params import static_state

    run = sweep(static_state(), [s], rotor.zeta0, rotor.p, rotor.params, steps_per_rev=600, transient_revs=300,
                record_revs=1, lyapunov=False)
    return run.final_state[0]


@pytest.mark.parametrize("p, ds_max", [(0.5, ROUGH_DS_MAX), (0.99, ROUGH_DS_MAX), (1.0, SMOOTH_DS_MAX),
                                       (3.0, SMOOTH_DS_MAX)])
def test_the_rotor_branches_take_longer_steps_where_the_map_is_smooth(p, ds_max):
    """ds_max by exponent, the advance in s held to S_STEP_MAX everywhere; at p < 1 the arclength
    bound is within S_STEP_MAX, so those branches' steps are those of the plain settings."""
    got = continuation_settings(p, 0.05, 6.0)
    assert (got.s_min, got.s_max, got.ds_max, got.s_step_max) == (0.05, 6.0, ds_max, S_STEP_MAX)
    assert ROUGH_DS_MAX <= S_STEP_MAX == NEAREST_DS


def _branch_through(states_s):
    """An OrbitBranch of period 2 whose points are the given (state[:8] value, s) pairs."""
    pts = tuple(BranchPoint(s, np.full(10, v), np.zeros(10, complex), True, np.zeros(11)) for v, s in states_s)
    return OrbitBranch(0.05, 3.0, 2, 600, Branch(2, pts, (), "closed"), np.ones(len(pts), bool), np.full(len(pts), 600))


def test_a_doubling_between_two_far_points_of_a_period_two_branch_is_reached():
    """Points 0.3 apart in the state, the doubling halfway between them: no point is within
    COVERED_DISTANCE of it, the step is; a doubling 0.15 off the step in s is not reached, nor one
    next to a branch of a single point 0.15 from it."""
    two = _branch_through([(0.0, 0.50), (0.3, 0.52)])
    assert _passes_near(two, SimpleNamespace(s=0.51, state=np.full(10, 0.15)))
    assert not _passes_near(two, SimpleNamespace(s=0.66, state=np.full(10, 0.15)))
    assert not _passes_near(_branch_through([(0.0, 0.50)]), SimpleNamespace(s=0.51, state=np.full(10, 0.15)))
