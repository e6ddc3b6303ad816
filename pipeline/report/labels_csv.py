"""``labels.csv``: one row per (zeta0, p, s) point with its status, label, period, Lyapunov exponent
and the numerics it used (steps per revolution, error estimate in clearance units, refined 0/1)."""

from __future__ import annotations

import csv
import io

import numpy as np

from rotorkernel.status import STATUS_NAMES

from ..stages.classify import Labels
from ..study.study import Study
from .table import grid_decimals

#: Columns of labels.csv, in order.
COLUMNS = ("zeta0", "p", "s", "status", "label", "period", "creeping", "lyapunov", "steps_per_rev",
           "error_estimate", "refined")


def _number(x: float) -> str:
    return "" if np.isnan(x) else f"{x:.6g}"


def labels_csv(study: Study, status: np.ndarray, lyap: np.ndarray, labels: Labels, steps_per_rev: np.ndarray,
               error_estimate: np.ndarray, refined: np.ndarray) -> str:
    """The text of labels.csv (s with the grid's decimals, lambda and the error with 6 significant digits;
    an empty field where a value is NaN, ``inf`` where the error check diverged)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    d = grid_decimals(np.array(study.s))
    for iz, z in enumerate(study.zeta0):
        for ip, p in enumerate(study.p):
            for i, s in enumerate(study.s):
                lam = lyap[iz, ip, i]
                w.writerow([f"{z:g}", f"{p:g}", f"{s:.{d}f}", STATUS_NAMES[int(status[iz, ip, i])],
                            labels.name(iz, ip, i),
                            int(labels.period[iz, ip, i]), int(labels.creeping[iz, ip, i]),
                            "" if not np.isfinite(lam) else f"{lam:.6g}",
                            int(steps_per_rev[iz, ip, i]), _number(error_estimate[iz, ip, i]),
                            int(refined[iz, ip, i])])
    return buf.getvalue()
