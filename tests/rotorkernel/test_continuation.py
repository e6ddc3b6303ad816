"""Continuation and bifurcation detection on maps with known answers (no rotor involved)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from rotorkernel.bifurcations import FOLD, NEIMARK_SACKER, PERIOD_DOUBLING, iterated
from rotorkernel.continuation import ContinuationSettings, _step, continue_branch
from rotorkernel.switching import switch_period_doubling
from rotorkernel.newton import solve_fixed_point

#: The bracket every bifurcation is located to (issue 22: |ds| <= 1e-3).
S_TOL = 1e-3


def logistic(x, r):
    """x -> r x (1 - x): fixed point 1 - 1/r, multiplier 2 - r (period doubling at r = 3)."""
    return r * x * (1.0 - x), np.array([[r * (1.0 - 2.0 * x[0])]])


def fold_map(x, s):
    """x -> x + s - x^2: fixed points +-sqrt(s), multiplier 1 -+ 2 sqrt(s): a fold at s = 0."""
    return x + s - x * x, np.array([[1.0 - 2.0 * x[0]]])


def delayed_logistic(x, r):
    """(x, y) -> (r x (1 - y), x): Neimark-Sacker of the fixed point at r = 2, multipliers e^(+-i pi/3)."""
    fx = np.array([r * x[0] * (1.0 - x[1]), x[0]])
    return fx, np.array([[r * (1.0 - x[1]), -r * x[0]], [1.0, 0.0]])


def test_logistic_period_doubling_and_switch_to_period_two():
    """PD at r = 3 on the period-1 branch; the switched period-2 branch doubles again at 1 + sqrt(6)."""
    f = iterated(logistic)
    settings = ContinuationSettings(s_min=2.5, s_max=3.6, ds=0.05, s_tolerance=S_TOL)
    branch = continue_branch(f, np.array([0.55]), 2.5, +1, settings=settings)
    assert branch.stop == "s-bound"
    assert [b.type for b in branch.bifurcations] == [PERIOD_DOUBLING]
    pd = branch.bifurcations[0]
    assert abs(pd.s - 3.0) <= S_TOL and pd.bracket[1] - pd.bracket[0] <= S_TOL
    assert abs(pd.multiplier + 1.0) < 5 * S_TOL
    for pt in branch.points:
        assert abs(pt.state[0] - (1.0 - 1.0 / pt.s)) < 1e-9
        assert abs(pt.multipliers[0] - (2.0 - pt.s)) < 1e-9
    assert branch.stable_intervals() == [(2.5, pytest.approx(3.0, abs=S_TOL))]
    two = switch_period_doubling(f, pd, settings=settings)
    assert two is not None and two.period == 2 and all(pt.s > 3.0 for pt in two.points)
    for pt in two.points:  # analytic period-2 orbit: roots of r^2 x^2 - r(r+1) x + r + 1 = 0
        r = pt.s
        assert abs(r * r * pt.state[0] ** 2 - r * (r + 1) * pt.state[0] + r + 1) < 1e-8
        assert abs(pt.multipliers[0] - (4.0 + 2.0 * r - r * r)) < 1e-7
    assert [b.type for b in two.bifurcations] == [PERIOD_DOUBLING]
    assert abs(two.bifurcations[0].s - (1.0 + math.sqrt(6.0))) <= S_TOL


def test_s_step_max_bounds_the_advance_in_s_but_not_the_branch():
    """With a large ds_max the logistic branch runs in long steps; s_step_max 0.02 bounds every step's
    predicted advance in s (the corrector then moves normal to the tangent, by second order in the
    step: 2e-4 of it here), and the doubling is found where it is."""
    f = iterated(logistic)
    free = continue_branch(f, np.array([0.55]), 2.5, +1,
                           settings=ContinuationSettings(s_min=2.5, s_max=3.6, ds=0.05, ds_max=0.5))
    bounded = continue_branch(f, np.array([0.55]), 2.5, +1,
                              settings=ContinuationSettings(s_min=2.5, s_max=3.6, ds=0.05, ds_max=0.5, s_step_max=0.02))
    gaps = lambda b: np.diff([pt.s for pt in b.points])
    assert gaps(free).max() > 0.1  # the bound is what holds the steps below
    assert gaps(bounded).max() <= 0.02 * 1.01 and gaps(bounded).min() > 0
    assert len(bounded.points) >= 1.1 / 0.02
    for b in (free, bounded):
        assert [x.type for x in b.bifurcations] == [PERIOD_DOUBLING] and abs(b.bifurcations[0].s - 3.0) <= S_TOL
        assert b.stop == "s-bound"


def test_s_step_max_leaves_a_step_that_advances_s_less_untouched():
    """_step returns ds unchanged where ds |t_s| <= s_step_max, so branches whose steps never reach
    the bound (ds_max <= s_step_max: the rotor at p < 1) keep their bits."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        t = rng.normal(size=11)
        t /= np.linalg.norm(t)
        ds = float(rng.uniform(1e-5, 0.1))
        assert _step(ds, t, 0.1) == ds and _step(ds, t, None) == ds
    t = np.zeros(11)
    t[-1] = 1.0
    assert _step(0.3, t, 0.1) == 0.1 and _step(0.3, -t, 0.1) == 0.1


