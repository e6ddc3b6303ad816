"""k-band quasi-periodic records: tori that hug a k-cycle.

Some quasi-periodic records return after k revolutions to within a few per cent of the
attractor's size, at every recorded revolution, but not within the strict 0.1 % of the
classifier (:class:`rotorkernel.classify.ClassifySettings.rtol`, unchanged). A bifurcation
diagram draws them as k thick dots. This module names them ``k-band quasi-periodic``; they stay
quasi-periodic (not period-k) everywhere else.

Rule
----
With the classifier's features ``z`` (:func:`rotorkernel.classify.section_features`), its size
``size = max(max_j ptp(z_j), size_floor)`` and ``d_k(n) = max_j |z_j(n + k) - z_j(n)|``, the
*band width* of period k is ``w_k = max_n d_k(n) / size``. A quasi-periodic record is k-band
quasi-periodic for the smallest ``k <= k_max`` with ``w_k <= fraction``.

The default ``fraction`` is read off data, not off the published table: see
:data:`DEFAULT_FRACTION`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .classify import DEFAULT_SETTINGS, Classification, Label, section_features

#: Default band fraction, read off the published study's own records (not off its table): the
#: smallest band width min_k w_k of the 1518 quasi-periodic records of jobs/paper.yaml (600 steps
#: per revolution, 1000 transient and 100 recorded revolutions) is spread evenly in log w from
#: 0.001 to 0.02 (16 records per tenth of a decade: tori hugging a k-cycle, 214 records), and
#: from 0.02 on its density doubles and climbs to the bulk of generic tori (mode at w ~ 0.2,
#: where the k-step return is a fifth of the size). There is no empty gap; 0.02 is the knee where
#: the flat near-resonant family ends (docs/census.md has the histogram).
DEFAULT_FRACTION = 0.02


@dataclass(frozen=True)
class BandSettings:
    """Settings of the k-band rule.

    Attributes
    ----------
    fraction : largest band width ``w_k`` (relative to the attractor size) of a k-band record.
    k_max : largest k tested; the classifier's ``k_max`` (8).
    size_floor : smallest size used as the scale (clearance units); the classifier's (1e-2).
    """

    fraction: float = DEFAULT_FRACTION
    k_max: int = DEFAULT_SETTINGS.k_max
    size_floor: float = DEFAULT_SETTINGS.size_floor

    def __post_init__(self) -> None:
        if isinstance(self.fraction, bool) or not isinstance(self.fraction, (int, float)) \
                or not (math.isfinite(self.fraction) and 0.0 < self.fraction < 1.0):
            raise ValueError(f"BandSettings.fraction = {self.fraction!r}: must be a number in (0, 1)")
        if isinstance(self.k_max, bool) or not isinstance(self.k_max, (int, np.integer)) or self.k_max < 1:
            raise ValueError(f"BandSettings.k_max = {self.k_max!r}: must be an integer >= 1")
        if isinstance(self.size_floor, bool) or not isinstance(self.size_floor, (int, float)) \
                or not (math.isfinite(self.size_floor) and self.size_floor > 0):
            raise ValueError(f"BandSettings.size_floor = {self.size_floor!r}: must be a finite number > 0")


DEFAULT_BANDS = BandSettings()


@dataclass(frozen=True)
class Band:
    """A k-band: the record returns within ``width`` x its size after ``k`` revolutions."""

    k: int
    width: float


def band_widths(features: np.ndarray, settings: BandSettings = DEFAULT_BANDS) -> np.ndarray:
    """``w_k`` for k = 1 .. min(k_max, n // 2) of a finite feature record (n, m); see the module rule."""
    z = np.asarray(features, dtype=np.float64)
    if z.ndim != 2 or z.shape[0] < 2:
        raise ValueError(f"features has shape {z.shape}: must be (n, m) with n >= 2 revolutions")
    if not np.all(np.isfinite(z)):
        raise ValueError("features has non-finite values: a diverged record has no band")
    size = max(float(np.max(np.ptp(z, axis=0))), settings.size_floor)
    ks = range(1, min(settings.k_max, z.shape[0] // 2) + 1)
    return np.array([np.max(np.abs(z[k:] - z[:-k])) / size for k in ks])


def k_band(features: np.ndarray, classification: Classification,
           settings: BandSettings = DEFAULT_BANDS) -> Band | None:
    """The k-band of a quasi-periodic record, or None (not quasi-periodic, or no k within the band)."""
    if classification.code != Label.QUASI_PERIODIC:
        return None
    w = band_widths(features, settings)
    inside = np.flatnonzero(w <= settings.fraction)
    if inside.size == 0:
        return None
    k = int(inside[0]) + 1
    return Band(k, float(w[k - 1]))


def band_arrays(sections: np.ndarray, codes: np.ndarray,
                settings: BandSettings = DEFAULT_BANDS) -> tuple[np.ndarray, np.ndarray]:
    """(k, width) of the k-band of each quasi-periodic record of ``sections`` (..., R, 10).

    ``codes`` (...) are the records' label codes; k is 0 and the width NaN where there is no band.
    """
    k = np.zeros(codes.shape, np.int16)
    width = np.full(codes.shape, np.nan)
    for idx in zip(*np.nonzero(codes == Label.QUASI_PERIODIC)):
        w = band_widths(section_features(sections[idx]), settings)
        inside = np.flatnonzero(w <= settings.fraction)
        if inside.size:
            k[idx], width[idx] = inside[0] + 1, w[inside[0]]
    return k, width


def band_label(band: Band) -> str:
    """Text label of a k-band record, e.g. ``"2-band quasi-periodic"``."""
    return f"{band.k}-band quasi-periodic"
