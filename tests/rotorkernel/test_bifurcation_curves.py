"""Curves of bifurcation points continued in a second parameter, on maps with analytic curves (no rotor)."""

from __future__ import annotations

import math

import numpy as np

from rotorkernel.bifurcation_curves import (CROSSING_LOST, ORBIT_LOST, S_RANGE, TURN, ZETA0_RANGE, CurveSettings,
                                            continue_curve, locate_crossing)
from rotorkernel.bifurcations import NEIMARK_SACKER, PERIOD_DOUBLING, iterated

#: The s tolerance every crossing is located to (issue 22: |ds| <= 1e-3).
S_TOL = 1e-3


def henon(b):
    """The Henon map (x, y) -> (1 - a x^2 + y, b x) at b, with s = a: its fixed point doubles at a = 3(1 - b)^2 / 4."""
    def f(x, a):
        return np.array([1.0 - a * x[0] ** 2 + x[1], b * x[0]]), np.array([[-2.0 * a * x[0], 1.0], [b, 0.0]])
    return iterated(f)


def henon_fixed_point(a, b):
    x = (-(1.0 - b) + math.sqrt((1.0 - b) ** 2 + 4.0 * a)) / (2.0 * a)
    return np.array([x, b * x])


def henon_period_two(a, b):
    """A point of the period-2 orbit: x1 + x2 = (1 - b) / a, x1 x2 = ((1 - b)^2 - a) / a^2."""
    root = math.sqrt(4.0 * a - 3.0 * (1.0 - b) ** 2)
    x1, x2 = ((1.0 - b) + root) / (2.0 * a), ((1.0 - b) - root) / (2.0 * a)
    return np.array([x1, b * x2])


def circle_family(b):
    """The delayed logistic map (x, y) -> (r x (1 - y), x) with r = 1 + a^2 + b^2, s = a.

    Its fixed point's Jacobian has det r - 1 = a^2 + b^2 and trace 1: a Neimark-Sacker
    point (multipliers e^(+-i pi / 3)) on the unit circle a^2 + b^2 = 1, which turns in b at b = +-1.
    """
    def f(x, a):
        r = 1.0 + a * a + b * b
        return (np.array([r * x[0] * (1.0 - x[1]), x[0]]),
                np.array([[r * (1.0 - x[1]), -r * x[0]], [1.0, 0.0]]))
    return iterated(f)


def test_henon_period_doubling_curve_matches_the_analytic_one():
    """Continued in b from b = 0.3 both ways to the range's ends, every point on a = 3(1 - b)^2 / 4."""
    settings = CurveSettings(-0.3, 0.8, 0.0, 2.0, max_step=0.05)
    curve = continue_curve(henon, PERIOD_DOUBLING, 0.3, 0.37, henon_fixed_point(0.37, 0.3), period=1,
                           settings=settings)
    assert (curve.stop_low, curve.stop_high) == (ZETA0_RANGE, ZETA0_RANGE)
    b = curve.zeta0
    assert b[0] == -0.3 and b[-1] == 0.8 and np.all(np.diff(b) > 0) and np.max(np.diff(b)) <= 0.05 + 1e-12
    assert np.max(np.abs(curve.s - 0.75 * (1.0 - b) ** 2)) <= S_TOL
    for pt in curve.points:
        assert pt.bracket[1] - pt.bracket[0] <= S_TOL
        assert abs(pt.multiplier + 1.0) < 0.01
        assert np.allclose(pt.state, henon_fixed_point(pt.s, pt.zeta0), atol=5e-3)


def test_henon_period_two_doubling_curve():
    """The period-2 orbit doubles at a = (1 - b)^2 + (1 + b)^2 / 4 (tr DP^2 = 4 a^2 x1 x2 + 2b = -1 - b^2)."""
    b0 = 0.3
    a0 = (1 - b0) ** 2 + (1 + b0) ** 2 / 4
    settings = CurveSettings(0.0, 0.6, 0.0, 3.0, max_step=0.05)
    curve = continue_curve(henon, PERIOD_DOUBLING, b0, a0 + 0.002, henon_period_two(a0, b0), period=2,
                           settings=settings)
    assert (curve.stop_low, curve.stop_high) == (ZETA0_RANGE, ZETA0_RANGE)
    b = curve.zeta0
    assert np.max(np.abs(curve.s - (1 - b) ** 2 - (1 + b) ** 2 / 4)) <= S_TOL


