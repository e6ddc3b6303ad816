"""pipeline.report.record_drift: how closely a periodic record repeats, on records with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.report.record_drift import DRIFT_REVS, RecordDrift, cell_drifts, record_drift
from rotorkernel.params import IEPS, IPHI, IX2, IY0

#: A period-2 orbit's two section points (model layout; eps 0.6 and 0.7, phi anywhere).
ORBIT = np.array([[0.1, 0.0, -0.4, 0.0, 0.3, 0.1, -0.9, 0.2, 0.6, 0.5],
                  [0.2, 0.1, -0.5, 0.1, -0.3, -0.1, -0.8, -0.2, 0.7, 2.1]])


def _record(n, offset):
    """n revolutions alternating between ORBIT's points, x2 offset by ``offset(j)`` at revolution j."""
    rec = np.array([ORBIT[j % 2] for j in range(n)])
    rec[:, IX2] += [offset(j) for j in range(n)]
    return rec


def test_a_record_settling_onto_its_orbit_contracts_at_its_rate():
    rate = 0.98
    d = record_drift(_record(100, lambda j: 1e-3 * rate ** j), 3.0, 2)
    # |offset(j + 2) - offset(j)| = 1e-3 rate^j (1 - rate^2): the means over the ends differ by rate^88
    assert d.period == 2 and d.ratio == pytest.approx(rate ** (100 - 2 - DRIFT_REVS), rel=1e-9)
    assert d.first == pytest.approx(1e-3 * (1 - rate ** 2) * np.mean(rate ** np.arange(DRIFT_REVS)), rel=1e-9)


def test_a_drifting_record_repeats_to_its_drift_and_does_not_contract():
    d = record_drift(_record(100, lambda j: 1.6e-5 * j), 3.0, 2)
    assert d.first == pytest.approx(3.2e-5, rel=1e-6) and d.last == pytest.approx(3.2e-5, rel=1e-6)
    assert d.ratio == pytest.approx(1.0, rel=1e-6)


def test_phi_turns_do_not_count_and_positions_of_the_journal_do():
    rec = _record(40, lambda j: 0.0)
    rec[:, IPHI] += 2.0 * math.pi * np.arange(40)  # a whirl: phi turns once per revolution
    assert record_drift(rec, 1.0, 2).last == pytest.approx(0.0, abs=1e-12)
    rec[1::2, IEPS] += 1e-4 * np.arange(20)  # the journal creeps outward on odd revolutions, at phi = 2.1
    # xi = eps sin phi, eta = -eps cos phi move by 1e-4 |sin| and 1e-4 |cos| on every other pair
    expected = 0.5 * 1e-4 * max(abs(math.sin(2.1)), abs(math.cos(2.1)))
    assert record_drift(rec, 1.0, 2).last == pytest.approx(expected, rel=1e-6)


def test_short_or_unfinite_records_give_nan_ends_and_cells_keep_only_periodic_points_without_a_stable_orbit():
    short = record_drift(_record(DRIFT_REVS + 1, lambda j: 0.0), 1.0, 2)  # 9 distances: no end of 10
    assert math.isnan(short.first) and math.isnan(short.last) and math.isnan(short.ratio)
    assert short.as_json() == {"s": 1.0, "period": 2, "first": None, "last": None}
    rec = _record(30, lambda j: 1e-5 * j)
    rec[25, IY0] = np.nan  # leaves out the distances 23 -> 25 and 25 -> 27, not their neighbours'
    d = record_drift(rec, 1.0, 2)
    assert d.last == pytest.approx(2e-5, rel=1e-9) and d.first == pytest.approx(2e-5, rel=1e-9)

    class Evidence:
        def __init__(self, case):
            self.case = case

    sections = np.array([_record(30, lambda j: 1e-5 * j)] * 4)
    got = cell_drifts(np.array([1.0, 1.1, 1.2, 1.3]), np.array([2, 0, 2, 2]),
                      [Evidence("no orbit"), Evidence("no orbit"), Evidence("stable orbit"), Evidence("unstable orbit")],
                      sections)
    assert [d.s for d in got] == [1.0, 1.3] and all(isinstance(d, RecordDrift) for d in got)
