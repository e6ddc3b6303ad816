"""Detection, location and typing of bifurcations on a continued branch (the switch at a period doubling: :mod:`rotorkernel.switching`).

Test functions of the multipliers mu_i (eigenvalues of the Jacobian of f^k),
each real for a real map and zero exactly at its crossing:

* period doubling: prod (mu_i + 1), a real multiplier through -1;
* fold: prod (mu_i - 1), a real multiplier through +1;
* Neimark-Sacker: prod_{i<j} (mu_i mu_j - 1) (the bialternate product), a
  complex pair through the unit circle. It also vanishes where two real
  multipliers have mu_i mu_j = 1 (a neutral saddle, no bifurcation), or two of
  different complex pairs do off the unit circle: a sign change whose critical pair
  is real, or not on the unit circle (NS_MODULUS_TOLERANCE), is not reported.

A sign change between consecutive branch points is located by bisection in
arclength (corrector from the first point along its tangent) until the two
bracketing points are within ``s_tolerance`` in s, then interpolated linearly
in the test function.
"""

from __future__ import annotations

import cmath
import math
from functools import lru_cache

import numpy as np

from .branch_data import Bifurcation, BranchPoint, ContinuationSettings, make_point
from .newton import _always, correct

PERIOD_DOUBLING, NEIMARK_SACKER, FOLD = "period-doubling", "neimark-sacker", "fold"
BIFURCATION_TYPES = (PERIOD_DOUBLING, NEIMARK_SACKER, FOLD)
#: A multiplier counts as complex (for typing a Neimark-Sacker point) above this |Im|.
IMAG_TOL = 1e-7
#: Largest ||mu| - 1| of a located Neimark-Sacker pair. The bialternate product also vanishes where
#: two multipliers of different pairs have mu_i mu_j = 1 off the unit circle (|mu_i| = 1 / |mu_j|):
#: no bifurcation. Every Neimark-Sacker point of the 20 paper cells has ||mu| - 1| <= 8.5e-4; the
#: one such product found there, on a period-2 branch of (0.2, 2) at s = 2.0217, has |mu| = 1.47.
NS_MODULUS_TOLERANCE = 0.05
#: Most bisection steps of one location (arclength halves each time).
MAX_BISECTIONS = 40


