"""Sweep tasks that advance several cells together, one SIMD lane each.

A batch is up to ``batch`` cells whose pending segments are the same (on a fresh
or evenly resumed store: all of them), grouped by :func:`pipeline.plan.sweep.batches`:
cells of one p, and the cells left over from every closed-form p together. Its chain has a
task per segment; each task sweeps the segment for all its cells with
:func:`rotorkernel.lane_sweep.sweep_lanes` and writes every cell's segment as
:func:`pipeline.stages.sweep.run_segment` would, bitwise the same (the lanes
and the scalar kernel share one arithmetic). The batch's kernel time is shared
equally among its cells' stored ``kernel_seconds``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from rotorkernel import DIVERGED
from rotorkernel.lane_sweep import sweep_lanes

from ..plan.sweep import SegmentTask, batches
from ..store.layout import write_segment
from .base import After, Task
from .chain import Continuation, SegmentResult, continuation_after


@dataclass(frozen=True)
class BatchResult:
    """What a batch task reports: its cells' :class:`SegmentResult`, and their totals."""

    name: str
    segments: tuple[SegmentResult, ...]
    kernel_seconds: float
    steps: int
    n_points: int
    n_diverged: int


def batch_name(tasks: tuple[SegmentTask, ...]) -> str:
    """``z0+z1+z2-p1-seg3``: the cells' zeta0 indices, their p index and the segment; cells of
    different p are named each with its own, ``z4-p0+z4-p1-seg3``."""
    seg = f"seg{tasks[0].segment.index}"
    if len({t.cell.ip for t in tasks}) > 1:
        return "+".join(f"z{t.cell.iz}-p{t.cell.ip}" for t in tasks) + f"-{seg}"
    zs = "+".join(f"z{t.cell.iz}" for t in tasks)
    return f"{zs}-p{tasks[0].cell.ip}-{seg}"


def compute_batch(tasks: tuple[SegmentTask, ...], starts: tuple[Continuation, ...]):
    """Sweep the segment of every cell of ``tasks`` in lanes; returns (results, kernel seconds)."""
    t0, n = time.perf_counter(), tasks[0].numerics
    results = sweep_lanes(np.array([c.state for c in starts]), tasks[0].s, [t.cell.zeta0 for t in tasks],
                          [t.cell.p for t in tasks], tasks[0].model, steps_per_rev=n.steps_per_rev,
                          transient_revs=n.transient_revs, record_revs=n.record_revs, lyapunov=n.lyapunov,
                          restart_states=np.array([t.restart_state for t in tasks]),
                          restarted=[c.follows_divergence for c in starts],
                          max_steps_per_rev=n.max_steps_per_rev, tolerance=n.tolerance,
                          after_divergence=n.after_divergence)
    return results, time.perf_counter() - t0


def run_batch(store: str, tasks: tuple[SegmentTask, ...], start) -> BatchResult:
    """Compute and store one segment of every cell of ``tasks``. ``start``: the previous
    batch task's :class:`BatchResult`, or one :class:`Continuation` per cell."""
    begin = tuple(r.end for r in start.segments) if isinstance(start, BatchResult) else tuple(start)
    results, seconds = compute_batch(tasks, begin)
    share = seconds / len(tasks)
    segments = []
    for task, result in zip(tasks, results):
        write_segment(store, task, result, share)
        end = continuation_after(task.numerics, task.restart_state, result.status[-1], result.start_state[-1],
                                 result.final_state[-1])
        segments.append(SegmentResult(task.name, end, share, result.steps, task.segment.size,
                                      int(np.sum(result.status == DIVERGED))))
    return BatchResult(batch_name(tasks), tuple(segments), seconds, sum(s.steps for s in segments),
                       sum(s.n_points for s in segments), sum(s.n_diverged for s in segments))


def group_chains(chains, batch: int):
    """The pending per-cell ``chains`` ((tasks, start) pairs) as batches of <= ``batch`` cells with the
    same pending segments (:func:`pipeline.plan.sweep.batches`), in plan order: a list of (tasks per
    cell, starts)."""
    by_segments: dict[tuple, list] = {}
    for tasks, start in chains:
        by_segments.setdefault(tuple(t.segment.index for t in tasks), []).append((tasks, start))
    out = []
    for members in by_segments.values():
        for part in batches([m[0][0].cell.p for m in members], batch):
            out.append((tuple(members[i][0] for i in part), tuple(members[i][1] for i in part)))
    return out


def describe_batch(tasks: tuple[SegmentTask, ...]) -> str:
    """A batch task in words: its name, cells and s-range."""
    first = tasks[0]
    span = f"s = {first.s[0]:g} to {first.s[-1]:g}"
    if len({t.cell.p for t in tasks}) > 1:
        cells = ", ".join(f"({t.cell.zeta0:g}, {t.cell.p:g})" for t in tasks)
        return f"{batch_name(tasks)} ((zeta0, p) = {cells}, {span})"
    zetas = ", ".join(f"{t.cell.zeta0:g}" for t in tasks)
    return f"{batch_name(tasks)} (zeta0 = {zetas}, p = {first.cell.p:g}, {span})"


def batch_tasks(store, chains, batch: int) -> list[Task]:
    """The tasks of the pending ``chains`` in batches of <= ``batch`` cells, one chain per batch."""
    out = []
    for cell_tasks, starts in group_chains(chains, batch):
        prev: object = starts
        for k in range(len(cell_tasks[0])):
            tasks = tuple(t[k] for t in cell_tasks)
            out.append(Task(f"segment-{batch_name(tasks)}", run_batch, (str(store), tasks, prev),
                            describe_batch(tasks), len(cell_tasks[0]) - k))
            prev = After(out[-1].key)
    return out
