"""Journal position and oil-film force, vectorised over rows of states."""

from __future__ import annotations

import numpy as np

from .params import IEPS, IPHI, IX0, IX2, IY0, IY2, N_STATE


def _rows(states) -> np.ndarray:
    a = np.asarray(states, dtype=np.float64)
    if a.shape[-1] != N_STATE:
        raise ValueError(f"states has shape {a.shape}: the last axis must hold the {N_STATE} state variables")
    return a


def journal_position(states) -> np.ndarray:
    """Journal centre (x1, y1) / clearance: x1 = x0 + eps sin(phi), y1 = y0 - eps cos(phi).

    ``states`` (..., 10) -> (..., 2).
    """
    a = _rows(states)
    x1 = a[..., IX0] + a[..., IEPS] * np.sin(a[..., IPHI])
    y1 = a[..., IY0] - a[..., IEPS] * np.cos(a[..., IPHI])
    return np.stack([x1, y1], axis=-1)


def bearing_force(states) -> np.ndarray:
    """Oil-film force on one journal, in units of k2 * clearance: ((x1 - x2)/2, (y1 - y2)/2).

    Each journal carries half the shaft force; at rest f_y = Pr/2 (half the rotor
    weight). ``states`` (..., 10) -> (..., 2).
    """
    a = _rows(states)
    j = journal_position(a)
    return 0.5 * (j - np.stack([a[..., IX2], a[..., IY2]], axis=-1))
