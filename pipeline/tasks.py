"""The segment task: a plain function run by a dask worker (or in-process).

It knows nothing of dask: it integrates one segment with the kernel, writes
the segment's chunks and done flag to the store, and reports where the chain
continues. Running it twice writes the same bytes (idempotent), so a retry
after a lost worker is harmless.
"""

from __future__ import annotations

import time

import numpy as np

from rotorkernel import DIVERGED, sweep

from .plan import SegmentTask
from .store import SegmentResult, SegmentStart, write_segment


def compute_segment(task: SegmentTask, start: SegmentStart):
    """Integrate ``task`` from ``start``; returns (SweepResult, kernel seconds)."""
    n = task.numerics
    t0 = time.perf_counter()
    result = sweep(np.array(start.state), task.s, task.cell.zeta0, task.cell.p, task.model,
                   steps_per_rev=n.steps_per_rev, transient_revs=n.transient_revs,
                   record_revs=n.record_revs, lyapunov=n.lyapunov,
                   restart_state=np.array(task.restart_state), restarted=start.restarted)
    return result, time.perf_counter() - t0


def next_start(task: SegmentTask, result) -> SegmentStart:
    """Where the next segment of the chain starts, given this segment's result."""
    if int(result.status[-1]) == DIVERGED:
        return SegmentStart(task.restart_state, True)
    return SegmentStart(tuple(float(x) for x in result.final_state[-1]), False)


def run_segment(store: str, task: SegmentTask, start: SegmentStart | SegmentResult) -> SegmentResult:
    """Compute and store one segment. ``start`` may be the previous task's result."""
    begin = start.end if isinstance(start, SegmentResult) else start
    result, seconds = compute_segment(task, begin)
    write_segment(store, task, result, seconds)
    return SegmentResult(task.name, next_start(task, result), seconds, result.steps,
                         task.segment.size, int(np.sum(result.status == DIVERGED)))