def test_fold_passed_by_pseudo_arclength():
    """The branch x = sqrt(s) is followed down through the fold at s = 0 onto x = -sqrt(s)."""
    f = iterated(fold_map)
    settings = ContinuationSettings(s_min=-0.5, s_max=0.5, ds=0.02, s_tolerance=S_TOL)
    branch = continue_branch(f, np.array([0.7]), 0.49, -1, settings=settings)
    assert [b.type for b in branch.bifurcations] == [FOLD]
    fold = branch.bifurcations[0]
    assert abs(fold.s) <= S_TOL and abs(fold.multiplier - 1.0) < 0.1
    xs = np.array([pt.state[0] for pt in branch.points])
    assert xs[0] > 0.69 and xs[-1] < -0.69 and branch.points[-1].s == pytest.approx(0.5)
    assert all(abs(pt.state[0] ** 2 - pt.s) < 1e-9 for pt in branch.points)
    assert all(pt.stable == (0.0 < pt.state[0] < 1.0) for pt in branch.points)


def test_delayed_logistic_neimark_sacker():
    """NS at r = 2 with rotation number 1/6 (multipliers e^(+-i pi/3))."""
    f = iterated(delayed_logistic)
    settings = ContinuationSettings(s_min=1.5, s_max=2.3, ds=0.05, s_tolerance=S_TOL)
    branch = continue_branch(f, np.array([0.3, 0.3]), 1.5, +1, settings=settings)
    assert [b.type for b in branch.bifurcations] == [NEIMARK_SACKER]
    ns = branch.bifurcations[0]
    assert abs(ns.s - 2.0) <= S_TOL
    assert ns.rotation_number == pytest.approx(1.0 / 6.0, abs=1e-3)
    assert abs(abs(ns.multiplier) - 1.0) < 5e-3


def _oscillator(omega, zeta):
    """Monodromy exp(2 pi A) of x'' + 2 zeta omega x' + omega^2 x = cos t (the map is affine about the orbit)."""
    a = np.array([[0.0, 1.0], [-omega * omega, -2.0 * zeta * omega]])
    return expm(2.0 * math.pi * a)


def test_forced_linear_oscillator_branch_matches_analytic_monodromy():
    """Continuation of the forced oscillator's periodic orbit in omega: state and multipliers analytic."""
    zeta = 0.05

    def step(x, omega):
        phi = _oscillator(omega, zeta)
        xp = _periodic(omega, zeta)
        return xp + phi @ (x - xp), phi

    f = iterated(step)
    settings = ContinuationSettings(s_min=0.5, s_max=1.5, ds=0.05)
    branch = continue_branch(f, np.zeros(2), 0.5, +1, settings=settings)
    assert branch.stop == "s-bound" and branch.bifurcations == ()
    for pt in branch.points:
        w = pt.s
        np.testing.assert_allclose(pt.state, _periodic(w, zeta), atol=1e-9)
        lam = -zeta * w + 1j * w * math.sqrt(1.0 - zeta * zeta)
        expected = np.exp(2.0 * math.pi * np.array([lam, lam.conjugate()]))
        assert np.allclose(sorted(pt.multipliers, key=lambda m: m.imag), sorted(expected, key=lambda m: m.imag),
                           atol=1e-9)
        assert pt.stable


def _periodic(omega, zeta):
    """(x, x') at t = 0 of the steady response x = A cos t + B sin t."""
    den = (omega * omega - 1.0) ** 2 + (2.0 * zeta * omega) ** 2
    return np.array([(omega * omega - 1.0) / den, 2.0 * zeta * omega / den])


def test_newton_trust_region_respects_the_excluded_region():
    """A root inside the excluded region is never reached; the solve reports failure instead."""
    f = iterated(fold_map)
    res = solve_fixed_point(f, np.array([0.9]), 0.25, admissible=lambda x: x[0] > 0.6)
    assert not res.converged and res.x[0] > 0.6
    res = solve_fixed_point(f, np.array([0.9]), 0.25)
    assert res.converged and res.x[0] == pytest.approx(0.5, abs=1e-10)


