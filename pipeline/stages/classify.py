"""The classification stage: label every stored point and write the labels back into the store.

Reads each cell's section, status and Lyapunov exponent from the store,
classifies it with :func:`rotorkernel.classify.classify_cell` under the study's
``classify`` settings and writes the :data:`pipeline.store.layout.LABEL_ARRAYS`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import zarr

from rotorkernel.bands import Band, band_arrays, band_label
from rotorkernel.classify import FLAG_MEANINGS, FLAG_VALUES, classify_cell, label_text

from ..store.layout import LABEL_ARRAYS, write_labels
from ..store.reads import StoreReads
from ..study.study import Study

#: The store's label array of each :class:`Labels` field, in the fields' order.
LABEL_FIELDS = {"label": "code", "period": "period", "creeping": "creeping", "spread": "spread",
                "recurrence": "recurrence", "band_k": "band_k", "band_width": "band_width"}


@dataclass(frozen=True)
class Labels:
    """Classification of every (zeta0, p, s) point, arrays (n_zeta0, n_p, n_s)."""

    code: np.ndarray
    period: np.ndarray
    creeping: np.ndarray
    spread: np.ndarray
    recurrence: np.ndarray
    band_k: np.ndarray
    band_width: np.ndarray

    def name(self, iz: int, ip: int, i_s: int) -> str:
        """Label of one point, e.g. ``period-2`` or ``2-band quasi-periodic``."""
        k = int(self.band_k[iz, ip, i_s])
        if k > 0:
            return band_label(Band(k, float(self.band_width[iz, ip, i_s])))
        return label_text(int(self.code[iz, ip, i_s]), int(self.period[iz, ip, i_s]))

    def text(self, iz: int, ip: int, i_s: int) -> str:
        """:meth:`name`, with `` (creeping)`` when still creeping."""
        return self.name(iz, ip, i_s) + (" (creeping)" if self.creeping[iz, ip, i_s] else "")


def classify_points(group: zarr.Group | StoreReads, study: Study) -> Labels:
    """Classify every point from its section, status and Lyapunov exponent; writes nothing."""
    section = np.asarray(group["section"][...])
    status = np.asarray(group["status"][...])
    lyap = np.asarray(group["lyapunov"][...])
    nz, np_, ns = status.shape
    out = {k: np.full((nz, np_, ns), fill, dtype=dt) for k, (dt, fill, _) in LABEL_ARRAYS.items()}
    settings, bands = study.classify.settings, study.classify.bands
    for iz in range(nz):
        for ip in range(np_):
            cell = classify_cell(section[iz, ip], lyap[iz, ip], status[iz, ip], settings)
            out["label"][iz, ip], out["period"][iz, ip] = cell.code, cell.period
            out["creeping"][iz, ip], out["spread"][iz, ip] = cell.creeping, cell.spread
            out["recurrence"][iz, ip] = cell.recurrence
            out["band_k"][iz, ip], out["band_width"][iz, ip] = band_arrays(section[iz, ip], cell.code, bands)
    return Labels(*(out[name] for name in LABEL_FIELDS))


def write_point_labels(group: zarr.Group, study: Study, labels: Labels) -> None:
    """Write ``labels`` into the store's :data:`pipeline.store.layout.LABEL_ARRAYS`."""
    settings, bands = study.classify.settings, study.classify.bands
    write_labels(group, {name: getattr(labels, field) for name, field in LABEL_FIELDS.items()},
                 {"flag_values": [int(v) for v in FLAG_VALUES], "flag_meanings": " ".join(FLAG_MEANINGS),
                  "classify_settings": asdict(settings), "band_fraction": bands.fraction})


def classify_store(group: zarr.Group, study: Study) -> Labels:
    """Classify every point (:func:`classify_points`) and write the labels back."""
    labels = classify_points(group, study)
    write_point_labels(group, study, labels)
    return labels
