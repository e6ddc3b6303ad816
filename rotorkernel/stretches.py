"""Local step refinement of a branch: only the stretch that fails its n/2n check, or stalls, gets more steps.

Every point of a branch continued at n steps per revolution is solved again at 2n
(:func:`check_point`). Where a failure decides something (:func:`_verdicts`), or where
the continuation stalls (at p = 0.5 and low speed the RK4 map is far from converged at 600
steps: the state moves by 3e-3 from 600 to 1200 at (0.1, 0.5, 0.1), the multipliers are
qualitatively wrong, and the corrector fails), the branch goes on from its last good point at
twice the steps for LOCAL_POINTS points, more if those fail too, and then back at its own
level (:func:`refine_stretches`). Recomputing the whole branch per level, as before, cost the
whole branch at every level for one bad stretch. Each point keeps the step count it was
solved at.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .bifurcations import BIFURCATION_TYPES, test_value
from .branch_data import Branch, BranchPoint, ContinuationSettings, make_point
from .continuation import follow
from .newton import least_period, s_derivative, solve_fixed_point, solve_with_chord
from .orbits import MULTIPLIER_TOLERANCE, ORBIT_TOLERANCE, multiplier_distance, outside_wall, sorted_multipliers, state_distance
from .refine import MAX_STEPS_PER_REV
from .shooting import RotorMap

#: Points of a locally refined stretch before the branch goes back to its own level (the
#: stalls measured at p = 0.5 span a few hundredths in s; ten points at the steps that
#: pass them reach beyond, and a stall met again is refined again).
LOCAL_POINTS = 10
#: Multiplier agreement n/2n of the two points that bracket a bifurcation (they locate it): the
#: smooth-exponent tolerance whatever p (rotorkernel.orbits.MULTIPLIER_TOLERANCE: 3e-4 in mu is
#: at most 1e-3 in s at the study's crossings); only points that bracket nothing get p's floor.
BRACKET_TOLERANCE = MULTIPLIER_TOLERANCE
#: Largest step count a stalled stretch is refined to (the sweep's): where the continuation cannot
#: go on at all (p = 0.5, lowest speeds, (0.1, 0.5) near s = 0.15) only 76800 passes. A stretch
#: refined for a failing check stops at max_steps_per_rev (the section's, 4800 by default).
STALL_MAX_STEPS_PER_REV = MAX_STEPS_PER_REV
#: Why a continuation stalls where refining may pass (any other stop is an end).
STALLS = ("step-too-small", "bound-not-solved")


def restart(rotor: RotorMap, pt: BranchPoint, period: int, settings: ContinuationSettings) -> BranchPoint | None:
    """``pt`` (solver coordinates) solved again at ``rotor``'s step count, its tangent oriented along pt's.

    None if Newton fails, or if it lands on an orbit of lower period (next to a doubling the
    period-1 orbit is a root of P^2 as close as the period-2 one).
    """
    sol = solve_fixed_point(rotor.evaluate, pt.state, pt.s, period=period, tolerance=settings.tolerance,
                            admissible=outside_wall)
    if not sol.converged or least_period(rotor.evaluate, sol.x, pt.s, period) < period:
        return None
    g_s = s_derivative(rotor.evaluate, sol.x, pt.s, period)
    return None if g_s is None else make_point(sol.x, pt.s, sol.jacobian, g_s, pt.tangent)


def decisions(mu: np.ndarray) -> tuple:
    """What a branch point decides: its stability and the signs of the three test functions."""
    return (bool(np.max(np.abs(mu)) < 1.0),) + tuple(test_value(kind, mu) > 0 for kind in BIFURCATION_TYPES)


#: A check at 2n (smooth p only, ``one_step``) accepts one Newton step from the point, with the fine
#: map's Jacobian there, when the step moves it by at most this (max-norm, solver coordinates) and the
#: fine residual after it meets ORBIT_TOLERANCE: 100x below the step tolerance (1e-4), where the
#: step's quadratic error is below the orbit tolerance and the multipliers of the Jacobian at the
#: point are those at the fine root. Measured at (zeta0 0.05, p 2) over s 0.3 to 3, 517 points:
#: steps 3.8e-9 median, 1.4e-7 largest; the point within 1.2e-10 of the trust-region solve's; the
#: multipliers within 8.6e-7 of those at its root (MULTIPLIER_TOLERANCE is 3e-4). At p = 0.5 the
#: same comparison gave 2.5e-3 (the map is only piecewise smooth): there the fine point is solved.
ONE_STEP_MAX = 1e-6


def _one_step(fine_map, z: np.ndarray, s: float, period: int):
    """(fine point, the fine map's Jacobian at z or None): the point one Newton step from ``z`` if that
    step is at most ONE_STEP_MAX and its fine residual meets ORBIT_TOLERANCE, else None first."""
    out = fine_map(z, s, period, True)
    if out is None:
        return None, None
    pz, jac = out
    try:
        x = z - np.linalg.solve(jac - np.eye(z.size), pz - z)
    except np.linalg.LinAlgError:
        return None, jac
    if np.max(np.abs(x - z)) > ONE_STEP_MAX or not outside_wall(x):
        return None, jac
    after = fine_map(x, s, period, False)
    if after is None or np.max(np.abs(after[0] - x)) > ORBIT_TOLERANCE:
        return None, jac
    return x, jac


def check_point(rotor: RotorMap, z: np.ndarray, s: float, period: int, mu: np.ndarray,
                step_tolerance: float, jacobian: np.ndarray | None = None,
                one_step: bool = False) -> tuple[bool, float]:
    """(same decisions, multiplier distance): the branch point z (solver coordinates) solved again at
    twice rotor's steps. Same decisions: the fine solve converged within ``step_tolerance`` (x0, y0,
    x2, y2, eps) and gives the same :func:`decisions`; the distance is
    :func:`rotorkernel.orbits.multiplier_distance` (inf unless the decisions are the same).
    ``one_step`` (a map smooth in the state, p >= 1): one Newton step with the fine Jacobian at z
    first (:data:`ONE_STEP_MAX`), its multipliers those of that Jacobian; where it is not accepted,
    the solve below, with that Jacobian as chord matrix.
    ``jacobian``: the point's Jacobian at rotor's steps, the chord matrix of the fine solve
    (:func:`rotorkernel.newton.solve_with_chord`); None: the trust-region Newton alone."""
    fine_map = rotor.with_steps(2 * rotor.steps_per_rev).evaluate
    if one_step:
        x, jac = _one_step(fine_map, z, s, period)
        if x is not None:
            return _verdict(z, x, jac, mu, step_tolerance)
        jacobian = jac if jac is not None else jacobian
    if jacobian is None:
        fine = solve_fixed_point(fine_map, z, s, period=period, tolerance=ORBIT_TOLERANCE, admissible=outside_wall)
    else:
        fine = solve_with_chord(fine_map, z, s, jacobian, period=period, tolerance=ORBIT_TOLERANCE,
                                admissible=outside_wall)
    if not fine.converged:
        return False, math.inf
    return _verdict(z, fine.x, fine.jacobian, mu, step_tolerance)


def _verdict(z: np.ndarray, x: np.ndarray, jacobian: np.ndarray, mu: np.ndarray,
             step_tolerance: float) -> tuple[bool, float]:
    """:func:`check_point`'s result for the fine point ``x`` and its Jacobian."""
    if state_distance(z, x) > step_tolerance:
        return False, math.inf
    mu_fine = sorted_multipliers(jacobian)
    if decisions(mu) != decisions(mu_fine):
        return False, math.inf
    return True, multiplier_distance(mu, mu_fine)


