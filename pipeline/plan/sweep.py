"""The task plan: a pure function of the study.

A cell is one (zeta0, p) pair; its s-grid is cut into segments of
``segment_points`` consecutive points. The segments of a cell form a chain
(segment k starts from the final state of segment k-1); different cells are
independent. Segment boundaries fall on the store's chunk boundaries along s,
so every task writes whole chunks of its own.
"""

from __future__ import annotations

from dataclasses import dataclass

from rotorkernel import ModelParams

from ..study.schema import Numerics
from ..study.study import Study


@dataclass(frozen=True)
class Cell:
    """One (zeta0, p) pair of the grid and its position in the store."""

    iz: int
    ip: int
    zeta0: float
    p: float


@dataclass(frozen=True)
class Segment:
    """s-points ``start`` <= i < ``stop`` of a cell's grid (segment number ``index``)."""

    index: int
    start: int
    stop: int

    @property
    def size(self) -> int:
        return self.stop - self.start


@dataclass(frozen=True)
class SegmentTask:
    """Everything a worker needs to compute one segment of one cell.

    ``restart_state`` is the study's initial state: a point restarts from it
    after its predecessor diverged. ``identity_hash`` names the computation, so
    a task never writes into a store made for another one.
    """

    cell: Cell
    segment: Segment
    s: tuple[float, ...]
    model: ModelParams
    numerics: Numerics
    restart_state: tuple[float, ...]
    identity_hash: str

    @property
    def name(self) -> str:
        """A stable task name: cell indices and segment number."""
        return f"z{self.cell.iz}-p{self.cell.ip}-seg{self.segment.index}"

    @property
    def steps(self) -> int:
        return self.segment.size * self.numerics.steps_per_point


@dataclass(frozen=True)
class Plan:
    """All tasks of a study, as one chain of segment tasks per cell."""

    cells: tuple[Cell, ...]
    segments: tuple[Segment, ...]
    chains: tuple[tuple[SegmentTask, ...], ...]

    @property
    def tasks(self) -> tuple[SegmentTask, ...]:
        return tuple(t for chain in self.chains for t in chain)

    @property
    def total_steps(self) -> int:
        return sum(t.steps for t in self.tasks)


def segments(n_points: int, segment_points: int) -> tuple[Segment, ...]:
    """Cut ``n_points`` s-points into consecutive segments of ``segment_points`` (the last may be shorter)."""
    if n_points < 1 or segment_points < 1:
        raise ValueError(f"n_points = {n_points}, segment_points = {segment_points}: both must be >= 1")
    return tuple(
        Segment(k, a, min(a + segment_points, n_points))
        for k, a in enumerate(range(0, n_points, segment_points))
    )


def cells(study: Study) -> tuple[Cell, ...]:
    """The grid's cells in store order (zeta0 outer, p inner)."""
    return tuple(Cell(iz, ip, z, p) for iz, z in enumerate(study.zeta0) for ip, p in enumerate(study.p))


def plan(study: Study) -> Plan:
    """The chains of segment tasks that compute ``study``."""
    segs = segments(len(study.s), study.segment_points)
    identity = study.identity_hash()
    chains = tuple(
        tuple(
            SegmentTask(cell, seg, study.s[seg.start:seg.stop], study.model.params, study.numerics,
                        study.initial_state, identity)
            for seg in segs
        )
        for cell in cells(study)
    )
    return Plan(cells(study), segs, chains)


@dataclass(frozen=True)
class Batching:
    """How many cells a sweep task advances together in SIMD lanes, and why."""

    size: int
    chains: int
    reason: str


def choose_batch(study: Study, workers: int, vector_width: int) -> Batching:
    """The batch of a sweep task: cells of one p (one lane kernel), one SIMD lane each.

    The largest batch that is at most the vector width (a wider batch costs a second
    register's work), at most the number of zeta0 (the cells of one p), and at most
    cells / workers, so that every worker still has a chain of its own (batch 1 when
    there are as many workers as cells). Results do not depend on it.
    """
    per_p = len(study.zeta0)
    n_cells = per_p * len(study.p)
    workers = max(int(workers), 1)
    by_workers = max(1, n_cells // workers)
    size = max(1, min(int(vector_width), per_p, by_workers))
    chains = len(study.p) * -(-per_p // size)
    bound = min((int(vector_width), f"the vector width ({vector_width} doubles)"),
                (per_p, f"the {per_p} zeta0 of one p"),
                (by_workers, f"{n_cells} cells / {workers} workers"), key=lambda x: x[0])[1]
    what = f"{size} cells of one p per task (SIMD lanes)" if size > 1 else "1 cell per task (the scalar kernel)"
    return Batching(size, chains, f"{what}, bounded by {bound}: {chains} chains")
