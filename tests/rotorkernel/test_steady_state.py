"""Steady state without unbalance (b = 0) at low speed: the short-bearing equilibrium."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorkernel import OK, ModelParams, bearing_force, journal_position, static_state, sweep

PARAMS = ModelParams(b=0.0)
EPS_EXPECTED = {0.2: 0.435707, 0.4: 0.287868}
#: Off the bearing wall: settles to 1e-12 within ~40 revolutions at s = 0.2 and 0.4
#: (measured 30 / 39 revolutions for p = 3). From the static state (eps = 0.99) the
#: journal needs ~500-750 (s = 0.2) and ~2000 (s = 0.4) revolutions to leave the wall,
#: since eps' carries the factor (1 - eps^2)^(5/2).
OFF_WALL = np.array([0.0, 0.0, -0.42, 0.0, 0.3, 0.0, -1.4, 0.0, 0.6, 0.8])
TRANSIENT = 60


def _load_balance(s, eps, p=PARAMS):
    q = 1.0 - eps * eps
    return (s / p.alpha) * eps * math.sqrt(16 * eps * eps + math.pi**2 * q) / (4 * q * q)


def _check_equilibrium(u, s, tol=1e-6):
    x0, y0, x2, y2, eps, phi = u[0], u[2], u[4], u[6], u[8], u[9]
    phi_m = phi % (2 * math.pi)
    assert 0.0 < phi_m < math.pi / 2, phi_m  # cos(phi) > 0 and tan(phi) > 0 at the equilibrium
    assert abs(math.tan(phi_m) - math.pi * math.sqrt(1 - eps * eps) / (4 * eps)) < tol
    assert abs(_load_balance(s, eps) - PARAMS.Pr / 2) < tol
    assert abs(eps - EPS_EXPECTED[s]) < 1e-6, eps
    y0_expected = -(PARAMS.Pr / 2 + PARAMS.Pm * PARAMS.Pr) / PARAMS.Pk
    assert y0_expected == pytest.approx(-0.42)
    assert abs(x0) < tol and abs(y0 - y0_expected) < tol
    x1, y1 = journal_position(u)
    assert abs(x2 - x1) < tol and abs(y2 - (y1 - PARAMS.Pr)) < tol
    fx, fy = bearing_force(u)
    assert abs(fx) < tol and abs(fy - PARAMS.Pr / 2) < tol
    assert np.all(np.abs(u[[1, 3, 5, 7]]) < tol)  # at rest


def test_expected_eps_solves_load_balance():
    # the spec's numbers are the roots of the load balance (independent of the kernel)
    for s, e in EPS_EXPECTED.items():
        assert abs(_load_balance(s, e) - PARAMS.Pr / 2) < 2e-6


@pytest.mark.parametrize("s", [0.2, 0.4])
@pytest.mark.parametrize("zeta0,p", [(0.05, 3.0), (0.2, 3.0), (0.2, 1.0), (0.01, 2.0)])
def test_settles_on_equilibrium(s, zeta0, p):
    res = sweep(OFF_WALL, [s], zeta0, p, PARAMS, transient_revs=TRANSIENT, record_revs=5)
    assert res.status[0] == OK
    sec = res.section[0]
    # a fixed point: every recorded revolution ends at the same state (phi included)
    np.testing.assert_allclose(sec, np.broadcast_to(sec[-1], sec.shape), rtol=0, atol=1e-10)
    _check_equilibrium(sec[-1], s)
    assert res.lyapunov[0] < 0


@pytest.mark.parametrize("s", [0.2, 0.4])
def test_half_power_settles_on_equilibrium(s):
    # p = 0.5: sgn(v)|v|^0.5 is not Lipschitz at v = 0. RK4's map then has a spurious fixed
    # point with non-zero housing velocities, offset O(zeta0^2 h) from the equilibrium (see
    # below), and the true flow creeps in only algebraically (x0 ~ 1/tau). So the 1e-6
    # checks need a small zeta0 and a finer step: measured offset 3.5e-7 (s = 0.2) and
    # 1.7e-7 (s = 0.4) with zeta0 = 0.005, 4800 steps/rev, 200 revolutions.
    res = sweep(OFF_WALL, [s], 0.005, 0.5, PARAMS, steps_per_rev=8 * 600, transient_revs=200,
                record_revs=2, lyapunov=False)
    assert res.status[0] == OK
    _check_equilibrium(res.final_state[0], s, tol=1e-6)


def test_half_power_offset_is_first_order_in_h():
    # At the paper's step (600/rev), s = 0.2, zeta0 = 0.2, p = 0.5 stops at x0 ~ -4.5e-3,
    # y0 + 0.42 ~ 4.5e-3 with |x0'| ~ 1.4e-2; the offset halves with h and vanishes as h -> 0.
    s, zeta0 = 0.2, 0.2
    offsets = []
    for n in (600, 1200, 2400):
        u = sweep(OFF_WALL, [s], zeta0, 0.5, PARAMS, steps_per_rev=n, transient_revs=60,
                  record_revs=2, lyapunov=False).final_state[0]
        offsets.append(max(abs(u[0]), abs(u[2] + 0.42)))
    assert offsets[0] < 1e-2
    for a, b in zip(offsets, offsets[1:]):
        assert 1.8 < a / b < 2.2, offsets


def test_from_static_state_with_continuation():
    # the study's start: the journal at eps = 0.99 on the wall; s = 0.2 then 0.4 by continuation
    res = sweep(static_state(), [0.2, 0.4], 0.05, 3.0, PARAMS, transient_revs=1000, record_revs=2,
                lyapunov=False)
    assert list(res.status) == [OK, OK]
    np.testing.assert_array_equal(res.start_state[1], res.final_state[0])
    for i, s in enumerate((0.2, 0.4)):
        _check_equilibrium(res.final_state[i], s)
