"""Table 1 in layers, and the per-point evidence the comparison explains differences with.

Layers (each a periodic mask over ``(zeta0, p, s)``):

- ``upward, strict``: today's Table 1, the upward sweep's label is periodic (strict 0.1 % rule);
- ``coast-down, strict``: the downward sweep's label is periodic;
- ``any start, stable orbit``: at least one attractor found at the point (any start) is a stable
  periodic orbit (the census's identification, :mod:`rotorkernel.identify`: ``attractor_label`` as
  :func:`pipeline.report.census.identified_codes` gives it);
- ``upward, periodic or k-band``: the upward record is periodic or a k-band quasi-periodic torus
  (what a bifurcation diagram of the upward sweep shows as k dots).
"""

from __future__ import annotations

import numpy as np

from rotorkernel.classify import Label

from .compare import CellEvidence

STRICT = "upward, strict"
DOWN = "coast-down, strict"
ANY = "any start, stable orbit"
BAND = "upward, periodic or k-band"
#: Layer names in the order tables are written.
LAYERS = (STRICT, DOWN, ANY, BAND)
#: Label codes of attractors that are not periodic (diverged and not computed are no attractor).
NONPERIODIC_CODES = (Label.UNDETERMINED, Label.QUASI_PERIODIC, Label.CHAOTIC, Label.NONPERIODIC)


def layer_masks(up_code: np.ndarray, band_k: np.ndarray, down_code: np.ndarray | None = None,
                attractor_label: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The periodic masks of the layers the data allow (``down`` / ``any`` need a census)."""
    masks = {STRICT: up_code == Label.PERIODIC}
    if down_code is not None:
        masks[DOWN] = down_code == Label.PERIODIC
    if attractor_label is not None:
        masks[ANY] = np.any(attractor_label == Label.PERIODIC, axis=-1)
    masks[BAND] = (up_code == Label.PERIODIC) | (band_k > 0)
    return masks


def _share(labels: np.ndarray, shares: np.ndarray, codes) -> np.ndarray:
    hit = np.isin(labels, codes)
    return np.where(np.isfinite(shares) & hit, shares, 0.0).sum(axis=-1)


def cell_evidence(s: np.ndarray, inside: np.ndarray, published: np.ndarray, up_code: np.ndarray,
                  band_k: np.ndarray, band_width: np.ndarray, down_code: np.ndarray | None,
                  attractor_label: np.ndarray | None, attractor_share: np.ndarray | None,
                  refined: np.ndarray) -> CellEvidence:
    """The evidence of one cell at its grid points ``inside`` the window (arrays over s of that cell)."""
    n = int(np.count_nonzero(inside))
    nan = np.full(n, np.nan)
    if attractor_label is not None:
        periodic = _share(attractor_label[inside], attractor_share[inside], (Label.PERIODIC,))
        nonperiodic = _share(attractor_label[inside], attractor_share[inside], NONPERIODIC_CODES)
    else:
        periodic, nonperiodic = nan, nan
    down = down_code[inside] if down_code is not None else np.full(n, -1)
    return CellEvidence(
        s=np.asarray(s)[inside], published=np.asarray(published)[inside], strict=up_code[inside] == Label.PERIODIC,
        periodic_share=periodic, nonperiodic_share=nonperiodic,
        down_periodic=down == Label.PERIODIC, down_nonperiodic=np.isin(down, NONPERIODIC_CODES),
        band_k=band_k[inside], band_width=band_width[inside], refined=np.asarray(refined)[inside],
        census=down_code is not None or attractor_label is not None)
