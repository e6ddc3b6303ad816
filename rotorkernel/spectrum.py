"""Amplitude spectrum of a signal sampled at every integration step (analysis, no plotting)."""

from __future__ import annotations

import numpy as np


def amplitude_spectrum(x, steps_per_rev: int) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of a signal sampled ``steps_per_rev`` times per revolution.

    With ``N`` samples covering ``R = N / steps_per_rev`` revolutions, bin ``k`` has frequency
    ``k / R`` in units of the rotation frequency (T-periodic motion: lines at integers; 2T
    motion: also at halves). The amplitude is ``2 |FFT| / N`` of the mean-removed signal, so
    ``A cos(f tau)`` on a bin gives amplitude ``A`` at ``f`` (the Nyquist bin of an even ``N``
    is not doubled). Pass a whole number of revolutions without the repeated end sample
    (e.g. ``traj[:-1]`` of a trajectory that starts and ends on the section) for exact bins.

    Returns ``(freq, amp)``, both of length ``N // 2 + 1``; ``amp[0]`` is 0 by construction.
    """
    spr = int(steps_per_rev)
    if spr != steps_per_rev or spr < 1:
        raise ValueError(f"steps_per_rev = {steps_per_rev!r}: must be a positive integer")
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise ValueError(f"x must be one-dimensional, got shape {a.shape}")
    n = a.shape[0]
    if n < 2:
        raise ValueError(f"x needs at least 2 samples, got {n}")
    if not np.all(np.isfinite(a)):
        raise ValueError("x contains non-finite values (diverged); pass the finite part")
    spec = np.fft.rfft(a - a.mean())
    amp = 2.0 * np.abs(spec) / n
    amp[0] = 0.0
    if n % 2 == 0:
        amp[-1] *= 0.5
    freq = np.arange(spec.shape[0], dtype=np.float64) * spr / n
    return freq, amp
