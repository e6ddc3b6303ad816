"""What ``rotorpipe cell`` shows of the census at one point: its attractors, as JSON and as a figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import zarr

from rotorkernel import NOT_RUN
from rotorkernel.attractors import SOURCES
from rotorkernel.bands import BandSettings, band_label, k_band
from rotorkernel.classify import Classification, label_text, section_features
from rotorkernel.kinds import KIND_ORBIT, KIND_TORUS, kind_name, rotation_number, wilson_interval

from .figures import census as cf
from ..store.census import GROUP, REACHED_BITS
from .figures.style import param_title, save_figure


def _reached(mask: int) -> list[str]:
    return [name for name in SOURCES if mask & REACHED_BITS[name]]


def _label(code: int, period: int, section: np.ndarray, size: float, lyap: float, bands: BandSettings) -> str:
    band = k_band(section_features(section), Classification(code, period, False, size, np.nan, lyap), bands)
    return band_label(band) if band is not None else label_text(code, period)


def _multipliers(g, iz: int, ip: int, i_s: int, k: int) -> list[list[float]] | None:
    """The orbit's multipliers as [re, im] pairs, largest modulus first (None unless a periodic orbit)."""
    mu = np.asarray(g["attractor_multipliers"][iz, ip, i_s, k])
    return [[float(re), float(im)] for re, im in mu] if np.all(np.isfinite(mu)) else None


def _rotation(g, at: tuple[int, int, int, int]) -> float | None:
    """A torus's rotation number from the stored multipliers of the unstable orbit it circles."""
    mu = np.asarray(g["attractor_multipliers"][at])
    return rotation_number(mu[:, 0] + 1j * mu[:, 1])


def _attractor(g, iz: int, ip: int, i_s: int, k: int, n_ensemble: int, bands: BandSettings) -> dict:
    """One attractor's entry of ``cell --json`` (docs/commands.md)."""
    at = (iz, ip, i_s, k)
    kind, code, record_period = int(g["attractor_kind"][at]), int(g["attractor_label"][at]), \
        int(g["attractor_period"][at])
    period = int(g["attractor_orbit_period"][at])
    lyap, size = float(g["attractor_lyapunov"][at]), float(g["attractor_size"][at])
    starts = int(g["attractor_starts"][at])
    section = np.asarray(g["attractor_section"][at])
    lo, hi = wilson_interval(starts, n_ensemble)
    return {"kind": kind_name(kind, period), "label": _label(code, record_period, section, size, lyap, bands),
            "period": period, "size": size, "share": starts / n_ensemble if n_ensemble > 0 else None,
            "share_interval": [lo, hi] if n_ensemble > 0 else None,
            "reached_by": _reached(int(g["attractor_reached"][at])),
            "multipliers": _multipliers(g, iz, ip, i_s, k) if kind == KIND_ORBIT else None,
            "rotation_number": _rotation(g, at) if kind == KIND_TORUS else None}


def point_attractors(group: zarr.Group, iz: int, ip: int, i_s: int, bands: BandSettings) -> list[dict] | None:
    """The attractors stored for one point (None if the store has no census there)."""
    if GROUP not in group:
        return None
    g = group[GROUP]
    n = int(g["n_attractors"][iz, ip, i_s])
    if n < 0:
        return None
    n_ensemble = int(np.sum(np.asarray(g["member_status"][iz, ip, i_s]) != NOT_RUN))
    return [_attractor(g, iz, ip, i_s, k, n_ensemble, bands) for k in range(n)]


def plot_attractors(group: zarr.Group, iz: int, ip: int, i_s: int, point: tuple[float, float, float],
                    attractors: list[dict], stem: Path) -> list[Path]:
    """Draw every attractor of one point in the section planes, coloured by kind; returns the files.

    The kinds are the identified ones (``attractors``' ``kind``); the legend
    gives each attractor's kind, share (with its interval where the record has ``share_interval``)
    and what reached it.
    """
    g = group[GROUP]
    n = len(attractors)
    sections = np.asarray(g["attractor_section"][iz, ip, i_s, :n])
    kinds = [a["kind"] for a in attractors]
    intervals = [a["share_interval"] for a in attractors] if all("share_interval" in a for a in attractors) else None
    z, p, s = point
    shares = [np.nan if a["share"] is None else a["share"] for a in attractors]
    reached = [", ".join(a["reached_by"]) for a in attractors]
    fig = cf.attractors_figure(sections, kinds, shares, reached, intervals,
                               title=f"Attractors at {param_title(zeta0=z, p=p, s=s)}")
    return save_figure(fig, stem)
