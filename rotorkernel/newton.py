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
        start), "stalled" (the trust radius fell below MIN_RADIUS).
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
                      max_iterations: int = 40, radius: float = 0.1, admissible=_always) -> NewtonResult:
    """Solve f^period(x) = x at parameter ``s`` from ``x0`` with a trust-region Newton.

    ``radius`` is the initial trust radius (2-norm of a step in x); each
    iteration evaluates the Jacobian once, each rejected trial costs one map
    evaluation without it.
    """
    x = np.array(x0, dtype=np.float64)
    out = evaluate(x, s, period, True) if admissible(x) else None
    if out is None:
        return NewtonResult(x, None, math.inf, 0, False, "undefined")
    fx, jac = out
    iterations = 1
    while True:
        g = fx - x
        res = float(np.max(np.abs(g)))
        if res <= tolerance:
            return NewtonResult(x, jac, res, iterations, True, "converged")
        if iterations >= max_iterations:
            return NewtonResult(x, jac, res, iterations, False, "max-iterations")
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
        x = trial
        fx, jac = full
        iterations += 1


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
           tolerance: float, max_step: float, admissible) -> np.ndarray | None:
    """Chord iterations on the corrector's system with the fixed matrix [``bordered``; direction]: the
    converged y, or None when a step fails to contract the residual by CHORD_CONTRACTION."""
    h = np.vstack([bordered, direction[None, :]])
    y = np.array(y_pred, dtype=np.float64)
    n, last = y.size - 1, math.inf
    for _ in range(CHORD_ITERATIONS):
        x = y[:n]
        out = evaluate(x, float(y[n]), period, False) if admissible(x) else None
        if out is None:
            return None
        g = out[0] - x
        res = float(np.max(np.abs(g)))
        if res <= tolerance:
            return y
        if res > CHORD_CONTRACTION * last:
            return None
        last = res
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
        y_c = _chord(evaluate, y_pred, direction, chord, period=period, tolerance=tolerance, max_step=max_step,
                     admissible=admissible)
        done = None if y_c is None else _solved(evaluate, y_c, period, tolerance, 1, admissible)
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


def _solved(evaluate, y: np.ndarray, period: int, tolerance: float, iterations: int, admissible) -> Corrected | None:
    """``y`` as a corrected point (Jacobian and dG/ds evaluated there), None unless it meets the tolerance."""
    n = y.size - 1
    x, s = y[:n], float(y[n])
    out = evaluate(x, s, period, True) if admissible(x) else None
    if out is None or np.max(np.abs(out[0] - x)) > tolerance:
        return None
    g_s = s_derivative(evaluate, x, s, period)
    return None if g_s is None else Corrected(x.copy(), s, out[1], g_s, iterations)