def test_noisy_crossings_merge_to_net_crossings():
    """Detections of one type on neighbouring steps within the s tolerance count by their parity."""
    from rotorkernel.branch_data import Bifurcation
    from rotorkernel.continuation import merge_clusters

    def bif(kind, s, index):
        return Bifurcation(s, kind, 1, 1.0 + 0j, math.nan, (s, s), True, np.zeros(1), index)

    noisy_fold = [bif(FOLD, 0.5000, 3), bif(FOLD, 0.5004, 4), bif(FOLD, 0.5007, 5)]
    touch = [bif(FOLD, 0.7000, 9), bif(FOLD, 0.7002, 10)]
    pd = [bif(PERIOD_DOUBLING, 0.7003, 10)]
    far = [bif(FOLD, 0.9, 20), bif(FOLD, 0.95, 21)]
    merged = merge_clusters(noisy_fold + touch + pd + far, S_TOL)
    assert [(b.type, b.s) for b in merged] == [(FOLD, 0.5004), (PERIOD_DOUBLING, 0.7003), (FOLD, 0.9), (FOLD, 0.95)]


def _counting(f):
    """``f`` with a count of its evaluations with and without the Jacobian."""
    calls = {True: 0, False: 0}

    def evaluate(x, s, period, jacobian):
        calls[bool(jacobian)] += 1
        return f(x, s, period, jacobian)

    return evaluate, calls


def test_chord_solve_from_a_nearby_jacobian_finds_the_newton_root_with_one_jacobian():
    """The delayed logistic map at r = 1.8, chord matrix its Jacobian at r = 1.81 and a point 1e-3 off:
    the root Newton finds (to the tolerance), the Jacobian there, evaluated once; a useless chord
    matrix falls back to exactly the trust-region Newton's result."""
    from rotorkernel.newton import solve_with_chord

    f = iterated(delayed_logistic)
    root = np.array([1.0 - 1.0 / 1.8] * 2)
    near = f(root + 1e-3, 1.81, 1, True)[1]
    evaluate, calls = _counting(f)
    res = solve_with_chord(evaluate, root + 1e-3, 1.8, near)
    assert res.converged and res.iterations == 1 and calls[True] == 1
    assert np.max(np.abs(res.x - root)) <= 1e-10
    np.testing.assert_array_equal(res.jacobian, f(res.x, 1.8, 1, True)[1])
    newton = solve_fixed_point(f, root + 0.05, 1.8)
    fallback = solve_with_chord(f, root + 0.05, 1.8, -10.0 * np.eye(2))
    assert fallback.converged and newton.iterations > 1  # the chord's root would count 1
    np.testing.assert_array_equal(fallback.x, newton.x)
    assert fallback.iterations == newton.iterations


def _far(x, s, period, jacobian):
    """x -> x/2 + 1/2: its root 1 lies ten trust radii from 0, reached by clipped steps the model predicts well."""
    return 0.5 * x + 0.5, (np.array([[0.5]]) if jacobian else None)


def test_a_solve_that_creeps_gives_up_after_its_slow_iterations_and_a_root_is_unchanged():
    """Past a fold (x -> x + s - x^2 at s = -1e-3) there is no root, only the fold's ghost: the
    residual creeps down to |s| while the trust radius shrinks. With ``slow_limit`` the solve stops
    ("slow") once that many iterations in a row left the residual above SLOW_FACTOR of the one
    before without growing the radius; without it, it runs on until the radius vanishes. A root ten
    radii away (steps clipped, the radius growing) and a regular root near the start are found bit
    for bit as without the limit; a limit below 1 is refused."""
    from rotorkernel.newton import SLOW_FACTOR

    f = iterated(fold_map)
    plain = solve_fixed_point(f, np.array([0.05]), -1e-3)
    slow = solve_fixed_point(f, np.array([0.05]), -1e-3, slow_limit=2)
    assert not plain.converged and plain.reason == "stalled"
    assert slow.reason == "slow" and not slow.converged and slow.iterations < plain.iterations
    assert slow.residual > SLOW_FACTOR * 1e-3 and slow.residual == pytest.approx(1e-3, rel=0.01)
    for evaluate, x0, s in ((_far, [0.0], 0.0), (f, [0.9], 0.25)):
        a, b = (solve_fixed_point(evaluate, np.array(x0), s, slow_limit=k) for k in (None, 2))
        assert a.converged and b.converged and a.iterations == b.iterations
        np.testing.assert_array_equal(a.x, b.x)
    with pytest.raises(ValueError, match="slow_limit = 0"):
        solve_fixed_point(f, np.array([0.9]), 0.25, slow_limit=0)
