"""The note under Table 1 (table1.md and index.html): what the numerics did at each point.

Three lists, each one line per cell and left out when empty:

- points that really diverged (at every step count of refinement): not
  periodic, so they end Table 1's intervals;
- points kept with an error estimate above the tolerance (unconverged: the
  largest step count did not pass the error check);
- points refined beyond the study's steps_per_rev, with the step counts used.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from rotorkernel.status import DIVERGED, NOT_RUN

from ..study.study import Study
from .table import grid_decimals


def _cells(study: Study, mask: np.ndarray, describe) -> list[str]:
    """One line per cell with any point in ``mask`` (zeta0, p, s): "zeta0 = ..., p = ...: describe(idx)"."""
    lines = []
    for iz, z in enumerate(study.zeta0):
        for ip, v in enumerate(study.p):
            idx = np.flatnonzero(mask[iz, ip])
            if idx.size:
                lines.append(f"- zeta0 = {z:g}, p = {v:g}: {describe(iz, ip, idx)}")
    return lines


def numerics_note(study: Study, status: np.ndarray, steps_per_rev: np.ndarray,
                  error_estimate: np.ndarray) -> str:
    """The note's text ("" when every point is valid, converged and at the base step count)."""
    s = np.array(study.s)
    d = grid_decimals(s)
    tol = study.numerics.tolerance
    valid = (status != DIVERGED) & (status != NOT_RUN)

    def s_list(iz, ip, idx):
        return "s = " + ", ".join(f"{s[i]:.{d}f}" for i in idx)

    def steps(iz, ip, idx):
        counts = Counter(int(n) for n in steps_per_rev[iz, ip, idx])
        used = ", ".join(f"{counts[n]} at {n}" for n in sorted(counts))
        return f"{idx.size} points ({used} steps per revolution): {s_list(iz, ip, idx)}"

    parts = []
    diverged = _cells(study, status == DIVERGED, s_list)
    if diverged:
        parts.append("Diverged points (eps left (0, 1), the oil-film model's domain, at every step count up to "
                     f"{study.numerics.max_steps_per_rev} per revolution; not periodic, so they end intervals):\n"
                     + "\n".join(diverged))
    unconverged = _cells(study, valid & ~(error_estimate <= tol), s_list)
    if unconverged:
        parts.append(f"Unconverged points (error estimate above the tolerance {tol:g} at "
                     f"{study.numerics.max_steps_per_rev} steps per revolution):\n" + "\n".join(unconverged))
    refined = _cells(study, valid & (steps_per_rev > study.numerics.steps_per_rev), steps)
    if refined:
        parts.append(f"Refined points (more than {study.numerics.steps_per_rev} steps per revolution "
                     "were needed to pass the error check):\n" + "\n".join(refined))
    return "".join(part + "\n\n" for part in parts).rstrip("\n") + "\n" if parts else ""
