"""Classifier on synthetic records with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorkernel import classify as C
from rotorkernel.params import IPHI, IX0, IY0, IY2, N_STATE

S = C.ClassifySettings()
R = 200  # revolutions per synthetic record
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def cycle(k: int, n: int = R, m: int = 4, seed: int = 0) -> np.ndarray:
    """A period-k sequence of n rows with k distinct points of size ~1."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-0.5, 0.5, size=(k, m))
    points[:, 0] = np.arange(k) / max(k - 1, 1)  # points at least 1/(k-1) apart
    return points[np.arange(n) % k]


def noise(shape, amplitude: float, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-amplitude, amplitude, size=shape)


def circle_rotation(rho: float, n: int = R, radius=1.0) -> np.ndarray:
    theta = 2.0 * np.pi * rho * np.arange(n)
    return np.column_stack((radius * np.cos(theta), radius * np.sin(theta)))


def logistic(n: int = R, x0: float = 0.3141) -> np.ndarray:
    x = np.empty(n)
    x[0] = x0
    for i in range(1, n):
        x[i] = 4.0 * x[i - 1] * (1.0 - x[i - 1])
    return x[:, None]


# ------------------------------------------------------------------------- periodic
@pytest.mark.parametrize("k", [1, 2, 3])
def test_noisy_cycle_below_tolerance_is_period_k(k):
    z = cycle(k) + noise((R, 4), 0.2 * S.atol, seed=k)
    c = C.classify_features(z, lyapunov=-0.1, settings=S)
    assert (c.code, c.period, c.creeping) == (C.Label.PERIODIC, k, False)
    assert c.label == f"period-{k}"
    assert c.recurrence * c.spread <= S.tolerance(c.spread)


@pytest.mark.parametrize("k", [2, 3])
def test_cycle_with_noise_above_tolerance_is_not_periodic(k):
    z = cycle(k) + noise((R, 4), 1e-2, seed=10 + k)
    c = C.classify_features(z, lyapunov=math.nan, settings=S)
    assert c.code == C.Label.NONPERIODIC and c.period == 0


def test_period_one_uses_size_floor_not_noise_spread():
    z = np.full((R, 3), 0.7) + noise((R, 3), 4e-7, seed=3)
    c = C.classify_features(z, -0.05, S)
    assert (c.code, c.period) == (C.Label.PERIODIC, 1)
    assert c.spread == S.size_floor


def test_period_four_is_not_reported_as_two():
    c = C.classify_features(cycle(4), -0.1, S)
    assert c.period == 4


def test_recurrent_but_clearly_positive_lyapunov_is_undetermined():
    c = C.classify_features(cycle(2), 0.3, S)
    assert c.code == C.Label.UNDETERMINED and c.period == 0


# --------------------------------------------------------------------------- creep
def test_geometric_creep_to_two_cycle_is_creeping_period_two():
    q = 0.97
    n = np.arange(R)
    amplitude = 1e-2 / (1.0 - q**2)  # so that d_2(n) = 1e-2 q^n, 10x the tolerance at the start
    z = cycle(2) + amplitude * q**n[:, None] * np.array([1.0, -0.5, 0.3, 0.2])
    c = C.classify_features(z, math.nan, S)
    assert (c.code, c.period, c.creeping) == (C.Label.PERIODIC, 2, True)
    assert c.recurrence * c.spread > S.tolerance(c.spread)  # strict recurrence alone fails


def test_slow_creep_still_above_tolerance_at_end_is_creeping():
    q = 0.98
    n = np.arange(200)
    amplitude = 8e-2 / (1.0 - q**2)  # d_2 ends at 1.5e-3, above the tolerance
    z = cycle(2, n=200) + amplitude * q**n[:, None] * np.array([0.0, 1.0, 0.0, 0.0])
    d_end = np.abs(z[-1] - z[-3]).max()
    assert d_end > S.tolerance(1.0)  # not converged within the record
    c = C.classify_features(z, math.nan, S)
    assert (c.period, c.creeping) == (2, True)