def test_period_two_curve_never_takes_the_fixed_point():
    """Started on the fixed point with period 2 (a root of f^2 = x of lower period), nothing is located."""
    settings = CurveSettings(0.0, 0.6, 0.0, 3.0)
    point, status = locate_crossing(henon(0.3), PERIOD_DOUBLING, 0.3675, henon_fixed_point(0.3675, 0.3), 0.3,
                                    period=2, settings=settings)
    assert point is None and status == ORBIT_LOST


def test_neimark_sacker_circle_and_its_turn():
    """The circle a^2 + b^2 = 1 from (b, a) = (0, 1): to the range's lower end, and a turn near b = 1."""
    settings = CurveSettings(-0.5, 1.2, -2.0, 2.0, max_step=0.05)
    curve = continue_curve(circle_family, NEIMARK_SACKER, 0.0, 1.0, np.array([0.5, 0.5]), period=1, settings=settings)
    assert curve.stop_low == ZETA0_RANGE and curve.stop_high == TURN
    b = curve.zeta0
    assert b[0] == -0.5 and 1.0 - 1e-3 < b[-1] < 1.0
    assert np.max(np.abs(curve.s - np.sqrt(1.0 - b ** 2))) <= S_TOL
    for pt in curve.points:
        assert abs(pt.multiplier - complex(0.5, math.sqrt(3) / 2)) < 1e-3


def test_leaving_the_s_range_and_losing_the_orbit_are_stops():
    """Down in b the doubling passes a = 0.6 at b = 1 - sqrt(0.8); a map undefined above b = 0.5 loses the orbit."""
    settings = CurveSettings(-0.3, 0.8, 0.0, 0.6, max_step=0.05)

    def family(b):
        ev = henon(b)
        return (lambda x, a, period, jac: None) if b > 0.5 else ev

    curve = continue_curve(family, PERIOD_DOUBLING, 0.3, 0.37, henon_fixed_point(0.37, 0.3), period=1,
                           settings=settings)
    assert curve.stop_low == S_RANGE and curve.stop_high == ORBIT_LOST
    # s is located to S_TOL, i.e. b to S_TOL / |da/db| = S_TOL / 1.34 there
    assert abs(curve.zeta0[0] - (1 - math.sqrt(0.8))) < S_TOL / 1.34 + 2 * settings.min_step
    assert 0.5 - 2 * settings.min_step < curve.zeta0[-1] <= 0.5


def test_no_crossing_near_the_guess_is_reported():
    """Far from the doubling (a = 0.1 at b = 0.3, doubling at 0.3675) no sign change within the widest bracket."""
    settings = CurveSettings(-0.3, 0.8, 0.0, 2.0)
    point, status = locate_crossing(henon(0.3), PERIOD_DOUBLING, 0.1, henon_fixed_point(0.1, 0.3), 0.3, period=1,
                                    settings=settings)
    assert point is None and status == CROSSING_LOST


def two_pairs_family(b):
    """The circle family beside a second complex pair rho R(0.6 pi), rho = 1 + a - 0.05 (rotation number 0.3).

    The second pair crosses the unit circle on the line a = 0.05, near where the circle turns
    (a -> 0 as b -> 1): the bialternate test function changes sign there too.
    """
    c, s_ = math.cos(0.6 * math.pi), math.sin(0.6 * math.pi)

    def f(x, a):
        r, rot = 1.0 + a * a + b * b, (1.0 + a - 0.05) * np.array([[c, -s_], [s_, c]])
        jac = np.zeros((4, 4))
        jac[:2, :2] = [[r * (1.0 - x[1]), -r * x[0]], [1.0, 0.0]]
        jac[2:, 2:] = rot
        return np.array([r * x[0] * (1.0 - x[1]), x[0], *(rot @ x[2:])]), jac
    return iterated(f)


def test_a_neimark_sacker_curve_does_not_jump_to_another_pair():
    """Near the turn the nearest sign change is the other pair's (rotation 0.3, not 1/6): rejected, the curve
    stops as a turn, every point on the circle with rotation number 1/6."""
    settings = CurveSettings(-0.5, 1.2, -2.0, 2.0, max_step=0.05)
    curve = continue_curve(two_pairs_family, NEIMARK_SACKER, 0.0, 1.0, np.array([0.5, 0.5, 0.0, 0.0]), period=1,
                           settings=settings)
    assert curve.stop_high == TURN and 0.99 < curve.zeta0[-1] < 1.0
    assert np.max(np.abs(curve.s - np.sqrt(1.0 - curve.zeta0 ** 2))) <= S_TOL
    assert all(abs(math.atan2(q.multiplier.imag, q.multiplier.real) / (2 * math.pi) - 1 / 6) < 1e-3
               for q in curve.points)
