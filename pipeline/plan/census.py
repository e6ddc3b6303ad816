"""The census task plan: per cell a downward chain and one ensemble task per segment (see :mod:`pipeline.study.census`)."""

from __future__ import annotations

from dataclasses import dataclass

from ..study.census import Census
from .sweep import Cell, Segment, cells, segments


@dataclass(frozen=True)
class DownTask:
    """One segment of a cell's downward chain: the points ``s`` in descending order."""

    cell: Cell
    segment: Segment
    s: tuple[float, ...]

    @property
    def name(self) -> str:
        return f"z{self.cell.iz}-p{self.cell.ip}-down{self.segment.index}"


@dataclass(frozen=True)
class EnsembleTask:
    """The ensemble and the attractor grouping of one segment of a cell."""

    cell: Cell
    segment: Segment
    s: tuple[float, ...]

    @property
    def name(self) -> str:
        return f"z{self.cell.iz}-p{self.cell.ip}-ens{self.segment.index}"


@dataclass(frozen=True)
class CensusPlan:
    """Per cell, its downward chain (top segment first) and its ensemble tasks (one per segment)."""

    down_chains: tuple[tuple[DownTask, ...], ...]
    ensembles: tuple[tuple[EnsembleTask, ...], ...]

    @property
    def n_tasks(self) -> int:
        return sum(len(c) for c in self.down_chains) + sum(len(c) for c in self.ensembles)


def census_plan(study, census: Census) -> CensusPlan:
    """The census tasks of ``study``; cells in the order of :func:`pipeline.plan.sweep.cells`."""
    segs = segments(len(study.s), study.segment_points)
    down, ens = [], []
    for cell in cells(study):
        if census.down:
            down.append(tuple(DownTask(cell, g, tuple(study.s[g.start:g.stop][::-1])) for g in reversed(segs)))
        else:
            down.append(())
        if census.ensemble_size > 0:
            ens.append(tuple(EnsembleTask(cell, g, tuple(study.s[g.start:g.stop])) for g in segs))
        else:
            ens.append(())
    return CensusPlan(tuple(down), tuple(ens))


def census_steps(study, census: Census) -> int:
    """RK4 steps of the census (extensions of periodic records excluded: they depend on the data)."""
    per_point = study.numerics.steps_per_point
    sweeps = int(census.down) + census.ensemble_size
    return study.n_points * per_point * sweeps
