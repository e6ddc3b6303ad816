"""Fixed points of a map, generically: a trust-region (Levenberg-Marquardt) Newton and a PALC corrector.

A *map* is any callable ``evaluate(x, s, period, jacobian)`` returning
``(f^period(x), J)`` with J the Jacobian of f^period in x (None when
``jacobian`` is False), or None where the map is not defined. Nothing here knows
about the rotor: :mod:`rotorkernel.shooting` supplies the stroboscopic map, the
tests supply maps with known answers. ``admissible(x)`` excludes a region of x
outright (for the rotor: the bearing wall); a step into it is never taken.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Trust-region update (Nocedal & Wright, Algorithm 4.1): accept a step whose
#: actual reduction of |G|^2 is at least this fraction of the predicted one ...
ACCEPT_RATIO = 0.1
#: ... grow the radius when the ratio exceeds this and the step hit the bound ...
GROW_RATIO = 0.75
#: ... shrink it when the ratio is below this.
SHRINK_RATIO = 0.25
#: Step in s of the central difference dG/ds (s and x are both of order 1).
DS_DIFF = 1e-6
#: Smallest trust radius before the solve gives up (below it the step is noise).
MIN_RADIUS = 1e-13
#: A Newton iteration is slow when its residual falls by less than this factor and its step did not
#: grow the trust radius: from a start within reach of a regular root the residual falls by orders of
#: magnitude per iteration (quadratically); on the way to a root farther than the radius the steps
#: are clipped but the model is good, so the radius grows; near no root the residual creeps
#: (:func:`solve_fixed_point`'s ``slow_limit``).
SLOW_FACTOR = 0.5
#: Chord iterations of the corrector (a nearby point's Jacobian reused, one map evaluation
#: without Jacobian each: a third of the lanes of one with it, and no dG/ds) before it falls
#: back to Newton, and the residual reduction each must achieve (linear convergence at a rate
#: of 0.5 or better; a predictor within a step of the point it reuses converges in 3 to 6).
CHORD_ITERATIONS = 10
CHORD_CONTRACTION = 0.5
#: A root of P^k(x) = x is of lower period d when P^d(x) = x to this max-norm
#: distance (far above a solve's 1e-10, far below the distinct points of a
#: genuine period-k orbit).
LOWER_PERIOD_DISTANCE = 1e-6
#: Residual reduction expected of the first chord step of :func:`solve_with_chord` (a branch point
#: checked at twice its steps, the chord matrix its Jacobian at its own steps): measured 1e-3 to
#: 1e-6 at (zeta0 0.05, p 2), the residual 1e-9 to 2e-8 before it and 1e-11 to 1e-14 after.
CHORD_FIRST_RATE = 1e-3


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of a fixed-point solve.

    Attributes
    ----------
    x : last iterate (the fixed point when ``converged``).
    jacobian : Jacobian of the map at ``x`` (None if never evaluated there).
    residual : max-norm of f(x) - x at ``x``.
    iterations : Jacobian evaluations used.
    converged : residual <= tolerance.
    reason : "converged", "max-iterations", "undefined" (map not defined at the
        start), "stalled" (the trust radius fell below MIN_RADIUS), "slow" (``slow_limit``
        slow iterations in a row, :data:`SLOW_FACTOR`).
    """

    x: np.ndarray
    jacobian: np.ndarray | None
    residual: float
    iterations: int
    converged: bool
    reason: str


def least_period(evaluate, x, s: float, period: int) -> int:
    """The least d dividing ``period`` with f^d(x) = x to LOWER_PERIOD_DISTANCE (``period`` itself if none)."""
    for d in range(1, period):
        if period % d == 0:
            out = evaluate(x, s, d, False)
            if out is not None and np.max(np.abs(out[0] - x)) <= LOWER_PERIOD_DISTANCE:
                return d
    return period


def _always(_x) -> bool:
    return True


