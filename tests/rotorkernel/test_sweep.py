"""Continuation, divergence handling, specialised power laws and input validation of sweep."""

from __future__ import annotations

import numpy as np
import pytest

from rotorkernel import DIVERGED, OK, RESTARTED, ModelParams, static_state, sweep, trajectory

PARAMS = ModelParams()
OFF_WALL = np.array([0.0, 0.0, -0.42, 0.0, 0.3, 0.0, -1.4, 0.0, 0.5, 0.8])
SHORT = dict(steps_per_rev=200, transient_revs=10, record_revs=5)
#: A huge unbalance throws the journal through the wall at s = 1 within 5 revolutions,
#: while s = 0.05 (very stiff shaft) survives it.
HUGE = ModelParams(b=1e5)


def _assert_same(a, b):
    np.testing.assert_array_equal(a.section, b.section)
    np.testing.assert_array_equal(a.final_state, b.final_state)
    np.testing.assert_array_equal(a.start_state, b.start_state)
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.lyapunov, b.lyapunov)


def test_continuation_is_segmentable_bitwise():
    s = [1.2, 2.35, 4.4]
    full = sweep(OFF_WALL, s, 0.05, 3.0, PARAMS, **SHORT)
    assert list(full.status) == [OK, OK, OK]
    parts = []
    u = OFF_WALL
    for si in s:
        r = sweep(u, [si], 0.05, 3.0, PARAMS, **SHORT)
        parts.append(r)
        u = r.final_state[0]
    for i, r in enumerate(parts):
        np.testing.assert_array_equal(full.section[i], r.section[0])
        np.testing.assert_array_equal(full.final_state[i], r.final_state[0])
        np.testing.assert_array_equal(full.start_state[i], r.start_state[0])
        np.testing.assert_array_equal(full.status[i], r.status[0])
        np.testing.assert_array_equal(full.lyapunov[i], r.lyapunov[0])
    # each point starts where the previous ended
    np.testing.assert_array_equal(full.start_state[1:], full.final_state[:-1])
    np.testing.assert_array_equal(full.start_state[0], OFF_WALL)
    # and the result is deterministic
    _assert_same(full, sweep(OFF_WALL, s, 0.05, 3.0, PARAMS, **SHORT))
    assert full.steps == 3 * (10 + 5) * 200
    assert full.section.shape == (3, 5, 10) and full.status.dtype == np.int8


def test_divergence_is_reported_and_restarted():
    u0 = static_state()
    res = sweep(u0, [1.0, 0.05, 0.05], 0.05, 3.0, HUGE, transient_revs=5, record_revs=3)
    assert list(res.status) == [DIVERGED, RESTARTED, OK]
    assert np.all(np.isnan(res.section[0])) and np.all(np.isnan(res.final_state[0]))
    assert np.isnan(res.lyapunov[0])
    np.testing.assert_array_equal(res.start_state[0], u0)
    np.testing.assert_array_equal(res.start_state[1], u0)  # restarted from u0
    np.testing.assert_array_equal(res.start_state[2], res.final_state[1])  # continuation resumes
    for i in (1, 2):
        assert np.all(np.isfinite(res.section[i])) and np.all(np.isfinite(res.final_state[i]))
        assert np.all((res.section[i][:, 8] > 0) & (res.section[i][:, 8] < 1))
    # the restarted point is the same computation as a fresh sweep from u0
    fresh = sweep(u0, [0.05], 0.05, 3.0, HUGE, transient_revs=5, record_revs=3)
    np.testing.assert_array_equal(fresh.section[0], res.section[1])
    assert fresh.status[0] == OK
    # trajectory: NaN rows from the divergence on, no exception
    run = trajectory(u0, 1.0, 0.05, 3.0, HUGE, revs=5)
    assert run.status == DIVERGED and run.steps_per_rev == 600
    tr = run.states
    bad = ~np.isfinite(tr).all(axis=1)
    assert bad.any() and not bad[0]
    first = np.argmax(bad)
    assert np.all(bad[first:])
    assert np.all((tr[:first, 8] > 0) & (tr[:first, 8] < 1))


def test_divergence_restarts_from_restart_state():
    u0 = static_state()
    rs = OFF_WALL
    res = sweep(u0, [1.0, 0.05], 0.05, 3.0, HUGE, transient_revs=5, record_revs=2,
                restart_state=rs, lyapunov=False)
    assert list(res.status) == [DIVERGED, RESTARTED]
    np.testing.assert_array_equal(res.start_state[0], u0)
    np.testing.assert_array_equal(res.start_state[1], rs)
    # two consecutive divergences: each restarts, every valid point after one is RESTARTED
    res = sweep(u0, [1.0, 1.0, 0.05, 0.05], 0.05, 3.0, HUGE, transient_revs=5, record_revs=2,
                lyapunov=False)
    assert list(res.status) == [DIVERGED, DIVERGED, RESTARTED, OK]
    np.testing.assert_array_equal(res.start_state[1], u0)
    np.testing.assert_array_equal(res.start_state[2], u0)