def test_creep_that_is_too_far_from_the_cycle_is_not_periodic():
    # d_2 shrinks steadily, but the extrapolated distance to the cycle is still ~20% of its size.
    q = 0.995
    n = np.arange(R)
    z = cycle(2) + 0.5 * q**n[:, None] * np.array([0.0, 1.0, 0.0, 0.0])
    c = C.classify_features(z, math.nan, S)
    assert c.code == C.Label.NONPERIODIC


def test_golden_rotation_is_quasi_periodic_not_creeping():
    c = C.classify_features(circle_rotation(GOLDEN), 0.0, S)
    assert (c.code, c.period, c.creeping) == (C.Label.QUASI_PERIODIC, 0, False)
    assert c.label == "quasi-periodic"


def test_spiral_onto_torus_is_not_creeping():
    n = np.arange(R)
    z = circle_rotation(GOLDEN) * (1.0 + 0.5 * 0.97**n)[:, None]  # d_k shrinks, but to a nonzero chord
    c = C.classify_features(z, 0.0, S)
    assert c.code == C.Label.QUASI_PERIODIC and not c.creeping


def test_near_resonant_rotation_is_not_period_three():
    c = C.classify_features(circle_rotation(1.0 / 3.0 + 1e-3), 0.0, S)
    assert c.code == C.Label.QUASI_PERIODIC


# ------------------------------------------------------------------ chaos, lambda
def test_logistic_r4_is_chaotic_and_not_recurrent():
    z = logistic()
    c = C.classify_features(z, math.log(2.0), S)
    assert c.code == C.Label.CHAOTIC and not c.creeping
    assert C.classify_features(z, math.nan, S).code == C.Label.NONPERIODIC
    assert c.recurrence > 0.1  # no k <= k_max comes close to recurring


@pytest.mark.parametrize(
    ("lam", "code"),
    [(math.nan, C.Label.NONPERIODIC), (0.0, C.Label.QUASI_PERIODIC), (-0.1, C.Label.UNDETERMINED), (0.1, C.Label.CHAOTIC)],
)
def test_lyapunov_decides_without_recurrence(lam, code):
    assert C.classify_features(circle_rotation(GOLDEN), lam, S).code == code


def test_lyapunov_zero_tolerance_edges():
    tol = S.lyapunov_zero_tol
    z = circle_rotation(GOLDEN)
    assert C.classify_features(z, 0.9 * tol, S).code == C.Label.QUASI_PERIODIC
    assert C.classify_features(z, -0.9 * tol, S).code == C.Label.QUASI_PERIODIC
    assert C.classify_features(z, 1.1 * tol, S).code == C.Label.CHAOTIC


# ------------------------------------------------------------------ raw sections
def section_from(z: np.ndarray, phi: np.ndarray) -> np.ndarray:
    u = np.zeros((z.shape[0], N_STATE))
    u[:, IX0], u[:, IY0], u[:, IY2] = z[:, 0], z[:, 1], z[:, 2]
    u[:, 8] = 0.6
    u[:, IPHI] = phi
    return u


def test_section_features_columns():
    u = np.arange(2 * N_STATE, dtype=float).reshape(2, N_STATE)
    f = C.section_features(u)
    assert f.shape == (2, 7)
    np.testing.assert_allclose(f[:, :5], u[:, [0, 2, 4, 6, 8]])
    np.testing.assert_allclose(f[:, 5:], np.column_stack((np.cos(u[:, 9]), np.sin(u[:, 9]))))


def test_raw_phi_shift_by_2pi_m_does_not_change_result():
    z = cycle(2, m=3)
    phi = 0.4 + 0.8 * (np.arange(R) % 2)
    base = C.classify_section(section_from(z, phi), -0.1, S)
    shifted = C.classify_section(section_from(z, phi + 2.0 * np.pi * 37), -0.1, S)
    assert (base.code, base.period) == (shifted.code, shifted.period) == (C.Label.PERIODIC, 2)