def _bounded_step(a: np.ndarray, g: np.ndarray, radius: float) -> np.ndarray:
    """Minimiser of |g + a d| subject to |d| <= radius (Levenberg-Marquardt, via the SVD of a)."""
    u, sig, vt = np.linalg.svd(a)
    c = u.T @ g

    def step(lam: float) -> np.ndarray:
        return -vt.T @ (sig * c / (sig * sig + lam))

    d = step(0.0) if sig[-1] > 1e-14 * max(sig[0], 1e-300) else step(1e-14 * sig[0] ** 2)
    if np.linalg.norm(d) <= radius:
        return d
    lo, hi = 0.0, max(sig[0] ** 2, 1e-300)
    while np.linalg.norm(step(hi)) > radius:
        hi *= 4.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.linalg.norm(step(mid)) > radius:
            lo = mid
        else:
            hi = mid
    return step(hi)


def solve_fixed_point(evaluate, x0, s: float, *, period: int = 1, tolerance: float = 1e-10,
                      max_iterations: int = 40, radius: float = 0.1, admissible=_always,
                      slow_limit: int | None = None) -> NewtonResult:
    """Solve f^period(x) = x at parameter ``s`` from ``x0`` with a trust-region Newton.

    ``radius`` is the initial trust radius (2-norm of a step in x); each
    iteration evaluates the Jacobian once, each rejected trial costs one map
    evaluation without it. ``slow_limit``: give up (reason "slow") after that many
    iterations in a row each left the residual above SLOW_FACTOR times the one before
    without growing the trust radius; None: only ``max_iterations`` bounds the solve.
    """
    if slow_limit is not None and (int(slow_limit) != slow_limit or slow_limit < 1):
        raise ValueError(f"slow_limit = {slow_limit!r}: must be an integer >= 1 (slow iterations in a row "
                         "before the solve gives up), or None for no limit")
    x = np.array(x0, dtype=np.float64)
    out = evaluate(x, s, period, True) if admissible(x) else None
    if out is None:
        return NewtonResult(x, None, math.inf, 0, False, "undefined")
    fx, jac = out
    iterations, slow, last, grew = 1, 0, math.inf, False
    while True:
        g = fx - x
        res = float(np.max(np.abs(g)))
        if res <= tolerance:
            return NewtonResult(x, jac, res, iterations, True, "converged")
        if iterations >= max_iterations:
            return NewtonResult(x, jac, res, iterations, False, "max-iterations")
        slow = slow + 1 if res > SLOW_FACTOR * last and not grew else 0
        if slow_limit is not None and slow >= slow_limit:
            return NewtonResult(x, jac, res, iterations, False, "slow")
        last, start_radius = res, radius
        a = jac - np.eye(x.size)
        while True:
            if radius < MIN_RADIUS:
                return NewtonResult(x, jac, res, iterations, False, "stalled")
            d = _bounded_step(a, g, radius)
            trial = x + d
            new = evaluate(trial, s, period, False) if admissible(trial) else None
            if new is None:
                radius = 0.25 * np.linalg.norm(d)
                continue
            g_new = new[0] - trial
            predicted = g @ g - np.sum((g + a @ d) ** 2)
            ratio = (g @ g - g_new @ g_new) / predicted if predicted > 0 else -1.0
            if ratio < SHRINK_RATIO:
                radius = 0.25 * np.linalg.norm(d)
            elif ratio > GROW_RATIO and np.linalg.norm(d) >= 0.99 * radius:
                radius *= 2.0
            if ratio > ACCEPT_RATIO:
                full = evaluate(trial, s, period, True)
                if full is not None:
                    break
                radius = 0.25 * np.linalg.norm(d)
        x, grew = trial, radius > start_radius
        fx, jac = full
        iterations += 1


