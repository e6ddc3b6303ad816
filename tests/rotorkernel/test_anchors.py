"""Dynamic anchors: the published study's regimes and Lyapunov exponents with known values.

Provenance. The published study's bifurcation diagram for zeta0 = 0.05, p = 3 (its
Fig. 3, with the phase portraits and spectra of its Figs. 4-8 at s = 0.5, 0.55, 1.2,
2.35 and 4.6) shows along s: period-1 up to s = 0.5, then period-2, quasi-periodic,
period-2 from exactly s = 2.35 to about 4.55, quasi-periodic beyond.

What is asserted and what is left out:

* asserted: period-1 for every s <= 0.5, period-2 from 0.55 to 0.90 (both the paper
  and this kernel), quasi-periodic from 1.25 to 1.50 (past both transitions),
  quasi-periodic at 2.30 followed by period-2 from exactly 2.35, period-2 up to 4.45
  and quasi-periodic from 4.60 on;
* left out: the first period-2 -> quasi-periodic change, which the paper puts near
  s = 1.2 and this kernel at 0.95-1.0 (the paper gives no number, only the diagram);
  s = 4.50-4.55, the "about 4.55" end of the second period-2 window; and the
  interior of that window (2.6 < s < 4.4), where the 2-step recurrence is weak
  (2e-5..5e-4 of the attractor's size) and shorter transients turn it into
  period-4/6/8 or quasi-periodic labels: a statement about the classifier's
  thresholds there, not about the dynamics.

Runtime: the second and third ranges start from the sweep's own states at s = 2.30
and 4.40 (recorded below from a full published-numerics sweep 0.05 -> 4.70 with
continuation at this kernel version), so the test does not re-integrate the whole
cell (46 s) each time.
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorkernel import OK, RESTARTED, static_state, sweep, trajectory
from rotorkernel.classify import Label, classify_cell, section_features

PERIODIC, QUASI_PERIODIC = Label.PERIODIC, Label.QUASI_PERIODIC

ZETA0, P = 0.05, 3.0
#: Start states (STATE_VARS order) of the continuation sweep at s = 2.30 and 4.40:
#: jobs/paper.yaml numerics (600 steps/rev, 1000 transient revs), from the static state at s = 0.05.
START_2_30 = [-6.322944523392696, -0.6661868431342689, -2.335834994263727, -3.697425228642399,
              -6.1417269669797525, 2.082316194515399, -7.240029915851047, -1.7689890487293876,
              0.7517131361558881, 103459.15347783416]
START_4_40 = [-1.5643329354267643, 1.4656920668397846, -3.3509277884829003, -0.7347539207578373,
              -0.22660910340083643, -0.27337043487046464, -0.16761034625341323, -0.3802710995137463,
              0.9990300297880582, 247126.61148345514]
START_1_30 = [0.8638030419638966, -0.7990308078329487, 1.2261320756078729, 0.1978551996254411,
              2.100556903136082, -1.9058680298391395, 3.188252149652008, 0.7190944326941416,
              0.9045326857839338, 51945.90602081686]


def _grid(a, b):
    return np.round(np.arange(round(a / 0.05), round(b / 0.05) + 1) * 0.05, 2)


def _labels(u0, s):
    """Labels of a published-numerics continuation sweep over ``s`` from ``u0``: {s: (code, period)}."""
    r = sweep(u0, s, ZETA0, P)
    assert np.all(np.isin(r.status, (OK, RESTARTED))), r.status
    lab = classify_cell(r.section, r.lyapunov, r.status)
    return {float(x): (int(c), int(k)) for x, c, k in zip(s, lab.code, lab.period)}


def _check(labels, lo, hi, expected):
    got = {s: v for s, v in labels.items() if lo - 1e-9 <= s <= hi + 1e-9}
    assert got and all(v == expected for v in got.values()), (lo, hi, expected, got)


def test_low_speed_regimes_from_the_static_state():
    labels = _labels(static_state(), _grid(0.05, 1.5))
    _check(labels, 0.05, 0.50, (PERIODIC, 1))
    _check(labels, 0.55, 0.90, (PERIODIC, 2))
    _check(labels, 1.25, 1.50, (QUASI_PERIODIC, 0))


def test_period_two_begins_at_exactly_2_35():
    labels = _labels(np.array(START_2_30), _grid(2.30, 2.60))
    _check(labels, 2.30, 2.30, (QUASI_PERIODIC, 0))
    _check(labels, 2.35, 2.60, (PERIODIC, 2))


def test_period_two_ends_near_4_55():
    labels = _labels(np.array(START_4_40), _grid(4.40, 4.75))
    _check(labels, 4.40, 4.45, (PERIODIC, 2))
    _check(labels, 4.60, 4.75, (QUASI_PERIODIC, 0))


def test_lyapunov_of_a_torus_is_zero_over_a_long_record():
    # s = 1.3 is quasi-periodic (see above); over 2000 recorded revolutions the finite-time
    # estimate's O(1/N) bias is gone (measured 1.8e-4; 100 revolutions give 2.9e-3).
    r = sweep(np.array(START_1_30), [1.3], ZETA0, P, transient_revs=200, record_revs=2000)
    assert r.status[0] == OK
    assert abs(r.lyapunov[0]) < 0.01, r.lyapunov[0]
    # and it is a torus: no k <= 8 recurrence in the long record
    lab = classify_cell(r.section, r.lyapunov, r.status)
    assert lab.code[0] == QUASI_PERIODIC


def test_lyapunov_equals_contraction_rate_of_a_periodic_point():
    """At s = 0.5 the T-periodic orbit attracts with one dominant Floquet multiplier.

    The distance of successive section points then shrinks like exp(lambda n): the
    slope of log |z(n+1) - z(n)| is an independent measurement of the exponent
    (measured: lambda = -0.06799, slope -0.06799).
    """
    u0 = np.array([0.0, 0.0, -0.42, 0.0, 0.3, 0.0, -1.4, 0.0, 0.5, 0.8])
    r = sweep(u0, [0.5], ZETA0, P, transient_revs=100, record_revs=50)
    assert r.status[0] == OK
    d = np.max(np.abs(np.diff(section_features(r.section[0]), axis=0)), axis=1)
    rate = np.polyfit(np.arange(d.size), np.log(d), 1)[0]
    assert rate == pytest.approx(-0.068, abs=0.0005)
    assert r.lyapunov[0] == pytest.approx(rate, abs=0.0005), (r.lyapunov[0], rate)


def test_lyapunov_estimate_does_not_shift_the_section():
    """The companion trajectory is a passenger: the section is the same with and without it,
    and it is the trajectory sampled at tau = 2 pi n after the transient (not warm-up revolutions later)."""
    u0 = np.array(START_1_30)
    n, transient, record = 200, 30, 5
    on = sweep(u0, [1.3], ZETA0, P, steps_per_rev=n, transient_revs=transient, record_revs=record)
    off = sweep(u0, [1.3], ZETA0, P, steps_per_rev=n, transient_revs=transient, record_revs=record,
                lyapunov=False)
    path = trajectory(u0, 1.3, ZETA0, P, steps_per_rev=n, revs=transient + record).states
    np.testing.assert_allclose(on.section[0], path[(transient + 1) * n::n], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(on.section[0], off.section[0])
    assert np.isfinite(on.lyapunov[0]) and np.isnan(off.lyapunov[0])


def test_lyapunov_without_transient_starts_the_companion_at_d0():
    """With no transient there is no warm-up: the first recorded revolution already counts,
    so the companion must start LYAPUNOV_D0 away (measured -0.0671 over 50 revolutions;
    a companion started O(1) away would add ~log(1/d0)/50 = +0.37)."""
    u0 = np.array([0.0, 0.0, -0.42, 0.0, 0.3, 0.0, -1.4, 0.0, 0.5, 0.8])
    r = sweep(u0, [0.5], ZETA0, P, transient_revs=0, record_revs=50)
    assert r.lyapunov[0] == pytest.approx(-0.068, abs=0.003), r.lyapunov[0]
    # every component non-zero, so no component's offset can vanish with it (measured -0.0613:
    # the record starts farther from the orbit, where the local contraction differs a little)
    u1 = np.array([0.01, 0.02, -0.42, 0.01, 0.3, 0.02, -1.4, 0.05, 0.5, 0.8])
    r = sweep(u1, [0.5], ZETA0, P, transient_revs=0, record_revs=50)
    assert r.lyapunov[0] == pytest.approx(-0.068, abs=0.01), r.lyapunov[0]
