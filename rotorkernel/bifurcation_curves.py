"""Curves of period-doubling and Neimark-Sacker points in (zeta0, s): one located bifurcation continued in zeta0.

A *family* is a callable ``family(zeta0) -> evaluate``, ``evaluate`` the map of
:mod:`rotorkernel.newton` (``evaluate(x, s, period, jacobian)``) at that zeta0.
Nothing here knows about the rotor except :func:`rotor_curve`, its wrapper.

The curve is followed in the natural parameter zeta0:

* predictor: the secant through the last two curve points in (zeta0, s, state)
  (the first step keeps s and the state);
* corrector, at the new zeta0 fixed: the orbit is solved by the trust-region
  Newton (:func:`rotorkernel.newton.solve_fixed_point`) at the predicted s and
  at s -+ h, h = BRACKET, 2 BRACKET, ... MAX_BRACKET, until the bifurcation's
  test function (:func:`rotorkernel.bifurcations.test_value`) changes sign
  between two solved points; the sign change whose interpolated root is nearest
  the prediction is bisected (an orbit solved at every midpoint) until its
  bracket is within ``s_tolerance`` in s, then s is interpolated linearly in the
  test function, as :func:`rotorkernel.bifurcations.locate` does on a branch;
* step control: the zeta0 step grows by GROWTH after a success, up to
  ``max_step``, and halves after a failure; below ``min_step`` the curve stops.

The curve stops, with the reason as a status (never an exception), at the ends
of the zeta0 range (``zeta0-range``), where the crossing leaves the s range
(``s-range``), where the orbit cannot be solved (``orbit-lost``), where the
orbit is solved but its test function no longer changes sign near the
prediction (``crossing-lost``; a Neimark-Sacker crossing whose rotation number jumped by more
than MAX_ROTATION_STEP is another complex pair's and counts as lost), where that happens with |ds/dzeta0| above
TURN_SLOPE, i.e. the curve turns back in zeta0 (``turn``: two crossings
merged), where a Neimark-Sacker point's critical pair has become real
(``neutral-saddle``: a 1:1 or 1:2 resonance ends the curve), or after
``max_points`` points (``max-points``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bifurcations import IMAG_TOL, NEIMARK_SACKER, PERIOD_DOUBLING, critical_multiplier, test_value
from .newton import _always, least_period, solve_fixed_point
from .orbits import outside_wall
from .shooting import RotorMap, to_solver, to_state

#: The bifurcation types a curve can follow.
CURVE_TYPES = (PERIOD_DOUBLING, NEIMARK_SACKER)
#: Why a curve end stopped (module docstring).
ZETA0_RANGE, S_RANGE, ORBIT_LOST, CROSSING_LOST, TURN, NEUTRAL_SADDLE, MAX_POINTS = (
    "zeta0-range", "s-range", "orbit-lost", "crossing-lost", "turn", "neutral-saddle", "max-points")
STOPS = (ZETA0_RANGE, S_RANGE, ORBIT_LOST, CROSSING_LOST, TURN, NEUTRAL_SADDLE, MAX_POINTS)
#: First half-width of the s bracket around the prediction, and the largest it is widened to
#: (doubling): the study's neighbouring crossings of one type lie 0.015 apart at the
#: least (the two doublings near s = 0.51, docs/model.md section 11), and a secant
#: prediction over a 0.005 zeta0 step is off by much less than 0.004.
BRACKET = 4e-3
MAX_BRACKET = 0.064
#: Step growth in zeta0 after a successful step.
GROWTH = 1.5
#: A curve whose crossing is lost while |ds/dzeta0| of its last step exceeds this has turned:
#: stopped within min_step of a turn, s(zeta0) ~ sqrt(zeta0_t - zeta0) has slope
#: >= 1 / (2 sqrt(2 min_step)) ~ 35 per unit of its curvature scale at the default min_step.
TURN_SLOPE = 10.0
#: Largest change of a Neimark-Sacker point's rotation number arg(mu) / 2 pi between consecutive curve
#: points: a larger one is another complex pair's crossing (the bialternate test function changes sign
#: at every pair's), rejected like a lost crossing. The paper's curves change it by at most 0.011 per
#: step of 0.005 in zeta0 (docs/orbits.md, the chart).
MAX_ROTATION_STEP = 0.05


@dataclass(frozen=True)
class CurveSettings:
    """Numerics of one curve.

    Attributes
    ----------
    zeta0_min, zeta0_max : the curve stops at these (the end points are solved at them).
    s_min, s_max : a crossing outside [s_min, s_max] ends the curve.
    max_step, min_step : largest and smallest zeta0 step; the first step is max_step / 4.
    s_tolerance : bracket width in s a crossing is located to.
    tolerance : max-norm of f^k(x) - x an orbit must meet.
    max_points : most points per direction.
    """

    zeta0_min: float
    zeta0_max: float
    s_min: float
    s_max: float
    max_step: float = 0.005
    min_step: float = 1e-4
    s_tolerance: float = 1e-3
    tolerance: float = 1e-10
    max_points: int = 1000


@dataclass(frozen=True)
class CurvePoint:
    """A located bifurcation at one zeta0.

    s : interpolated inside ``bracket`` (width <= s_tolerance); state : the orbit there (linear
    interpolation between the bracket ends); multiplier : the critical one (Im >= 0) at the nearer end.
    """

    zeta0: float
    s: float
    state: np.ndarray
    multiplier: complex
    bracket: tuple[float, float]


@dataclass(frozen=True)
class BifurcationCurve:
    """A curve of ``type`` points of period-``period`` orbits, in increasing zeta0, and why each end stopped."""

    type: str
    period: int
    points: tuple[CurvePoint, ...]
    stop_low: str
    stop_high: str

    @property
    def zeta0(self) -> np.ndarray:
        return np.array([pt.zeta0 for pt in self.points])

    @property
    def s(self) -> np.ndarray:
        return np.array([pt.s for pt in self.points])


@dataclass(frozen=True)
class _Sample:
    s: float
    value: float
    x: np.ndarray
    mu: np.ndarray


def _solve(evaluate, kind, x_guess, s, period, settings, admissible) -> _Sample | None:
    """The orbit at s (None: not solved, or a root of lower period) and its test value."""
    sol = solve_fixed_point(evaluate, x_guess, s, period=period, tolerance=settings.tolerance, admissible=admissible)
    if not sol.converged or least_period(evaluate, sol.x, s, period) < period:
        return None
    mu = np.linalg.eigvals(sol.jacobian)
    return _Sample(float(s), test_value(kind, mu), sol.x, mu)


def _nearest_change(samples: list[_Sample], s_guess: float):
    """The consecutive pair (in s) whose test values change sign with the root nearest ``s_guess``."""
    best, dist = None, math.inf
    for a, b in zip(samples, samples[1:]):
        if a.value * b.value < 0:
            root = a.s + a.value / (a.value - b.value) * (b.s - a.s)
            if abs(root - s_guess) < dist:
                best, dist = (a, b), abs(root - s_guess)
    return best


def _bracket(evaluate, kind, s_guess, x_guess, period, settings, admissible):
    """Solved samples around ``s_guess`` widened until the test function changes sign: (pair, status)."""
    centre = _solve(evaluate, kind, x_guess, s_guess, period, settings, admissible)
    if centre is None:
        return None, ORBIT_LOST
    samples, h, lost, clipped = [centre], BRACKET, False, False
    while h <= MAX_BRACKET * (1 + 1e-12):
        for s in (s_guess - h, s_guess + h):
            clipped = clipped or not settings.s_min <= s <= settings.s_max
            s = min(max(s, settings.s_min), settings.s_max)  # the range's end is a sample in its own right
            if any(q.s == s for q in samples):
                continue
            near = min(samples, key=lambda q: abs(q.s - s))
            got = _solve(evaluate, kind, near.x, s, period, settings, admissible)
            lost = lost or got is None
            if got is not None:
                samples.append(got)
        samples.sort(key=lambda q: q.s)
        pair = _nearest_change(samples, s_guess)
        if pair is not None:
            return pair, ""
        h *= 2.0
    return None, (ORBIT_LOST if lost else S_RANGE if clipped else CROSSING_LOST)


def locate_crossing(evaluate, kind: str, s_guess: float, x_guess, zeta0: float, *, period: int,
                    settings: CurveSettings, admissible=_always) -> tuple[CurvePoint | None, str]:
    """The ``kind`` crossing nearest ``s_guess`` of the orbit through ``x_guess``: (point, "") or (None, status)."""
    if not settings.s_min <= s_guess <= settings.s_max:
        return None, S_RANGE
    pair, status = _bracket(evaluate, kind, s_guess, np.asarray(x_guess, dtype=np.float64), period, settings,
                            admissible)
    if pair is None:
        return None, status
    lo, hi = pair
    while hi.s - lo.s > settings.s_tolerance:
        mid = _solve(evaluate, kind, lo.x + 0.5 * (hi.x - lo.x), 0.5 * (lo.s + hi.s), period, settings, admissible)
        if mid is None:
            return None, ORBIT_LOST
        lo, hi = (mid, hi) if mid.value * lo.value > 0 else (lo, mid)
    w = min(max(lo.value / (lo.value - hi.value), 0.0), 1.0)
    mu = critical_multiplier(kind, (lo if w < 0.5 else hi).mu)
    if kind == NEIMARK_SACKER and abs(mu.imag) <= IMAG_TOL:
        return None, NEUTRAL_SADDLE
    s = lo.s + w * (hi.s - lo.s)
    if not settings.s_min <= s <= settings.s_max:
        return None, S_RANGE
    return CurvePoint(float(zeta0), float(s), lo.x + w * (hi.x - lo.x), mu, (lo.s, hi.s)), ""


def _predict(pts: list[CurvePoint], z: float) -> tuple[float, np.ndarray]:
    """Secant prediction of (s, state) at ``z`` through the last two points (constant from one)."""
    a = pts[-1]
    if len(pts) < 2:
        return a.s, a.state
    b = pts[-2]
    t = (z - a.zeta0) / (a.zeta0 - b.zeta0)
    return a.s + t * (a.s - b.s), a.state + t * (a.state - b.state)


def _rotation(pt: CurvePoint) -> float:
    return math.atan2(pt.multiplier.imag, pt.multiplier.real) / (2.0 * math.pi)


def _slope(pts: list[CurvePoint]) -> float:
    if len(pts) < 2:
        return 0.0
    return abs((pts[-1].s - pts[-2].s) / (pts[-1].zeta0 - pts[-2].zeta0))


def follow_curve(family, kind: str, start: CurvePoint, direction: int, *, period: int, settings: CurveSettings,
                 admissible=_always) -> tuple[list[CurvePoint], str]:
    """The curve from ``start`` towards increasing (+1) or decreasing (-1) zeta0: its points and why it stopped."""
    bound = settings.zeta0_max if direction > 0 else settings.zeta0_min
    pts, dz, failure = [start], settings.max_step / 4.0, ""
    while len(pts) < settings.max_points:
        a = pts[-1]
        if abs(a.zeta0 - bound) <= 1e-12:
            return pts, ZETA0_RANGE
        z = a.zeta0 + direction * dz
        z = bound if (z - bound) * direction >= 0 else z
        s_pred, x_pred = _predict(pts, z)
        new, status = locate_crossing(family(z), kind, s_pred, x_pred, z, period=period, settings=settings,
                                      admissible=admissible)
        if new is not None and kind == NEIMARK_SACKER and abs(_rotation(new) - _rotation(a)) > MAX_ROTATION_STEP:
            new, status = None, CROSSING_LOST
        if new is None:
            failure = status
            dz *= 0.5
            if dz < settings.min_step:
                return pts, (TURN if failure == CROSSING_LOST and _slope(pts) > TURN_SLOPE else failure)
            continue
        pts.append(new)
        if not failure:
            dz = min(dz * GROWTH, settings.max_step)
        failure = ""
    return pts, MAX_POINTS


def continue_curve(family, kind: str, zeta0: float, s: float, x_guess, *, period: int, settings: CurveSettings,
                   admissible=_always) -> BifurcationCurve:
    """Locate the ``kind`` point of the period-``period`` orbit near (``s``, ``x_guess``) at ``zeta0``; follow it.

    Followed both ways in zeta0; the points are returned in increasing zeta0.

    A start that is not located gives a curve without points whose two stops are the reason.
    """
    start, status = locate_crossing(family(float(zeta0)), kind, float(s), x_guess, float(zeta0), period=period,
                                    settings=settings, admissible=admissible)
    if start is None:
        return BifurcationCurve(kind, int(period), (), status, status)
    down, stop_low = follow_curve(family, kind, start, -1, period=period, settings=settings, admissible=admissible)
    up, stop_high = follow_curve(family, kind, start, +1, period=period, settings=settings, admissible=admissible)
    return BifurcationCurve(kind, int(period), tuple(down[::-1]) + tuple(up[1:]), stop_low, stop_high)


def rotor_curve(kind: str, zeta0: float, s: float, state, p: float, params, *, period: int, steps_per_rev: int,
                settings: CurveSettings) -> BifurcationCurve:
    """The curve through the rotor's ``kind`` point near (zeta0, s) of the period-``period`` orbit through ``state``.

    ``state`` in the model's layout; the map is :class:`rotorkernel.shooting.RotorMap` at
    ``steps_per_rev`` (the branch's level) with the bearing wall excluded; the curve's states
    are returned in the model's layout.
    """
    def family(z0: float):
        return RotorMap(float(z0), float(p), params, int(steps_per_rev)).evaluate

    curve = continue_curve(family, kind, zeta0, s, to_solver(np.asarray(state, dtype=np.float64)), period=period,
                           settings=settings, admissible=outside_wall)
    pts = tuple(CurvePoint(q.zeta0, q.s, to_state(q.state), q.multiplier, q.bracket) for q in curve.points)
    return BifurcationCurve(curve.type, curve.period, pts, curve.stop_low, curve.stop_high)


def rotor_step_error(curve: BifurcationCurve, p: float, params, *, steps_per_rev: int,
                     settings: CurveSettings) -> float:
    """The curve's step-count check: largest |s(2n) - s(n)| of its first, middle and last points.

    Each is located again with the map at twice ``steps_per_rev`` (n, the curve's level), from its
    own s and state; NaN if one is not located there (or the curve has no points).
    """
    n = len(curve.points)
    worst = math.nan if n == 0 else 0.0
    for i in sorted({0, n // 2, n - 1}) if n else ():
        q = curve.points[i]
        evaluate = RotorMap(q.zeta0, float(p), params, 2 * int(steps_per_rev)).evaluate
        fine, _ = locate_crossing(evaluate, curve.type, q.s, to_solver(q.state), q.zeta0, period=curve.period,
                                  settings=settings, admissible=outside_wall)
        if fine is None:
            return math.nan
        worst = max(worst, abs(fine.s - q.s))
    return worst


__all__ = ["BifurcationCurve", "CURVE_TYPES", "CurvePoint", "CurveSettings", "STOPS", "continue_curve",
           "follow_curve", "locate_crossing", "rotor_curve", "rotor_step_error"]
