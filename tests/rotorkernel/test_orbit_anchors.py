"""Anchors of issue 22 at (zeta0 0.05, p 0.5): the period doubling and the Neimark-Sacker point of the period-1 orbit."""

from __future__ import annotations

import numpy as np

from rotorkernel import ModelParams, static_state, sweep
from rotorkernel.bifurcations import NEIMARK_SACKER, PERIOD_DOUBLING
from rotorkernel.branches import continue_orbit
from rotorkernel.continuation import ContinuationSettings
from rotorkernel.orbits import periodic_orbit

PARAMS = ModelParams()
ZETA0, P = 0.05, 0.5


def _orbit_after(s_values):
    """The period-1 orbit where the study's sweep over ``s_values`` ends."""
    res = sweep(static_state(), s_values, ZETA0, P, PARAMS, transient_revs=1000, record_revs=1,
                lyapunov=False, max_steps_per_rev=76800, after_divergence="continue")
    orbit = periodic_orbit(res.final_state[-1], float(s_values[-1]), ZETA0, P, PARAMS)
    assert orbit.converged and orbit.stable
    return orbit


def test_period_doubling_between_055_and_060():
    """Continued up from s = 0.3, the period-1 orbit doubles in [0.55, 0.60] (Fig. 3's T -> 2T)."""
    orbit = _orbit_after(np.round(np.arange(0.05, 0.301, 0.05), 2))
    ob = continue_orbit(orbit.state, 0.3, +1, ZETA0, P, PARAMS, steps_per_rev=orbit.steps_per_rev,
                        settings=ContinuationSettings(s_min=0.3, s_max=0.62))
    pds = [b for b in ob.branch.bifurcations if b.type == PERIOD_DOUBLING]
    assert pds and 0.55 <= pds[0].s <= 0.60 and pds[0].located
    assert pds[0].bracket[1] - pds[0].bracket[0] <= 1e-3
    assert ob.branch.stable_intervals()[0] == (0.3, pds[0].s)
    assert abs(pds[0].multiplier + 1.0) < 0.01


def test_neimark_sacker_between_485_and_490():
    """Continued down from the stable orbit at s = 5, the period-1 orbit loses stability in a
    Neimark-Sacker bifurcation in [4.85, 4.90] with arg mu near 160 degrees (issue 22's prototype)."""
    orbit = _orbit_after(np.array([5.0]))
    ob = continue_orbit(orbit.state, 5.0, -1, ZETA0, P, PARAMS, steps_per_rev=orbit.steps_per_rev,
                        settings=ContinuationSettings(s_min=4.8, s_max=5.0))
    ns = [b for b in ob.branch.bifurcations if b.type == NEIMARK_SACKER]
    assert len(ns) == 1 and 4.85 <= ns[0].s <= 4.90 and ns[0].located
    assert abs(abs(ns[0].multiplier) - 1.0) < 2e-3
    assert 150.0 <= np.degrees(np.angle(ns[0].multiplier)) <= 170.0
    assert ob.branch.points[0].stable and not ob.branch.points[-1].stable
