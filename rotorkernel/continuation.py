"""Pseudo-arclength continuation of fixed points of a map in a parameter s, generically.

The map is the callable of :mod:`rotorkernel.newton` (``evaluate(x, s, period,
jacobian)``). A branch is followed from a solved point along its tangent in
(x, s): predictor ``y + ds t``, corrector on the hyperplane through the
predictor orthogonal to t (:func:`rotorkernel.newton.correct`), so folds in s
are passed. Step control: a step is halved when the corrector fails or the
tangent turns by more than ``max_turn`` radians, and grown by
``GROWTH`` after an easy step, within [ds_min, ds_max]. Between consecutive
points the bifurcation tests of :mod:`rotorkernel.bifurcations` run and every
crossing is located. Nothing here knows about the rotor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .newton import _always, correct, s_derivative, solve_fixed_point, tangent

#: Step growth after a corrector that needed at most EASY_ITERATIONS Jacobians.
GROWTH = 1.5
EASY_ITERATIONS = 3
#: A step passes through a point when it comes within this fraction of the
#: step's length of it (a smooth closed branch meets its start up to O(ds^2)).
CLOSURE_FRACTION = 0.2


@dataclass(frozen=True)
class ContinuationSettings:
    """Numerics of one continuation run.

    Attributes
    ----------
    s_min, s_max : the branch stops where s leaves [s_min, s_max] (the end point is solved at the bound).
    ds, ds_min, ds_max : first, smallest and largest arclength step in (x, s).
    max_points : most points on one branch.
    tolerance : max-norm of f^k(x) - x a point must meet.
    s_tolerance : |s_hi - s_lo| of the bracket a bifurcation is located to.
    max_turn : largest angle (radians) between consecutive tangents.
    """

    s_min: float
    s_max: float
    ds: float = 0.02
    ds_min: float = 1e-5
    ds_max: float = 0.05
    max_points: int = 2000
    tolerance: float = 1e-10
    s_tolerance: float = 1e-3
    max_turn: float = 0.3


@dataclass(frozen=True)
class BranchPoint:
    """One fixed point of f^period on a branch.

    Attributes
    ----------
    s : the parameter.
    state : the point (the map's coordinates; rotor wrappers give the model's state layout).
    multipliers : (n,) complex eigenvalues of the Jacobian of f^period, largest modulus first.
    stable : all multipliers inside the unit circle.
    tangent : (n + 1,) unit tangent of the branch in (x, s), in the map's coordinates.
    """

    s: float
    state: np.ndarray
    multipliers: np.ndarray
    stable: bool
    tangent: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class Bifurcation:
    """A multiplier crossing the unit circle on a branch.

    Attributes
    ----------
    s : located parameter value (interpolated inside ``bracket``).
    type : "period-doubling" (real, through -1), "neimark-sacker" (complex pair), "fold" (through +1).
    period : period of the branch it lies on.
    multiplier : the critical multiplier at the bracket end nearer the crossing (Im >= 0).
    rotation_number : arg(multiplier) / 2 pi for a Neimark-Sacker point, NaN otherwise.
    bracket : (s_lo, s_hi), the two solved points the crossing lies between; |s_hi - s_lo| <= s_tolerance
        unless ``located`` is False.
    located : the bracket met the s tolerance.
    state : the point at ``s`` (linear interpolation between the bracket ends).
    index : the branch point after which it lies.
    """

    s: float
    type: str
    period: int
    multiplier: complex
    rotation_number: float
    bracket: tuple[float, float]
    located: bool
    state: np.ndarray = field(repr=False)
    index: int = -1


@dataclass(frozen=True)
class Branch:
    """A continued branch: its points in continuation order, the bifurcations on it, why it stopped."""

    period: int
    points: tuple[BranchPoint, ...]
    bifurcations: tuple[Bifurcation, ...]
    stop: str

    @property
    def s(self) -> np.ndarray:
        """The points' parameter values."""
        return np.array([pt.s for pt in self.points])

    def stable_intervals(self) -> list[tuple[float, float]]:
        """The s-intervals of stable stretches, cut at the located bifurcations (in continuation order)."""
        out: list[tuple[float, float]] = []
        start = None
        for i, pt in enumerate(self.points):
            if pt.stable and start is None:
                start = pt.s if i == 0 else self._boundary(i - 1)
            if not pt.stable and start is not None:
                out.append(tuple(sorted((start, self._boundary(i - 1)))))
                start = None
        if start is not None:
            out.append(tuple(sorted((start, self.points[-1].s))))
        return out

    def _boundary(self, i: int) -> float:
        """Where stability changes between points i and i + 1: the bifurcation there, else the midpoint."""
        for b in self.bifurcations:
            if b.index == i:
                return b.s
        return 0.5 * (self.points[i].s + self.points[i + 1].s)


def make_point(x, s, jac, g_s, previous) -> BranchPoint:
    """A branch point from a solved (x, s), its Jacobian and dG/ds; tangent oriented along ``previous``."""
    mu = np.linalg.eigvals(jac)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    return BranchPoint(float(s), np.array(x), mu, bool(np.max(np.abs(mu)) < 1.0),
                       tangent(jac, g_s, previous))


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


def follow(evaluate, first: BranchPoint, *, period: int, settings: ContinuationSettings,
           admissible=_always, skip_first_step: bool = False) -> Branch:
    """Continue the branch from ``first`` along its tangent until s leaves [s_min, s_max] or the steps fail.

    ``skip_first_step``: no bifurcation test on the first step (a branch switched
    onto at a bifurcation starts next to it). A branch that comes back to its
    first point, or to an image f^j of it (the same orbit of period > 1), stops
    as "closed": it has been followed once round.
    """
    from .bifurcations import detect

    points = [first]
    bifs: list = []
    ds = settings.ds
    stop = "max-points"
    refs = _orbit_of(evaluate, first, period)
    while len(points) < settings.max_points:
        a = points[-1]
        y_a = np.append(a.state, a.s)
        c = correct(evaluate, y_a + ds * a.tangent, a.tangent, period=period, tolerance=settings.tolerance,
                    max_step=max(ds, settings.ds_min), admissible=admissible)
        b = None if c is None else make_point(c.x, c.s, c.jacobian, c.g_s, a.tangent)
        if b is None or math.acos(min(1.0, abs(float(b.tangent @ a.tangent)))) > settings.max_turn:
            ds *= 0.5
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
        if not (skip_first_step and len(points) == 1):
            bifs.extend(detect(evaluate, a, b, len(points) - 1, period=period, settings=settings,
                               admissible=admissible))
        points.append(b)
        if crossed:
            stop = "s-bound"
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
