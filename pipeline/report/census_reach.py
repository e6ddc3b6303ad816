"""The published periodic ranges read against the census's identified attractors.

For every published periodic interval of a readable cell, over its grid points inside the
table's window: at how many a stable periodic orbit (kind period-k, :mod:`rotorkernel.identify`)
is the upward sweep's own attractor, at how many one coexists with the run-up's attractor and is
reached only from other starts (the coast-down or the ensemble, with the ensemble's share), and
at how many no start reaches a stable orbit at all. Written as a section of ``compare.md`` and a
``census_reach`` list in ``compare.json``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from rotorkernel.kinds import KIND_ORBIT

from ..store.census import REACHED_BITS
from .compare import format_intervals, interval_mask


@dataclass(frozen=True)
class RangeReach:
    """One published periodic interval of one cell against the census.

    points : grid points of the interval inside the window. upward : of them, points where the
    run-up's attractor is a stable orbit. coexisting : points where a stable orbit is reached, but
    not by the run-up. unreached : points where no start reaches a stable orbit.
    share_min, share_max : the ensemble share of the stable orbits at the coexisting points (None if none).
    verdict : "run-up", "coexisting", "partly reached" or "no start".
    """

    zeta0: float
    p: float
    interval: tuple[float, float]
    points: int
    upward: int
    coexisting: int
    unreached: int
    share_min: float | None
    share_max: float | None
    verdict: str


def _verdict(upward: int, coexisting: int, unreached: int) -> str:
    if unreached == 0 and coexisting == 0:
        return "run-up"
    if unreached == 0:
        return "coexisting"
    if upward + coexisting > 0:
        return "partly reached"
    return "no start"


def range_reach(zeta0: float, p: float, s: np.ndarray, interval, window, kind: np.ndarray, reached: np.ndarray,
                share: np.ndarray, done: np.ndarray) -> RangeReach:
    """One interval of one cell (arrays over s, with slots last)."""
    at = interval_mask(s, [interval], window) & interval_mask(s, [window], window) & done
    orbit = kind == KIND_ORBIT
    up = np.any(orbit & ((reached & REACHED_BITS["up"]) > 0), axis=-1)
    anyone = np.any(orbit, axis=-1)
    co = at & anyone & ~up
    shares = np.where(orbit & ((reached & REACHED_BITS["up"]) == 0) & np.isfinite(share), share, 0.0).sum(axis=-1)[co]
    return RangeReach(float(zeta0), float(p), (float(interval[0]), float(interval[1])), int(at.sum()),
                      int(np.sum(at & up)), int(co.sum()), int(np.sum(at & ~anyone)),
                      float(shares.min()) if shares.size else None, float(shares.max()) if shares.size else None,
                      _verdict(int(np.sum(at & up)), int(co.sum()), int(np.sum(at & ~anyone))))


def reach_rows(study, data, published) -> list[RangeReach]:
    """Every published periodic interval of the study's readable cells (needs the census's attractors)."""
    s = np.array(study.s)
    rows = []
    for iz, ip, z, p, ref in published.study_cells(study.zeta0, study.p):
        for iv in ref or ():
            rows.append(range_reach(z, p, s, iv, published.s_window, data.attractor_kind[iz, ip],
                                    data.attractor_reached[iz, ip], data.attractor_share[iz, ip],
                                    data.n_attractors[iz, ip] >= 0))
    return rows


def reach_markdown(rows: list[RangeReach], decimals: int) -> str:
    """The section of ``compare.md``."""
    def share(r: RangeReach) -> str:
        if r.share_min is None:
            return "–"
        lo, hi = f"{100 * r.share_min:.0f} %", f"{100 * r.share_max:.0f} %"
        return lo if lo == hi else f"{lo} to {hi}"

    lines = ["", "## Published periodic ranges against the census's stable orbits", "",
             "Grid points of each published periodic interval: where the run-up's own attractor is a stable "
             "periodic orbit (Newton, multipliers inside the unit circle), where a stable orbit coexists and "
             "is reached only from other starts (coast-down or random starts; share of the random starts), "
             "and where no start reaches one.", "",
             "| ζ0 | p | published | points | run-up | coexisting | share | no start | verdict |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.zeta0:g} | {r.p:g} | {format_intervals([r.interval], decimals)} | {r.points} | "
                     f"{r.upward} | {r.coexisting} | {share(r)} | {r.unreached} | {r.verdict} |")
    return "\n".join(lines) + "\n"


def reach_json(rows: list[RangeReach]) -> list[dict]:
    return [asdict(r) | {"interval": list(r.interval)} for r in rows]
