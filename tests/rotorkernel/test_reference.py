"""The kernel's RK4 against an independent right-hand side integrated with DOP853."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from rotorkernel import ModelParams, OK, static_state, sweep, trajectory

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference import integrate_reference  # noqa: E402

PARAMS = ModelParams()
N = 600
REVS = 5
POS = [0, 2, 4, 6]  # x0, y0, x2, y2
EPS = 8

#: A state off the bearing wall with every velocity non-zero: it exercises the
#: eps and phi equations, which barely move from the static state (eps' ~ (1-eps^2)^(5/2)).
OFF_WALL = np.array([0.02, 0.01, -0.40, -0.01, 0.1, 0.05, -1.5, 0.02, 0.5, 1.0])

CASES = [  # (s, zeta0, p)
    (0.3, 0.05, 0.5),
    (1.2, 0.05, 3.0),
    (2.35, 0.05, 1.0),
    (4.4, 0.05, 2.0),
    (4.4, 0.1, 1.7),
    (0.3, 0.2, 3.0),
    (2.35, 0.01, 0.5),
]


def _observables(states: np.ndarray) -> np.ndarray:
    """Positions, eps, cos(phi), sin(phi): what may be compared (phi itself is unbounded)."""
    return np.column_stack([states[:, POS], states[:, EPS], np.cos(states[:, 9]), np.sin(states[:, 9])])


@pytest.mark.parametrize("start", ["static", "off_wall"])
@pytest.mark.parametrize("s,zeta0,p", CASES)
def test_trajectory_matches_dop853(s, zeta0, p, start):
    u0 = static_state() if start == "static" else OFF_WALL
    ref = integrate_reference(u0, s, zeta0, p, PARAMS, REVS, rtol=1e-13, atol=1e-14)
    kern = trajectory(u0, s, zeta0, p, PARAMS, steps_per_rev=N, revs=REVS).states[::N]
    assert np.all(np.isfinite(kern))
    err = np.abs(_observables(kern) - _observables(ref)).max()
    if p == 0.5:
        # sgn(v)|v|^0.5 is not Lipschitz at v = 0: each velocity reversal costs RK4
        # accuracy and the error is not yet in the asymptotic regime at N = 600
        # (measured 3.7e-5, 3.4e-5, 7.6e-6, 2.7e-6, 2.0e-7 for N = 600 .. 9600 at
        # s = 2.35 off the wall). Require the measured ceiling and convergence.
        assert err < 5e-5, err
        finer = trajectory(u0, s, zeta0, p, PARAMS, steps_per_rev=8 * N, revs=REVS).states[:: 8 * N]
        err8 = np.abs(_observables(finer) - _observables(ref)).max()
        assert err8 < 0.5 * err, (err, err8)
        return
    # RK4's own truncation error at h = 2 pi/600, estimated by step doubling:
    # e(h) = |u_h - u_(h/2)| / (1 - 2^-q) <= 2 |u_h - u_(h/2)| for any order q >= 1
    # (p = 1.7 and 2 are not smooth at zero velocity, so q < 4 is possible there).
    fine = trajectory(u0, s, zeta0, p, PARAMS, steps_per_rev=2 * N, revs=REVS).states[:: 2 * N]
    richardson = np.abs(_observables(kern) - _observables(fine)).max()
    assert err <= 3.0 * richardson + 1e-10, (err, richardson)
    # Ceilings measured for these cases: <= 1.7e-6 at s = 0.3, <= 1.3e-8 for s >= 1.2.
    assert err < (3e-6 if s < 1 else 5e-8), err


def test_section_equals_trajectory_rows():
    u0 = OFF_WALL
    for s, zeta0, p in [(1.2, 0.05, 3.0), (4.4, 0.1, 1.7), (0.3, 0.05, 0.5)]:
        tr = trajectory(u0, s, zeta0, p, PARAMS, steps_per_rev=N, revs=REVS).states
        res = sweep(u0, [s], zeta0, p, PARAMS, steps_per_rev=N, transient_revs=0, record_revs=REVS,
                    lyapunov=False)
        assert res.status[0] == OK
        np.testing.assert_allclose(res.section[0], tr[N::N], rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.final_state[0], tr[-1], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(res.start_state[0], u0)
        # with a transient: the record continues the same trajectory
        res2 = sweep(u0, [s], zeta0, p, PARAMS, steps_per_rev=N, transient_revs=2, record_revs=3,
                     lyapunov=False)
        np.testing.assert_allclose(res2.section[0], tr[3 * N::N], rtol=0, atol=1e-12)


def test_lyapunov_negative_at_periodic_point():
    # s = 0.5, zeta0 = 0.05, p = 3: a T-periodic attractor (measured exponent -0.0680 / rev,
    # section contraction exp(-0.0680) = 0.934 / rev; test_anchors.py checks the two agree).
    u0 = np.array([0.0, 0.0, -0.42, 0.0, 0.3, 0.0, -1.4, 0.0, 0.5, 0.8])
    res = sweep(u0, [0.5], 0.05, 3.0, PARAMS, transient_revs=100, record_revs=50)
    assert res.status[0] == OK
    sec = res.section[0][:, POS + [EPS]]
    # T-periodic: the section collapses to a point, the spread shrinks along the record
    spread_early = np.abs(sec[:10] - sec[-1]).max()
    spread_late = np.abs(sec[-10:-1] - sec[-1]).max()
    assert spread_late < 1e-3 and spread_late < 0.1 * spread_early
    assert -0.2 < res.lyapunov[0] < -0.03, res.lyapunov[0]
    # same sign and magnitude as the observed contraction of successive section steps
    d = np.linalg.norm(np.diff(sec, axis=0), axis=1)
    rate = np.log(d[-5:].mean() / d[:5].mean()) / (len(d) - 5)
    assert rate < 0 and 0.3 < rate / res.lyapunov[0] < 3.0, (rate, res.lyapunov[0])
