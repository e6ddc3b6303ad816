"""Branch switching at a period doubling: the period-2k branch born there, continued.

Generic, on the map callable of :mod:`rotorkernel.newton`; it uses both the
continuation (:func:`rotorkernel.continuation.follow`) and the bifurcation
tests (:mod:`rotorkernel.bifurcations`), which is why it is a module of its own.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .bifurcations import PERIOD_DOUBLING, critical_vector
from .branch_data import Bifurcation, ContinuationSettings, make_point
from .continuation import follow
from .newton import _always, correct

#: Amplitude (2-norm in x) of the first point of a period-2k branch along the
#: critical eigenvector; the branch's s-offset from the doubling is O(amplitude^2).
SWITCH_AMPLITUDE = 0.02
#: A period-2k point within this max-norm distance of its f^k image lies on the
#: parabola through a parent doubling (located to 1e-3 in s, the orbit's two
#: halves are O(sqrt(1e-3)) apart there; distinct orbits at a genuine fold of
#: the study are O(0.1) and more apart).
PARENT_DISTANCE = 0.2


def switch_period_doubling(evaluate, bif: Bifurcation, *, settings: ContinuationSettings,
                           amplitude: float = SWITCH_AMPLITUDE, admissible=_always, doublings=None):
    """The period-2k branch born at the period doubling ``bif`` of a period-k branch, continued.

    The first point solves f^2k(x) = x on the hyperplane v . (x - x_pd) = amplitude
    (v: the eigenvector of -1), so the corrector lands on the doubled branch,
    which leaves the period-k branch along v; it must not be a fixed point of
    f^k. Returns the continued :class:`rotorkernel.branch_data.Branch`, or
    None if no such point was found (the amplitude is quartered twice on failure).
    ``doublings``: all period doublings of the parent branch (default: ``bif``);
    the doubled branch meets its parent at each of them (see
    :func:`without_parent_doublings`).
    """
    period = 2 * bif.period
    out = evaluate(bif.state, bif.s, bif.period, True)
    if out is None:
        return None
    v = critical_vector(out[1])
    direction = np.append(v, 0.0)
    y0 = np.append(bif.state, bif.s)
    for _ in range(3):
        c = correct(evaluate, y0 + amplitude * direction, direction, period=period,
                    tolerance=settings.tolerance, admissible=admissible)
        if c is not None:
            half = evaluate(c.x, c.s, bif.period, False)
            if half is not None and np.max(np.abs(half[0] - c.x)) > 0.1 * amplitude:
                first = make_point(c.x, c.s, c.jacobian, c.g_s, direction)
                branch = follow(evaluate, first, period=period, settings=settings, admissible=admissible,
                                skip_first_step=True)
                return without_parent_doublings(evaluate, branch, bif.period, doublings or [bif], settings)
        amplitude *= 0.25
    return None


def without_parent_doublings(evaluate, branch, parent_period: int, doublings, settings):
    """``branch`` without the crossings it has where it meets its parent, each of its bifurcations once.

    Where the period-2k orbit shrinks onto the period-k one at a doubling, its
    critical multiplier touches +1 without crossing (the branch is a parabola in
    s with its vertex on the parent); a sign change of the fold test there, or
    of the Neimark-Sacker test when the two multipliers near +1 leave the real
    axis, is rounding. Such a point is dropped when a parent doubling lies
    within its bracket widened by s_tolerance and the orbit there is within
    PARENT_DISTANCE of being a fixed point of f^k. A bifurcation met again at
    the other point of the same orbit is kept once (:func:`_same_orbit`).
    """
    kept = []
    for b in branch.bifurcations:
        if b.type != PERIOD_DOUBLING and any(abs(b.s - d.s) <= settings.s_tolerance + (b.bracket[1] - b.bracket[0])
                                             for d in doublings):
            half = evaluate(b.state, b.s, parent_period, False)
            if half is not None and np.max(np.abs(half[0] - b.state)) <= PARENT_DISTANCE:
                continue
        if not any(_same_orbit(evaluate, b, k, branch.period, settings) for k in kept):
            kept.append(b)
    return dataclasses.replace(branch, bifurcations=tuple(kept))


def _same_orbit(evaluate, b: Bifurcation, other: Bifurcation, period: int, settings) -> bool:
    """``b`` is ``other`` seen at another point of the same period-``period`` orbit (f^j of its state).

    A closed period-2k branch passes through both points of each of its orbits,
    so it meets each of its bifurcations twice, at the same s.
    """
    if b.type != other.type or abs(b.s - other.s) > settings.s_tolerance:
        return False
    for j in range(1, period):
        out = evaluate(other.state, other.s, j, False)
        if out is not None and np.max(np.abs(out[0] - b.state)) <= PARENT_DISTANCE:
            return True
    return False


__all__ = ["PARENT_DISTANCE", "SWITCH_AMPLITUDE", "switch_period_doubling", "without_parent_doublings"]
