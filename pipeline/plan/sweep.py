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
from rotorkernel.model import mixable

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


def batches(cell_p, size: int) -> tuple[tuple[int, ...], ...]:
    """The cells (indices into ``cell_p``, each cell's p) grouped into sweep tasks of <= ``size``.

    The cells of one p fill whole batches first; the cells left over from every p with a closed
    form (0.5, 1, 2, 3: one mixed lane kernel serves them, with each lane's own bits) then share
    batches, in the order given; those left over from any other p form a batch of that p. So a
    register is not spent on the one cell a p leaves over when another p leaves some too.
    """
    by_p: dict[float, list[int]] = {}
    for i, p in enumerate(cell_p):
        by_p.setdefault(float(p), []).append(i)
    out, rest = [], []
    for p, members in by_p.items():
        full = len(members) - len(members) % size
        out.extend(tuple(members[a:a + size]) for a in range(0, full, size))
        if full < len(members):
            if mixable(p):
                rest.extend(members[full:])
            else:
                out.append(tuple(members[full:]))
    out.extend(tuple(rest[a:a + size]) for a in range(0, len(rest), size))
    return tuple(out)


def choose_batch(study: Study, workers: int, vector_width: int) -> Batching:
    """The batch of a sweep task: up to ``size`` cells, one SIMD lane each (:func:`batches`).

    The largest batch that is at most the vector width (a wider batch costs a second
    register's work), at most the cells a batch can hold (the zeta0 of one p, or all the cells
    when every p has a closed form and the leftovers of each p share a batch), and at most
    cells / workers, so that every worker still has a chain of its own (batch 1 when
    there are as many workers as cells). Results do not depend on it.
    """
    per_p = len(study.zeta0)
    n_cells = per_p * len(study.p)
    mixed = len(study.p) > 1 and all(mixable(p) for p in study.p)
    workers = max(int(workers), 1)
    by_workers = max(1, n_cells // workers)
    holds = (n_cells, f"the {n_cells} cells") if mixed else (per_p, f"the {per_p} zeta0 of one p")
    size = max(1, min(int(vector_width), holds[0], by_workers))
    cell_p = [p for p in study.p for _ in study.zeta0]
    groups = batches(cell_p, size)
    n_mixed = sum(len({cell_p[i] for i in g}) > 1 for g in groups)
    bound = min((int(vector_width), f"the vector width ({vector_width} doubles)"), holds,
                (by_workers, f"{n_cells} cells / {workers} workers"), key=lambda x: x[0])[1]
    if size == 1:
        what = "1 cell per task (the scalar kernel)"
    elif n_mixed:
        what = (f"{size} cells per task (SIMD lanes; cells of one p, and those left over from every p "
                f"together in {n_mixed} of the chains)")
    else:
        what = f"{size} cells of one p per task (SIMD lanes)"
    return Batching(size, len(groups), f"{what}, bounded by {bound}: {len(groups)} chains")
