"""Pseudo-arclength continuation of fixed points of a map in a parameter s, generically.

The map is the callable of :mod:`rotorkernel.newton` (``evaluate(x, s, period,
jacobian)``). A branch is followed from a solved point along its tangent in
(x, s): predictor ``y + ds t``, corrector on the hyperplane through the
predictor orthogonal to t (:func:`rotorkernel.newton.correct`), so folds in s
are passed. Step control: a step is halved when the corrector fails or the
tangent turns by more than ``max_turn`` radians, and grown by ``GROWTH`` after an easy
step, within [ds_min, ds_max]; with ``s_step_max`` a step is shortened so that its
predictor advances s by at most that. Between consecutive
points the bifurcation tests of :mod:`rotorkernel.bifurcations` run and every
crossing is located. Nothing here knows about the rotor.
"""

from __future__ import annotations

import math
import numpy as np

from .bifurcations import detect
from .branch_data import Branch, BranchPoint, ContinuationSettings, make_point
from .newton import _always, correct, least_period, s_derivative, solve_fixed_point

#: Step growth after a corrector that needed at most EASY_ITERATIONS Jacobians.
GROWTH = 1.5
EASY_ITERATIONS = 3
#: A step passes through a point when it comes within this fraction of the
#: step's length of it (a smooth closed branch meets its start up to O(ds^2)).
CLOSURE_FRACTION = 0.2


def start_point(evaluate, x_guess, s0: float, direction: int, *, period: int, settings: ContinuationSettings,
                admissible=_always) -> BranchPoint | None:
    """Solve the fixed point at ``s0`` and orient its tangent towards increasing (+1) or decreasing (-1) s."""
    sol = solve_fixed_point(evaluate, x_guess, s0, period=period, tolerance=settings.tolerance,
                            admissible=admissible)
    if not sol.converged:
        return None
    g_s = s_derivative(evaluate, sol.x, s0, period)
    if g_s is None:
        return None
    ref = np.zeros(sol.x.size + 1)
    ref[-1] = float(direction)
    return make_point(sol.x, s0, sol.jacobian, g_s, ref)


def _bound_point(evaluate, a: BranchPoint, bound: float, period, settings, admissible):
    """The branch point at s = ``bound`` between ``a`` and the step that crossed it."""
    t = a.tangent
    y_pred = np.append(a.state, a.s) + (bound - a.s) / t[-1] * t
    e_s = np.zeros(t.size)
    e_s[-1] = 1.0
    y_pred[-1] = bound
    c = correct(evaluate, y_pred, e_s, period=period, tolerance=settings.tolerance, admissible=admissible)
    return None if c is None else make_point(c.x, c.s, c.jacobian, c.g_s, t)


def _orbit_of(evaluate, first: BranchPoint, period: int) -> list[np.ndarray]:
    """(f^j(x), s) for j = 0 .. period - 1: a branch that reaches one of them has closed on itself."""
    refs = [np.append(first.state, first.s)]
    for j in range(1, period):
        out = evaluate(first.state, first.s, j, False)
        if out is not None:
            refs.append(np.append(out[0], first.s))
    return refs


def _passes(refs: list[np.ndarray], a: BranchPoint, b: BranchPoint) -> bool:
    """The step a -> b passes through one of ``refs`` (within CLOSURE_FRACTION of its length)."""
    y_a, y_b = np.append(a.state, a.s), np.append(b.state, b.s)
    d = y_b - y_a
    length = float(np.linalg.norm(d))
    for r in refs:
        w = min(max(float((r - y_a) @ d) / (length * length), 0.0), 1.0) if length > 0 else 0.0
        if np.linalg.norm(y_a + w * d - r) <= CLOSURE_FRACTION * length:
            return True
    return False


def _step(ds: float, tangent: np.ndarray, s_step_max: float | None) -> float:
    """The arclength of the next step: ``ds``, shortened so that it advances s by at most ``s_step_max``
    along the unit ``tangent`` (whose last component is its s-part; None: no bound in s)."""
    if s_step_max is None:
        return ds
    t_s = abs(float(tangent[-1]))
    return ds if ds * t_s <= s_step_max else s_step_max / t_s