def test_restarted_flag_marks_first_point():
    a = sweep(OFF_WALL, [1.2, 2.35], 0.05, 3.0, PARAMS, restarted=True, **SHORT)
    b = sweep(OFF_WALL, [1.2, 2.35], 0.05, 3.0, PARAMS, **SHORT)
    assert list(a.status) == [RESTARTED, OK]
    assert list(b.status) == [OK, OK]
    np.testing.assert_array_equal(a.section, b.section)
    # a first point that diverges stays DIVERGED, and the next one is RESTARTED
    c = sweep(static_state(), [1.0, 0.05], 0.05, 3.0, HUGE, transient_revs=5, record_revs=2,
              restarted=True, lyapunov=False)
    assert list(c.status) == [DIVERGED, RESTARTED]


@pytest.mark.parametrize("p", [0.5, 1.0, 2.0, 3.0])
def test_specialised_power_laws_match_general(p):
    kw = dict(steps_per_rev=600, transient_revs=2, record_revs=3)
    spec = sweep(OFF_WALL, [1.2, 4.4], 0.05, p, PARAMS, specialise=True, **kw)
    gen = sweep(OFF_WALL, [1.2, 4.4], 0.05, p, PARAMS, specialise=False, **kw)
    assert list(spec.status) == [OK, OK] and list(gen.status) == [OK, OK]
    scale = np.maximum(np.abs(gen.section), 1.0)
    assert np.max(np.abs(spec.section - gen.section) / scale) < 1e-12
    np.testing.assert_allclose(spec.final_state, gen.final_state, rtol=1e-12, atol=1e-12)
    # trajectory too, and a non-special p is unaffected by the flag (same code path: bitwise)
    ts = trajectory(OFF_WALL, 2.35, 0.05, p, PARAMS, revs=3, specialise=True)
    tg = trajectory(OFF_WALL, 2.35, 0.05, p, PARAMS, revs=3, specialise=False)
    assert ts.status == OK and tg.status == OK
    ts, tg = ts.states, tg.states
    np.testing.assert_allclose(ts, tg, rtol=1e-12, atol=1e-12)
    p_gen = p + 0.1
    np.testing.assert_array_equal(
        trajectory(OFF_WALL, 2.35, 0.05, p_gen, PARAMS, revs=1, specialise=True).states,
        trajectory(OFF_WALL, 2.35, 0.05, p_gen, PARAMS, revs=1, specialise=False).states)


def _bad_u0(**changes):
    u = OFF_WALL.copy()
    for k, v in changes.items():
        u[int(k[1:])] = v
    return u


@pytest.mark.parametrize("call,field", [
    (lambda: sweep(OFF_WALL, [0.5, 0.0], 0.05, 3.0, **SHORT), "s_values"),
    (lambda: sweep(OFF_WALL, [-1.0], 0.05, 3.0, **SHORT), "s_values"),
    (lambda: sweep(OFF_WALL, [], 0.05, 3.0, **SHORT), "s_values"),
    (lambda: trajectory(OFF_WALL, 0.0, 0.05, 3.0, revs=1), "s = "),
    (lambda: sweep(OFF_WALL, [1.0], 0.05, 0.0, **SHORT), "p = "),
    (lambda: sweep(OFF_WALL, [1.0], 0.05, -1.0, **SHORT), "p = "),
    (lambda: trajectory(OFF_WALL, 1.0, 0.05, 0.0, revs=1), "p = "),
    (lambda: sweep(_bad_u0(i8=1.0), [1.0], 0.05, 3.0, **SHORT), "eps"),
    (lambda: sweep(_bad_u0(i8=0.0), [1.0], 0.05, 3.0, **SHORT), "eps"),
    (lambda: sweep(_bad_u0(i8=-0.3), [1.0], 0.05, 3.0, **SHORT), "eps"),
    (lambda: trajectory(_bad_u0(i8=1.5), 1.0, 0.05, 3.0, revs=1), "eps"),
    (lambda: sweep(OFF_WALL[:9], [1.0], 0.05, 3.0, **SHORT), "u0 has shape"),
    (lambda: sweep(np.zeros(11) + 0.5, [1.0], 0.05, 3.0, **SHORT), "u0 has shape"),
    (lambda: trajectory(OFF_WALL[:9], 1.0, 0.05, 3.0, revs=1), "u0 has shape"),
    (lambda: sweep(OFF_WALL, [1.0], 0.05, 3.0, restart_state=_bad_u0(i8=1.0), **SHORT),
     "restart_state"),
    (lambda: sweep(OFF_WALL, [1.0], -0.1, 3.0, **SHORT), "zeta0 = "),
])
def test_bad_inputs_raise_value_error_naming_field(call, field):
    with pytest.raises(ValueError) as info:
        call()
    msg = str(info.value)
    assert field in msg, msg
    if field == "eps":
        assert "u0" in msg