@lru_cache(maxsize=None)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The index pairs i < j of n multipliers (the bialternate product's factors)."""
    return np.triu_indices(n, 1)


def test_value(kind: str, mu: np.ndarray) -> float:
    """The test function of ``kind`` at multipliers ``mu``."""
    if kind == PERIOD_DOUBLING:
        return float(np.prod(mu + 1.0).real)
    if kind == FOLD:
        return float(np.prod(mu - 1.0).real)
    i, j = _pairs(mu.size)
    return float(np.prod(mu[i] * mu[j] - 1.0).real)


def critical_multiplier(kind: str, mu: np.ndarray) -> complex:
    """The multiplier that crosses for ``kind`` (Im >= 0 for a complex one)."""
    if kind == PERIOD_DOUBLING:
        m = mu[np.argmin(np.abs(mu + 1.0))]
    elif kind == FOLD:
        m = mu[np.argmin(np.abs(mu - 1.0))]
    else:
        i, j = _pairs(mu.size)
        k = np.argmin(np.abs(mu[i] * mu[j] - 1.0))
        m = mu[i[k]] if abs(mu[i[k]].imag) >= abs(mu[j[k]].imag) else mu[j[k]]
    m = complex(m)
    return m.conjugate() if m.imag < 0 else m


def _at(evaluate, a: BranchPoint, sigma: float, period, settings, admissible) -> BranchPoint | None:
    """The branch point at arclength ``sigma`` along ``a``'s tangent."""
    y = np.append(a.state, a.s) + sigma * a.tangent
    c = correct(evaluate, y, a.tangent, period=period, tolerance=settings.tolerance, admissible=admissible,
                chord=a.bordered)
    return None if c is None else make_point(c.x, c.s, c.jacobian, c.g_s, a.tangent)


def locate(evaluate, kind: str, a: BranchPoint, b: BranchPoint, index: int, *, period: int,
           settings: ContinuationSettings, admissible=_always) -> Bifurcation | None:
    """Locate the ``kind`` crossing between ``a`` and ``b`` (None for a neutral saddle)."""
    lo, hi = (0.0, a), (float(a.tangent @ (np.append(b.state, b.s) - np.append(a.state, a.s))), b)
    sign_lo = math.copysign(1.0, test_value(kind, a.multipliers))
    for _ in range(MAX_BISECTIONS):
        if abs(hi[1].s - lo[1].s) <= settings.s_tolerance:
            break
        mid_sigma = 0.5 * (lo[0] + hi[0])
        mid = _at(evaluate, a, mid_sigma, period, settings, admissible)
        if mid is None:
            break
        if math.copysign(1.0, test_value(kind, mid.multipliers)) == sign_lo:
            lo = (mid_sigma, mid)
        else:
            hi = (mid_sigma, mid)
    p_lo, p_hi = lo[1], hi[1]
    f_lo, f_hi = test_value(kind, p_lo.multipliers), test_value(kind, p_hi.multipliers)
    w = f_lo / (f_lo - f_hi) if f_lo != f_hi else 0.5
    w = min(max(w, 0.0), 1.0)
    near = p_lo if w < 0.5 else p_hi
    mu = critical_multiplier(kind, near.multipliers)
    if kind == NEIMARK_SACKER and (abs(mu.imag) <= IMAG_TOL or abs(abs(mu) - 1.0) > NS_MODULUS_TOLERANCE):
        return None
    rotation = cmath.phase(mu) / (2.0 * math.pi) if kind == NEIMARK_SACKER else math.nan
    return Bifurcation(float(p_lo.s + w * (p_hi.s - p_lo.s)), kind, period, mu, rotation,
                       (float(min(p_lo.s, p_hi.s)), float(max(p_lo.s, p_hi.s))),
                       bool(abs(p_hi.s - p_lo.s) <= settings.s_tolerance),
                       p_lo.state + w * (p_hi.state - p_lo.state), index)


def detect(evaluate, a: BranchPoint, b: BranchPoint, index: int, *, period: int,
           settings: ContinuationSettings, admissible=_always) -> list[Bifurcation]:
    """Every test function that changes sign between ``a`` and ``b``, located and typed."""
    found = []
    for kind in BIFURCATION_TYPES:
        if test_value(kind, a.multipliers) * test_value(kind, b.multipliers) < 0:
            bif = locate(evaluate, kind, a, b, index, period=period, settings=settings, admissible=admissible)
            if bif is not None:
                found.append(bif)
    return found


def critical_vector(jac: np.ndarray) -> np.ndarray:
    """Unit real eigenvector of the eigenvalue of ``jac`` nearest -1."""
    mu, vecs = np.linalg.eig(jac)
    v = np.real(vecs[:, np.argmin(np.abs(mu + 1.0))])
    return v / np.linalg.norm(v)


def iterated(f):
    """A generic map ``evaluate(x, s, period, jacobian)`` from one step ``f(x, s) -> (f(x), Df(x))``.

    The period-k map composes f k times (chain rule for the Jacobian). For
    systems with a known answer in the tests.
    """

    def evaluate(x, s, period, jacobian):
        x = np.asarray(x, dtype=np.float64)
        jac = np.eye(x.size)
        for _ in range(period):
            out = f(x, s)
            if out is None:
                return None
            x, d = out
            jac = d @ jac
        return x, (jac if jacobian else None)

    return evaluate


__all__ = ["BIFURCATION_TYPES", "FOLD", "NEIMARK_SACKER", "PERIOD_DOUBLING", "critical_multiplier",
           "detect", "iterated", "locate", "test_value"]
