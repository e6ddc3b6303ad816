"""rotorkernel.spectrum: exact amplitudes on bins, the Nyquist bin, refusal of non-finite input."""

from __future__ import annotations

import numpy as np
import pytest

from rotorkernel.spectrum import amplitude_spectrum


def test_amplitude_spectrum_exact_peaks():
    spr, n_rev = 64, 4
    tau = 2 * np.pi * np.arange(n_rev * spr) / spr
    A, B = 0.7, 0.25
    x = 3.0 + A * np.cos(tau) + B * np.cos(0.5 * tau + 0.4)
    freq, amp = amplitude_spectrum(x, spr)
    assert freq.shape == amp.shape == (n_rev * spr // 2 + 1,)
    np.testing.assert_allclose(freq[:5], [0.0, 0.25, 0.5, 0.75, 1.0], atol=1e-15)
    assert freq[-1] == pytest.approx(spr / 2)
    i1 = np.flatnonzero(np.isclose(freq, 1.0))
    ih = np.flatnonzero(np.isclose(freq, 0.5))
    assert amp[i1] == pytest.approx(A, abs=1e-9)
    assert amp[ih] == pytest.approx(B, abs=1e-9)
    rest = np.ones(amp.shape, bool)
    rest[[i1[0], ih[0]]] = False
    assert np.max(amp[rest]) < 1e-9  # mean removed, nothing elsewhere


def test_amplitude_spectrum_nyquist_not_doubled_and_rejects_nan():
    spr = 8
    x = np.tile([1.0, -1.0], 8)  # cos(pi n): the Nyquist bin, amplitude 1
    freq, amp = amplitude_spectrum(x, spr)
    assert freq[-1] == pytest.approx(4.0)
    assert amp[-1] == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(ValueError, match="non-finite"):
        amplitude_spectrum(np.array([0.0, np.nan, 1.0, 2.0]), 2)
