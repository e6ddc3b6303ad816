"""Per-point step refinement: false divergences refined, real ones kept, chains and segments."""

from __future__ import annotations

import numpy as np
import pytest

from rotorkernel import (CONTINUED, DIVERGED, MAX_STEPS_PER_REV, OK, RESTARTED, TOLERANCE, ModelParams,
                         Status, static_state, sweep)
from rotorkernel.model import N_COEF, coefficients, model_array, power_mode
from rotorkernel.refine import step_error, step_levels
from rotorkernel.revolution import forcing_ladder

PARAMS = ModelParams()
OFF_WALL = np.array([0.0, 0.0, -0.42, 0.0, 0.3, 0.0, -1.4, 0.0, 0.5, 0.8])
#: Start state of zeta0 = 0.01, p = 0.5, s = 3.45 reached by the published study's continuation
#: from the static state at 600 steps per revolution (s = 0.05 .. 3.40, 1000 + 100 revolutions each).
#: A near-wall transient from it diverges at 600 steps and not at 1200.
START_345 = np.array([-0.5922662057344985, -0.1874816846785089, 0.21389305876937306, 0.020980467635246733,
                      -2.0628697631905495, -0.13597601220260475, 0.08016352790406153, -0.8636825204628734,
                      0.08680366812973796, 140409.57557076841])
PAPER = dict(steps_per_rev=600, transient_revs=1000, record_revs=100)
#: A cheap step-size failure: at s = 0.2 RK4 with 16 steps per revolution is beyond its stability
#: limit and blows up; 32 steps are stable.
CHEAP = dict(steps_per_rev=16, transient_revs=10, record_revs=5, max_steps_per_rev=128)
#: A huge unbalance throws the journal through the wall at s = 1 at any step count.
HUGE = ModelParams(b=1e5)


def _same(a, b, i, j):
    np.testing.assert_array_equal(a.section[i], b.section[j])
    np.testing.assert_array_equal(a.final_state[i], b.final_state[j])
    np.testing.assert_array_equal(a.start_state[i], b.start_state[j])
    assert a.lyapunov[i].tobytes() == b.lyapunov[j].tobytes()
    assert a.status[i] == b.status[j] and a.steps_per_rev[i] == b.steps_per_rev[j]
    assert a.error_estimate[i].tobytes() == b.error_estimate[j].tobytes()


def test_false_divergence_at_600_is_refined_and_the_chain_continues():
    fixed = sweep(START_345, [3.45], 0.01, 0.5, PARAMS, **PAPER)
    assert fixed.status[0] == DIVERGED and fixed.steps_per_rev[0] == 600  # the failure being fixed
    res = sweep(START_345, [3.45, 3.5], 0.01, 0.5, PARAMS, **PAPER, max_steps_per_rev=MAX_STEPS_PER_REV,
                after_divergence="continue")
    assert list(res.status) == [OK, OK] and res.status_code == OK
    assert res.steps_per_rev[0] == 1200 and res.refined[0] and res.converged[0]
    assert 0 < res.error_estimate[0] <= TOLERANCE
    assert 0.75 < res.section[0, -1, 8] < 0.85  # eps on the periodic orbit found at 1200 .. 4800 steps
    np.testing.assert_array_equal(res.start_state[1], res.final_state[0])  # the chain continues from it
    assert np.all(np.isfinite(res.section[1])) and res.converged[1]
    # the refined point is exactly the fixed-step computation at its step count
    at_1200 = sweep(START_345, [3.45], 0.01, 0.5, PARAMS, **dict(PAPER, steps_per_rev=1200))
    _same(res, at_1200, 0, 0)


def test_refinement_is_bitwise_independent_of_segmentation():
    s = [0.2, 0.25, 1.0, 0.3, 0.35]
    kw = dict(CHEAP, after_divergence="continue")
    # b = 1000: refined, unconverged (s = 0.2 at 128 steps), diverged (s = 1) and continued points
    heavy = ModelParams(b=1000.0)
    for params in (PARAMS, heavy):
        full = sweep(OFF_WALL, s, 0.05, 3.0, params, **kw)
        assert np.all(full.refined)
        for cut in ([1, 4], [2], [3], [1, 2, 3, 4]):
            u, flag = OFF_WALL, False
            for seg in np.split(np.arange(len(s)), cut):
                part = sweep(u, [s[i] for i in seg], 0.05, 3.0, params, restarted=flag, **kw)
                for k, i in enumerate(seg):
                    _same(full, part, i, k)
                # the chain rule after a segment: the last good state after a divergence, flagged
                flag = bool(part.status[-1] == DIVERGED)
                u = part.start_state[-1] if flag else part.final_state[-1]
    assert list(full.status) == [OK, OK, DIVERGED, CONTINUED, OK], full.status
    assert not full.converged[0] and full.error_estimate[0] > TOLERANCE


