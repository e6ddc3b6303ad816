"""The published Table 1 a study may name (``report.published``): reading it and its JSON form.

Part of the study (it enters the canonical form); the comparison itself is the report's
(:mod:`pipeline.report.compare`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from .grid import EDGE_RTOL, Interval


@dataclass(frozen=True)
class PublishedTable:
    """The published Table 1: per (zeta0, p) its periodic intervals, None where unreadable."""

    source: str
    s_window: tuple[float, float]
    zeta0: tuple[float, ...]
    p: tuple[float, ...]
    intervals: tuple[tuple[tuple[Interval, ...] | None, ...], ...]

    def cell(self, zeta0: float, p: float) -> tuple[Interval, ...] | None:
        """Intervals of cell (zeta0, p); KeyError if the table has no such cell."""
        i = _index(self.zeta0, zeta0, "zeta0")
        j = _index(self.p, p, "p")
        return self.intervals[i][j]

    def study_cells(self, zeta0s, ps):
        """(i_zeta0, i_p, zeta0, p, intervals) of every cell of the grid ``zeta0s`` x ``ps`` that this
        table has (intervals None where the published cell is unreadable), in grid order."""
        for iz, z in enumerate(zeta0s):
            for ip, p in enumerate(ps):
                try:
                    ref = self.cell(z, p)
                except KeyError:
                    continue
                yield iz, ip, z, p, ref


def _index(values: tuple[float, ...], value: float, name: str) -> int:
    for i, v in enumerate(values):
        if math.isclose(v, value, rel_tol=EDGE_RTOL, abs_tol=EDGE_RTOL):
            return i
    raise KeyError(f"{name} = {value:g} is not in the published table ({', '.join(f'{v:g}' for v in values)})")


def published_from_data(raw: dict) -> PublishedTable:
    """The published table from its JSON data (``jobs/paper-table1.json``); ValueError naming what is wrong."""
    try:
        zeta0 = tuple(float(z) for z in raw["zeta0"])
        p = tuple(float(v) for v in raw["p"])
        rows = raw["intervals"]
        if len(rows) != len(zeta0) or any(len(r) != len(p) for r in rows):
            raise ValueError(f"intervals must be {len(zeta0)} x {len(p)} like zeta0 x p")
        cells = tuple(tuple(None if c is None else tuple((float(a), float(b)) for a, b in c) for c in r)
                      for r in rows)
        lo, hi = (float(x) for x in raw["s_window"])
        return PublishedTable(str(raw["source"]), (lo, hi), zeta0, p, cells)
    except (KeyError, TypeError) as exc:
        raise ValueError(f"missing or malformed {exc}: needs source, s_window, zeta0, p and intervals") from None


def load_published(path: Path) -> PublishedTable:
    """Read the published table from a JSON file; ValueError (or OSError) naming what is wrong."""
    return published_from_data(json.loads(Path(path).read_text(encoding="utf-8")))


def published_data(table: PublishedTable) -> dict:
    """The table as JSON data (what a study's canonical form records)."""
    return {"source": table.source, "s_window": list(table.s_window), "zeta0": list(table.zeta0),
            "p": list(table.p), "intervals": [[None if c is None else [list(iv) for iv in c] for c in row]
                                              for row in table.intervals]}