def _jacobian(pt: BranchPoint) -> np.ndarray | None:
    """The map's Jacobian at ``pt`` (from its bordered matrix [J - I, dG/ds]), None without one."""
    if pt.bordered is None:
        return None
    return pt.bordered[:, :-1] + np.eye(pt.bordered.shape[0])


def _verdicts(branch: Branch, checks: list, multiplier_tolerance: float) -> tuple[list[bool], int | None]:
    """Which points passed, and the index of the first whose failure decides something (None if none).

    A point passes with the same decisions and its multipliers within ``multiplier_tolerance``;
    a point that brackets a bifurcation (its multipliers locate it) within BRACKET_TOLERANCE. A failure decides
    something when the fine solve failed, moved the state or changed a decision, or at a
    bracket. A point that fails on its multipliers alone, away from every bifurcation and with
    the same decisions, is kept as not converged.
    """
    brackets = {i for b in branch.bifurcations for i in (b.index, b.index + 1)}
    passed = [same and dist <= (min(BRACKET_TOLERANCE, multiplier_tolerance) if i in brackets
                                else multiplier_tolerance) for i, (same, dist) in enumerate(checks)]
    bad = [i for i, ((same, _), ok) in enumerate(zip(checks, passed)) if not ok and (not same or i in brackets)]
    return passed, (bad[0] if bad else None)