def follow(evaluate, first: BranchPoint, *, period: int, settings: ContinuationSettings,
           admissible=_always, skip_first_step: bool = False, origin: BranchPoint | None = None) -> Branch:
    """Continue the branch from ``first`` along its tangent until s leaves [s_min, s_max] or the steps fail.

    ``skip_first_step``: no bifurcation test on the first step (a branch switched
    onto at a bifurcation starts next to it). A branch that comes back to its
    first point, or to an image f^j of it (the same orbit of period > 1), stops
    as "closed": it has been followed once round. A branch of period > 1 whose next
    point would be of a lower period (f^d(x) = x for a proper divisor d) has reached
    the branch it doubled from (a period-2 loop at its second doubling) and stops as
    "lower-period", without that point: beyond it the corrector may follow the
    lower-period branch, whose orbits are fixed points of f^period too. With ``settings.unstable_span`` one that has
    been unstable that far in s stops as "left-stable". ``origin``: the branch's first point when
    ``first`` continues a branch begun elsewhere (closure is tested against it).
    """
    points = [first]
    bifs: list = []
    ds = settings.ds
    stop = "max-points"
    refs = _orbit_of(evaluate, origin or first, period)
    travel = 0.0  # s run since the last stable point (settings.unstable_span)
    while len(points) < settings.max_points:
        a = points[-1]
        y_a = np.append(a.state, a.s)
        step = _step(ds, a.tangent, settings.s_step_max)
        c = correct(evaluate, y_a + step * a.tangent, a.tangent, period=period, tolerance=settings.tolerance,
                    max_step=max(step, settings.ds_min), admissible=admissible, chord=a.bordered)
        b = None if c is None else make_point(c.x, c.s, c.jacobian, c.g_s, a.tangent)
        if b is None or math.acos(min(1.0, abs(float(b.tangent @ a.tangent)))) > settings.max_turn:
            ds = 0.5 * step
            if ds < settings.ds_min:
                stop = "step-too-small"
                break
            continue
        crossed = b.s < settings.s_min or b.s > settings.s_max
        if crossed:
            bound = settings.s_min if b.s < settings.s_min else settings.s_max
            b = _bound_point(evaluate, a, bound, period, settings, admissible)
            if b is None:
                stop = "bound-not-solved"
                break
        if period > 1 and least_period(evaluate, b.state, b.s, period) < period:
            stop = "lower-period"
            break
        if not (skip_first_step and len(points) == 1):
            bifs.extend(detect(evaluate, a, b, len(points) - 1, period=period, settings=settings,
                               admissible=admissible))
        points.append(b)
        travel = 0.0 if b.stable else travel + abs(b.s - a.s)
        if crossed:
            stop = "s-bound"
            break
        if settings.unstable_span is not None and travel >= settings.unstable_span:
            stop = "left-stable"
            break
        if len(points) > 3 and _passes(refs, a, b):
            stop = "closed"
            break
        if c.iterations <= EASY_ITERATIONS:
            ds = min(ds * GROWTH, settings.ds_max)
    return Branch(period, tuple(points), merge_clusters(bifs, settings.s_tolerance), stop)


def merge_clusters(bifs: list, s_tolerance: float) -> tuple:
    """Net crossings: detections of one type on neighbouring steps within ``s_tolerance`` in s form a cluster.

    Rounding noise in a multiplier that sits near the unit circle (p = 0.5's
    floor, docs/model.md) makes the test function change sign back and forth
    there: an odd cluster is one crossing (its middle member is kept), an even
    one no crossing (a touch).
    """
    out, i = [], 0
    while i < len(bifs):
        j = i + 1
        while (j < len(bifs) and bifs[j].type == bifs[i].type and bifs[j].index - bifs[j - 1].index <= 2
               and abs(bifs[j].s - bifs[j - 1].s) <= s_tolerance):
            j += 1
        if (j - i) % 2 == 1:
            out.append(bifs[i + (j - i) // 2])
        i = j
    return tuple(out)


def continue_branch(evaluate, x_guess, s0: float, direction: int, *, period: int = 1,
                    settings: ContinuationSettings, admissible=_always) -> Branch:
    """Solve the fixed point of f^period near ``x_guess`` at ``s0`` and continue it towards ``direction`` (+1/-1)."""
    first = start_point(evaluate, x_guess, s0, direction, period=period, settings=settings,
                        admissible=admissible)
    if first is None:
        return Branch(period, (), (), "no-start")
    return follow(evaluate, first, period=period, settings=settings, admissible=admissible)