def _evaluate(evaluate, x, s: float, period: int, jacobian: bool):
    """(``evaluate(x, s, period, jacobian)``, whether it has the Jacobian): without it where only the
    Jacobian is undefined (a perturbed trajectory left the domain), as an evaluation without it would be."""
    if jacobian:
        out = evaluate(x, s, period, True)
        if out is not None:
            return out, True
    return evaluate(x, s, period, False), False


def solve_with_chord(evaluate, x0, s: float, jacobian: np.ndarray, *, period: int = 1, tolerance: float = 1e-10,
                     admissible=_always) -> NewtonResult:
    """:func:`solve_fixed_point` from ``x0``, chord iterations with ``jacobian`` first.

    ``jacobian``: the Jacobian of a nearby map at a nearby point (the same orbit at half the step
    count, where a branch point is checked at twice its steps). Each chord iteration is one map
    evaluation without Jacobian, except where the residual is predicted to meet ``tolerance``
    (CHORD_FIRST_RATE, then the rate measured between the last two): that evaluation comes with
    the Jacobian, which is then the one at the root (the centre lane of a Jacobian is bitwise the
    evaluation without it, so the iterates do not depend on the prediction). The root and its
    Jacobian are what the trust-region Newton returns, to the same tolerance; it runs from ``x0``
    when a chord step fails to contract the residual by CHORD_CONTRACTION or leaves the admissible
    region.
    """
    x = np.array(x0, dtype=np.float64)
    a = np.asarray(jacobian) - np.eye(x.size)
    last, predicted = math.inf, math.inf
    for _ in range(CHORD_ITERATIONS):
        out, with_jacobian = (_evaluate(evaluate, x, s, period, predicted <= tolerance) if admissible(x)
                              else (None, False))
        if out is None:
            break
        g = out[0] - x
        res = float(np.max(np.abs(g)))
        if res <= tolerance:
            full = out if with_jacobian else evaluate(x, s, period, True)
            if full is None:
                break
            return NewtonResult(x, full[1], res, 1, True, "converged")
        if res > CHORD_CONTRACTION * last:
            break
        predicted = res * (CHORD_FIRST_RATE if last == math.inf else res / last)
        last = res
        try:
            x = x - np.linalg.solve(a, g)
        except np.linalg.LinAlgError:
            break
    return solve_fixed_point(evaluate, x0, s, period=period, tolerance=tolerance, admissible=admissible)


def s_derivative(evaluate, x: np.ndarray, s: float, period: int) -> np.ndarray | None:
    """dG/ds of G = f^period(x) - x by a central difference in s (None where undefined)."""
    up = evaluate(x, s + DS_DIFF, period, False)
    down = evaluate(x, s - DS_DIFF, period, False)
    if up is None or down is None:
        return None
    return (up[0] - down[0]) / (2.0 * DS_DIFF)


