"""What ``rotorpipe cell`` shows of the census at one point: its attractors, as JSON and as a figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import zarr

from rotorkernel.attractors import SOURCES
from rotorkernel.bands import BandSettings, band_label, k_band
from rotorkernel.classify import Classification, label_text, section_features

from .attractor_kinds import kinds_of
from .figures import census as cf
from ..store.census import GROUP, REACHED_BITS
from .figures.style import param_title, save_figure


def _reached(mask: int) -> list[str]:
    return [name for name in SOURCES if mask & REACHED_BITS[name]]


def _label(code: int, period: int, section: np.ndarray, size: float, lyap: float, bands: BandSettings) -> str:
    band = k_band(section_features(section), Classification(code, period, False, size, np.nan, lyap), bands)
    return band_label(band) if band is not None else label_text(code, period)


def point_attractors(group: zarr.Group, iz: int, ip: int, i_s: int, bands: BandSettings) -> list[dict] | None:
    """The attractors stored for one point (None if the store has no census there)."""
    if GROUP not in group:
        return None
    g = group[GROUP]
    n = int(g["n_attractors"][iz, ip, i_s])
    if n < 0:
        return None
    out = []
    for k in range(n):
        code, period = int(g["attractor_label"][iz, ip, i_s, k]), int(g["attractor_period"][iz, ip, i_s, k])
        lyap, size = float(g["attractor_lyapunov"][iz, ip, i_s, k]), float(g["attractor_size"][iz, ip, i_s, k])
        share = float(g["attractor_share"][iz, ip, i_s, k])
        section = np.asarray(g["attractor_section"][iz, ip, i_s, k])
        out.append({"label": _label(code, period, section, size, lyap, bands), "period": period,
                    "share": share if np.isfinite(share) else None,
                    "reached_by": _reached(int(g["attractor_reached"][iz, ip, i_s, k])),
                    "lyapunov": lyap if np.isfinite(lyap) else None, "size": size})
    return out


def plot_attractors(group: zarr.Group, iz: int, ip: int, i_s: int, point: tuple[float, float, float],
                    attractors: list[dict], stem: Path) -> list[Path]:
    """Draw every attractor of one point in the section planes, coloured by kind; returns the files.

    The kinds are the stored ones (:func:`pipeline.report.attractor_kinds.stored_kinds`); the legend
    gives each attractor's kind, share (with its interval where the record has ``share_interval``)
    and what reached it.
    """
    g = group[GROUP]
    n = len(attractors)
    sections = np.asarray(g["attractor_section"][iz, ip, i_s, :n])
    kinds = kinds_of(np.asarray(g["attractor_label"][iz, ip, i_s, :n]),
                     np.asarray(g["attractor_period"][iz, ip, i_s, :n]))
    intervals = [a["share_interval"] for a in attractors] if all("share_interval" in a for a in attractors) else None
    z, p, s = point
    shares = [np.nan if a["share"] is None else a["share"] for a in attractors]
    reached = [", ".join(a["reached_by"]) for a in attractors]
    fig = cf.attractors_figure(sections, list(kinds), shares, reached, intervals,
                               title=f"Attractors at {param_title(zeta0=z, p=p, s=s)}")
    return save_figure(fig, stem)
