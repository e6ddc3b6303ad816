"""Classifier properties (hypothesis, derandomised): periods found exactly, phi's winding ignored."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorkernel.classify import ClassifySettings, Label, classify_section

PERIODIC = Label.PERIODIC

FAST = settings(derandomize=True, max_examples=60, deadline=None)
RECORD = 48


def _cycle_record(seed: int, k: int, noise: float = 0.0) -> np.ndarray:
    """RECORD section rows that repeat k distinct states (features at least 0.05 apart)."""
    rng = np.random.default_rng(seed)
    base = rng.uniform(-1.0, 1.0, size=10)
    base[8] = 0.5
    states = []
    for j in range(k):
        u = base.copy()
        u[[0, 2, 4, 6]] += 0.1 * j + rng.uniform(0, 0.01, 4)  # positions step by >= 0.1 per state
        u[9] = rng.uniform(0, 2 * math.pi)
        states.append(u)
    rows = np.array([states[n % k] for n in range(RECORD)])
    return rows + noise * rng.standard_normal(rows.shape)


@FAST
@given(seed=st.integers(0, 10_000), k=st.integers(1, 8))
def test_period_k_records_are_period_k(seed, k):
    """Every period up to k_max (8) is found, the top one included, and no smaller one."""
    c = classify_section(_cycle_record(seed, k, noise=1e-9), -0.1)
    assert (c.code, c.period) == (PERIODIC, k), (k, c)


@FAST
@given(seed=st.integers(0, 10_000), k=st.integers(2, 8))
def test_period_above_k_max_is_not_periodic(seed, k):
    c = classify_section(_cycle_record(seed, k), -0.1, ClassifySettings(k_max=k - 1))
    assert c.code != PERIODIC, c


@FAST
@given(seed=st.integers(0, 10_000), k=st.integers(1, 8),
       windings=st.lists(st.integers(-10**6, 10**6), min_size=RECORD, max_size=RECORD))
def test_label_invariant_under_phi_plus_2_pi_k(seed, k, windings):
    rows = _cycle_record(seed, k)
    wound = rows.copy()
    wound[:, 9] += 2 * math.pi * np.array(windings, dtype=float)
    a, b = classify_section(rows, -0.1), classify_section(wound, -0.1)
    assert (a.code, a.period, a.creeping) == (b.code, b.period, b.creeping)
    assert math.isclose(a.spread, b.spread, rel_tol=1e-6)