def tangent(jac: np.ndarray, g_s: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """Unit null vector of [J - I, dG/ds], oriented along ``previous`` (or towards +s)."""
    n = jac.shape[0]
    _, _, vt = np.linalg.svd(np.hstack([jac - np.eye(n), g_s[:, None]]))
    t = vt[-1]
    ref = t[-1] if previous is None else t @ previous
    return -t if ref < 0 else t


@dataclass(frozen=True)
class Corrected:
    """A point the pseudo-arclength corrector converged to: y = (x, s), the map's Jacobian and dG/ds there."""

    x: np.ndarray
    s: float
    jacobian: np.ndarray
    g_s: np.ndarray
    iterations: int


def _chord(evaluate, y_pred: np.ndarray, direction: np.ndarray, bordered: np.ndarray, *, period: int,
           tolerance: float, max_step: float, admissible):
    """Chord iterations on the corrector's system with the fixed matrix [``bordered``; direction]:
    (the converged y, the map's evaluation there with its Jacobian if it was evaluated so), or None
    when a step fails to contract the residual by CHORD_CONTRACTION.

    An iteration whose residual the last two predict to meet ``tolerance`` evaluates the Jacobian
    too (:func:`solve_with_chord`: the iterates do not depend on it)."""
    h = np.vstack([bordered, direction[None, :]])
    y = np.array(y_pred, dtype=np.float64)
    n, last, predicted = y.size - 1, math.inf, math.inf
    for _ in range(CHORD_ITERATIONS):
        x = y[:n]
        out, with_jacobian = (_evaluate(evaluate, x, float(y[n]), period, predicted <= tolerance) if admissible(x)
                              else (None, False))
        if out is None:
            return None
        g = out[0] - x
        res = float(np.max(np.abs(g)))
        if res <= tolerance:
            return y, (out if with_jacobian else None)
        if res > CHORD_CONTRACTION * last:
            return None
        predicted, last = (res * res / last if last < math.inf else math.inf), res
        try:
            d = -np.linalg.solve(h, np.concatenate([g, [direction @ (y - y_pred)]]))
        except np.linalg.LinAlgError:
            return None
        norm = np.linalg.norm(d)
        y = y + (d * (max_step / norm) if norm > max_step else d)
    return None


def correct(evaluate, y_pred: np.ndarray, direction: np.ndarray, *, period: int, tolerance: float,
            max_iterations: int = 8, max_step: float = 0.2, admissible=_always,
            chord: np.ndarray | None = None) -> Corrected | None:
    """Newton on [f^period(x) - x; direction . (y - y_pred)] = 0 from ``y_pred`` (None on failure).

    Steps are bounded to ``max_step`` (2-norm in y) and never enter the
    inadmissible region; converged when the residual's max-norm is <= tolerance.
    ``chord``: the bordered Jacobian [J - I, dG/ds] of a nearby solved point; chord
    iterations with it come first (:func:`_chord`), and only the converged point's
    Jacobian and dG/ds are evaluated (``iterations`` 1: Jacobians evaluated); Newton
    from ``y_pred`` if they do not converge.
    """
    if chord is not None:
        found = _chord(evaluate, y_pred, direction, chord, period=period, tolerance=tolerance, max_step=max_step,
                       admissible=admissible)
        done = None if found is None else _solved(evaluate, found[0], period, tolerance, 1, admissible, found[1])
        if done is not None:
            return done
    y = np.array(y_pred, dtype=np.float64)
    n = y.size - 1
    for it in range(1, max_iterations + 1):
        x, s = y[:n], float(y[n])
        out = evaluate(x, s, period, True) if admissible(x) else None
        g_s = s_derivative(evaluate, x, s, period) if out is not None else None
        if out is None or g_s is None:
            return None
        g = out[0] - x
        if np.max(np.abs(g)) <= tolerance:
            return Corrected(x.copy(), s, out[1], g_s, it)
        h = np.vstack([np.hstack([out[1] - np.eye(n), g_s[:, None]]), direction[None, :]])
        rhs = np.concatenate([g, [direction @ (y - y_pred)]])
        try:
            d = -np.linalg.solve(h, rhs)
        except np.linalg.LinAlgError:
            return None
        norm = np.linalg.norm(d)
        if norm > max_step:
            d *= max_step / norm
        y = y + d
    return _solved(evaluate, y, period, tolerance, max_iterations, admissible)


def _solved(evaluate, y: np.ndarray, period: int, tolerance: float, iterations: int, admissible,
            out=None) -> Corrected | None:
    """``y`` as a corrected point (Jacobian and dG/ds evaluated there), None unless it meets the tolerance.
    ``out``: the map's evaluation at ``y`` with its Jacobian, if already done."""
    n = y.size - 1
    x, s = y[:n], float(y[n])
    if out is None:
        out = evaluate(x, s, period, True) if admissible(x) else None
    if out is None or np.max(np.abs(out[0] - x)) > tolerance:
        return None
    g_s = s_derivative(evaluate, x, s, period)
    return None if g_s is None else Corrected(x.copy(), s, out[1], g_s, iterations)
