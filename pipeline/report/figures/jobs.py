"""A figure of the catalogue as a picklable job, and what a process draws it from.

A :class:`FigureJob` names a module-level drawing function and its plain arguments; any process
runs it with :func:`draw_job` on a :class:`FigureData` of the store (opened read-only by path) and
gets the figure's caption and its PNG and SVG bytes, the bytes a serial report writes. Nothing
here writes a file: the report writes the bytes once the store is verified.

Figures read the sweep's, detail, orbits and census arrays, which the report never rewrites; while
they are drawn the report writes only the label arrays and the root document (which zarr
replaces atomically), so a worker reading the store meanwhile reads what was there before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...stages.classify import Labels
from ...store.detail import detail_trajectory
from ...store.layout import open_store
from ...store.reads import StoreReads
from ...study.study import Study
from ..orbit_data import CellOrbits, cell_orbits
from .style import figure_bytes


@dataclass
class FigureData:
    """The store as figures read it, in one process: each array decoded once (:class:`StoreReads`),
    each cell's orbits gathered once, the census data collected once."""

    store: Path
    _reads: StoreReads | None = None
    _orbits: dict[tuple[int, int], CellOrbits | None] = field(default_factory=dict)
    _memo: dict[str, Any] = field(default_factory=dict)

    @property
    def reads(self) -> StoreReads:
        if self._reads is None:
            self._reads = StoreReads(open_store(self.store, mode="r"))
        return self._reads

    def array(self, name: str) -> np.ndarray:
        """The whole array ``name`` (read once)."""
        return self.reads[name]

    def orbits(self, iz: int, ip: int) -> CellOrbits | None:
        """The stored orbits of cell (iz, ip) (:func:`pipeline.report.orbit_data.cell_orbits`)."""
        if (iz, ip) not in self._orbits:
            self._orbits[(iz, ip)] = cell_orbits(self.reads, iz, ip)
        return self._orbits[(iz, ip)]

    def detail(self, row: int) -> np.ndarray:
        """Row ``row`` of the detail trajectories (each figure reads its own row)."""
        return detail_trajectory(self.reads.group, row)

    def memo(self, key: str, compute: Callable[[], Any]) -> Any:
        """``compute()``, once per process for ``key``."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]


@dataclass(frozen=True)
class FigureJob:
    """One figure: ``draw(data, study, labels, *args)`` returns (figure, caption), or None where the
    store has nothing to draw (a census figure of a census not run). ``draw`` is a module-level
    function and ``args`` plain values, so the job pickles."""

    draw: Callable
    args: tuple = ()


@dataclass(frozen=True)
class Drawn:
    """A drawn figure: its caption and its file contents."""

    caption: str
    png: bytes
    svg: bytes


def draw_job(job: FigureJob, data: FigureData, study: Study, labels: Labels) -> Drawn | None:
    """Draw ``job`` and render it to PNG and SVG bytes (:func:`pipeline.report.figures.style.figure_bytes`)."""
    made = job.draw(data, study, labels, *job.args)
    if made is None:
        return None
    fig, caption = made
    return Drawn(caption, *figure_bytes(fig))