def test_period_one_with_phi_growing_2pi_per_revolution():
    z = np.tile([0.1, -0.4, -1.7], (R, 1))
    c = C.classify_section(section_from(z, 0.3 + 2.0 * np.pi * np.arange(R)), -0.1, S)
    assert (c.code, c.period) == (C.Label.PERIODIC, 1)


def test_phi_advancing_by_pi_flips_journal_so_period_two():
    z = np.tile([0.1, -0.4, -1.7], (R, 1))
    c = C.classify_section(section_from(z, 0.3 + np.pi * np.arange(R)), -0.1, S)
    assert (c.code, c.period) == (C.Label.PERIODIC, 2)


def test_diverged_and_nonfinite_sections():
    u = section_from(cycle(1, m=3), np.zeros(R))
    assert C.classify_section(u, -0.1, S, diverged=True).code == C.Label.DIVERGED
    u[50, 3] = np.nan
    c = C.classify_section(u, -0.1, S)
    assert c.code == C.Label.DIVERGED and c.label == "diverged"


# ---------------------------------------------------------------------------- cell
def test_classify_cell_statuses():
    base = section_from(cycle(2, m=3), 0.2 + 2 * np.pi * np.arange(R))
    sections = np.stack([base, base, base, base, base])
    lyap = np.array([-0.1, -0.1, -0.1, np.nan, -0.1])
    status = np.array([0, 1, 2, -1, 0])
    sections[4, 7, 0] = np.inf
    out = C.classify_cell(sections, lyap, status, S)
    assert out.code.dtype == np.int8 and out.period.dtype == np.int16
    assert out.creeping.dtype == bool and out.spread.dtype == np.float64
    np.testing.assert_array_equal(
        out.code, [C.Label.PERIODIC, C.Label.DIVERGED, C.Label.PERIODIC, C.Label.NOT_RUN, C.Label.DIVERGED]
    )
    np.testing.assert_array_equal(out.period, [2, 0, 2, 0, 0])
    assert np.isfinite(out.spread[[0, 2]]).all() and np.isnan(out.spread[[1, 3, 4]]).all()


def test_classify_cell_rejects_unknown_status():
    with pytest.raises(ValueError, match="status"):
        C.classify_cell(np.zeros((2, R, N_STATE)), np.zeros(2), np.array([0, 7]), S)


# ---------------------------------------------------------------- labels, settings
def test_flag_tables_are_consistent():
    assert len(set(C.FLAG_VALUES)) == len(C.FLAG_VALUES) == len(C.FLAG_MEANINGS)
    assert all(-128 <= v <= 127 for v in C.FLAG_VALUES)
    assert all(" " not in name for name in C.FLAG_MEANINGS)
    assert C.LABEL_NAMES[C.Label.QUASI_PERIODIC] == "quasi_periodic"
    assert C.label_text(C.Label.PERIODIC, 3) == "period-3"
    assert C.label_text(C.Label.CHAOTIC, 0) == "chaotic"
    with pytest.raises(ValueError, match="label code"):
        C.label_text(99, 0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("k_max", 0),
        ("k_max", 2.5),
        ("k_max", True),
        ("rtol", -1e-3),
        ("atol", 0.0),
        ("creep_ratio", 1.0),
        ("creep_blocks", 1),
        ("lyapunov_zero_tol", math.nan),
    ],
)
def test_settings_validation_names_field_and_value(field, value):
    with pytest.raises(ValueError, match=field) as err:
        C.ClassifySettings(**{field: value})
    assert repr(value) in str(err.value)


def test_too_short_record_is_rejected():
    with pytest.raises(ValueError, match="n >= 2"):
        C.classify_features(np.zeros((1, 3)), 0.0, S)