@dataclass
class _Pieces:
    """The refined branch being assembled: points (solver coordinates), their steps, checks, bifurcations."""

    points: list = field(default_factory=list)
    steps: list = field(default_factory=list)
    ok: list = field(default_factory=list)
    bifs: list = field(default_factory=list)

    def join(self, branch: Branch, n_keep: int, level: int, passed: list) -> None:
        """Append the first ``n_keep`` points of ``branch``, whose first point re-solves the last one here."""
        if n_keep < 1:
            return
        if self.points:
            for lst in (self.points, self.steps, self.ok):
                lst.pop()
        offset = len(self.points)
        self.points.extend(branch.points[:n_keep])
        self.steps.extend([level] * n_keep)
        self.ok.extend(passed[:n_keep])
        self.bifs.extend(dataclasses.replace(b, index=b.index + offset) for b in branch.bifurcations
                         if b.index < n_keep - 1)


def _restart_up(rotor: RotorMap, pt: BranchPoint, level: int, cap: int, period: int, settings):
    """:func:`restart` at ``level``, doubled up to ``cap`` while Newton does not converge: (point, level)."""
    while level <= cap:
        start = restart(rotor.with_steps(level), pt, period, settings)
        if start is not None:
            return start, level
        level *= 2
    return None, level


def refine_stretches(rotor: RotorMap, branch: Branch, *, settings: ContinuationSettings, max_steps_per_rev: int,
                     step_tolerance: float, multiplier_tolerance: float, level: int = 0, one_step: bool = False):
    """``branch`` (continued at rotor's steps) with every failing or stalled stretch continued again at more steps.

    Every point is checked at twice its steps (:func:`check_point`). From the first point whose
    failure decides something (:func:`_verdicts`), or from a stall, the branch goes on from
    the last good point at twice the steps for LOCAL_POINTS points (more if those fail or stall
    too, up to ``max_steps_per_rev``; at that level a failing point is kept as not converged),
    then back at its own level (or directly at the last level that passed, when it fails again).
    ``level``: the steps ``branch`` was continued at, if above rotor's (a first refined stretch).
    ``one_step``: the checks' one Newton step first (:func:`check_point`; a map smooth in the state).
    Returns (branch, point steps, point passed).
    """
    base, cap = rotor.steps_per_rev, max(max_steps_per_rev, rotor.steps_per_rev, level)
    stall_cap = max(cap, STALL_MAX_STEPS_PER_REV)
    got, cur, level, passed, origin = _Pieces(), branch, max(level, base), 0, branch.points[0]
    while True:
        checks = [check_point(rotor.with_steps(level), pt.state, pt.s, cur.period, pt.multipliers, step_tolerance,
                              _jacobian(pt), one_step) for pt in cur.points]
        passed_pts, k = _verdicts(cur, checks, multiplier_tolerance)
        k = k if 2 * level <= cap else None
        if k is not None and cur.stop == "lower-period" and k >= len(cur.points) - LOCAL_POINTS:
            k = None  # the last points before the junction with the lower-period branch: kept as they are
        got.join(cur, len(cur.points) if k is None else k, level, passed_pts)
        stop = cur.stop
        if stop == "max-points" and level != base and k is None:  # a local stretch done: back to its own level
            passed, nxt = level, base
        elif k is not None or (stop in STALLS and 2 * level <= stall_cap):
            again = level == base and passed > base and (k if k is not None else len(cur.points)) <= 1
            nxt = passed if again else 2 * level  # failing again at once: straight to the level that passed
        else:
            break
        remaining, level_was = settings.max_points - len(got.points) + 1, level
        start, level = (_restart_up(rotor, got.points[-1] if got.points else cur.points[0], nxt, stall_cap, cur.period,
                                    settings) if remaining > 1 else (None, nxt))
        if start is None and got.points and nxt < level_was:  # back down failed: go on at the level that passed
            start, level = _restart_up(rotor, got.points[-1], level_was, stall_cap, cur.period, settings)
        if start is None:
            stop = "max-points" if remaining <= 1 else "restart-failed"
            break
        local = dataclasses.replace(settings, max_points=remaining if level == base else min(remaining, LOCAL_POINTS))
        cur = follow(rotor.with_steps(level).evaluate, start, period=branch.period, settings=local,
                     admissible=outside_wall, origin=origin)
    out = Branch(branch.period, tuple(got.points), tuple(got.bifs), stop)
    return out, np.array(got.steps, dtype=np.int64), np.array(got.ok, dtype=bool)