def test_real_divergence_stays_diverged_and_the_next_point_continues_from_the_last_good_state():
    kw = dict(steps_per_rev=200, transient_revs=5, record_revs=3, max_steps_per_rev=800)
    res = sweep(static_state(), [0.05, 1.0, 1.0, 0.05], 0.05, 3.0, HUGE, after_divergence="continue", **kw)
    assert list(res.status) == [OK, DIVERGED, DIVERGED, CONTINUED] and res.status_code == DIVERGED
    assert list(res.steps_per_rev[1:3]) == [800, 800] and np.all(res.refined[1:3])
    assert np.all(np.isnan(res.section[1:3])) and np.all(np.isnan(res.final_state[1:3]))
    assert np.all(np.isnan(res.error_estimate[1:3])) and not np.any(res.converged[1:3])
    # every point after the real divergences starts from the last good state: the end of s = 0.05
    for i in (1, 2, 3):
        np.testing.assert_array_equal(res.start_state[i], res.final_state[0])
    fresh = sweep(res.final_state[0], [0.05], 0.05, 3.0, HUGE, **kw)
    np.testing.assert_array_equal(fresh.section[0], res.section[3])
    # after_divergence="initial" keeps the old rule: restart from restart_state, RESTARTED
    old = sweep(static_state(), [0.05, 1.0, 0.05], 0.05, 3.0, HUGE, after_divergence="initial",
                restart_state=OFF_WALL, **kw)
    assert list(old.status) == [OK, DIVERGED, RESTARTED]
    np.testing.assert_array_equal(old.start_state[2], OFF_WALL)
    # the flag of a segment whose predecessor diverged follows the rule too
    first = sweep(res.final_state[0], [0.05], 0.05, 3.0, HUGE, restarted=True, after_divergence="continue", **kw)
    assert first.status[0] == CONTINUED


def test_unconverged_point_keeps_the_last_attempt():
    # a tolerance no step count reaches: every level is tried, the last one is kept and flagged
    res = sweep(OFF_WALL, [2.35], 0.05, 3.0, PARAMS, steps_per_rev=50, transient_revs=3, record_revs=2,
                max_steps_per_rev=200, tolerance=1e-300)
    assert res.status[0] == OK and res.steps_per_rev[0] == 200 and res.refined[0]
    assert not res.converged[0] and res.error_estimate[0] > 1e-300
    last = sweep(OFF_WALL, [2.35], 0.05, 3.0, PARAMS, steps_per_rev=200, transient_revs=3, record_revs=2)
    np.testing.assert_array_equal(res.section, last.section)
    assert res.error_estimate[0] == last.error_estimate[0]


@pytest.mark.parametrize("s,p", [(1.2, 3.0), (2.35, 1.0), (4.4, 3.0)])
def test_error_estimate_shrinks_16_fold_when_n_doubles(s, p):
    u = sweep(OFF_WALL, [s], 0.05, p, PARAMS, steps_per_rev=400, transient_revs=20, record_revs=1,
              lyapunov=False).final_state[0]
    c = np.empty(N_COEF)
    coefficients(model_array(PARAMS), s, 0.05, p, c)
    fc, fs, off = forcing_ladder(PARAMS.b, 100, 4)
    tab = [(fc[off[k]:off[k + 1]], fs[off[k]:off[k + 1]]) for k in range(4)]
    uu = tuple(u)
    errs = [step_error(uu, 100 << k, *tab[k], *tab[k + 1], c, p, power_mode(p)) for k in range(3)]
    assert errs[2] > 1e-11, errs  # well above round-off
    for a, b in zip(errs, errs[1:]):
        assert 12.0 <= a / b <= 20.0, errs
    # the sweep reports the same estimate for its final state
    one = sweep(u, [s], 0.05, p, PARAMS, steps_per_rev=100, transient_revs=0, record_revs=1, lyapunov=False)
    e = step_error(tuple(one.final_state[0]), 100, *tab[0], *tab[1], c, p, power_mode(p))
    assert one.error_estimate[0] == e


def test_levels_and_defaults():
    assert step_levels(600, 600) == 1 and step_levels(600, 1199) == 1 and step_levels(600, 1200) == 2
    assert step_levels(600, MAX_STEPS_PER_REV) == 8 and 600 << 7 == MAX_STEPS_PER_REV
    assert TOLERANCE == 1e-4
    # the default sweep is the fixed step: nothing refined even when a point fails the tolerance
    res = sweep(OFF_WALL, [0.2], 0.05, 3.0, PARAMS, steps_per_rev=32, transient_revs=3, record_revs=2)
    assert res.steps_per_rev[0] == 32 and not res.refined[0]


@pytest.mark.parametrize("kw,field", [
    (dict(max_steps_per_rev=100), "max_steps_per_rev = 100"),
    (dict(max_steps_per_rev=300.5), "max_steps_per_rev"),
    (dict(tolerance=0.0), "tolerance = 0.0"),
    (dict(tolerance=float("nan")), "tolerance"),
    (dict(after_divergence="restart"), "after_divergence = 'restart'"),
])
def test_bad_refinement_settings_raise_value_error_naming_field(kw, field):
    with pytest.raises(ValueError) as info:
        sweep(OFF_WALL, [1.0], 0.05, 3.0, steps_per_rev=200, transient_revs=1, record_revs=1, **kw)
    assert field in str(info.value)


def test_status_enum_has_one_spelling_per_code():
    assert [int(x) for x in Status] == [-1, 0, 1, 2, 3]
    from rotorkernel import STATUS_NAMES
    assert STATUS_NAMES[np.int8(-1)] == "not-run" and STATUS_NAMES[3] == "continued"
    assert len(set(STATUS_NAMES.values())) == len(Status)
