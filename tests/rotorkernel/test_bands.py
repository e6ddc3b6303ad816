"""k-band rule: constructed records with known band widths and a real record of the published study."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rotorkernel import bands as B
from rotorkernel import classify as C

R = 100
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
DATA = Path(__file__).parent / "data"


def k_cycle_torus(k: int, width: float) -> np.ndarray:
    """k points 1 apart, each smeared over a small circle of diameter ``width`` (feature records)."""
    n = np.arange(R)
    z = np.zeros((R, 3))
    z[:, 0] = (n % k) / max(k - 1, 1)
    theta = 2 * np.pi * GOLDEN * n   # an irrational rotation inside the bands
    z[:, 1] = 0.5 * width * np.cos(theta)
    z[:, 2] = 0.5 * width * np.sin(theta)
    return z


def qp(z):
    return C.classify_features(z, lyapunov=0.0)


@pytest.mark.parametrize("k, width, fraction, expected_k", [
    (2, 0.01, 0.02, 2),
    (3, 0.01, 0.02, 3),
    (2, 0.5, 0.02, None),   # a wide band: an ordinary torus
    (2, 0.06, 0.02, 8),     # w_2 = 0.04, but 8 revolutions return within 0.0105
    (2, 0.06, 0.05, 2),     # the fraction is configurable
])
def test_constructed_bands(k, width, fraction, expected_k):
    z = k_cycle_torus(k, width)
    c = qp(z)
    assert c.code == C.Label.QUASI_PERIODIC
    band = B.k_band(z, c, B.BandSettings(fraction=fraction))
    assert (band.k if band else None) == expected_k
    if band:
        assert band.width == pytest.approx(B.band_widths(z)[band.k - 1])
        assert band.width <= fraction and B.band_label(band) == f"{band.k}-band quasi-periodic"


def test_only_quasi_periodic_records_get_a_band():
    z = k_cycle_torus(2, 1e-9)
    c = qp(z)
    assert c.code == C.Label.PERIODIC and B.k_band(z, c) is None      # strict period-2 stays period-2
    z = k_cycle_torus(2, 0.01)
    assert B.k_band(z, C.Classification(C.Label.CHAOTIC, 0, False, 1.0, 0.01, 0.5)) is None


def test_strict_rule_default_is_unchanged():
    assert C.ClassifySettings().rtol == 1e-3 and B.DEFAULT_FRACTION == 0.02


def test_real_record_hugging_a_two_cycle():
    """zeta0 = 0.01, p = 0.5, s = 4.5 of jobs/paper.yaml's upward sweep: a torus whose 2-step return is 2.3 %."""
    section = np.load(DATA / "paper_z0.01_p0.5_s4.50_section.npy")
    c = C.classify_section(section, 0.005937661124862797)
    assert c.code == C.Label.QUASI_PERIODIC
    z = C.section_features(section)
    w = B.band_widths(z)
    assert w[1] == pytest.approx(0.0234, abs=1e-4) and w[0] > 0.9
    assert B.k_band(z, c) is None                                  # just outside the default band
    assert B.k_band(z, c, B.BandSettings(fraction=0.025)).k == 2


def test_bad_settings():
    for bad in (0.0, 1.0, float("nan"), True):
        with pytest.raises(ValueError, match="fraction"):
            B.BandSettings(fraction=bad)
    with pytest.raises(ValueError, match="non-finite"):
        B.band_widths(np.full((4, 3), np.nan))
