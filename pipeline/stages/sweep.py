"""The segment task: a plain function run by a dask worker (or in-process).

It knows nothing of dask: it integrates one segment with the kernel, writes
the segment's chunks and done flag to the store, and reports where the chain
continues. Running it twice writes the same bytes (idempotent), so a retry
after a lost worker is harmless.
"""

from __future__ import annotations

import time

import numpy as np

from rotorkernel import DIVERGED, ModelParams, SweepResult, sweep

from ..plan.sweep import SegmentTask
from .chain import Continuation, SegmentResult, continuation_after
from ..store.layout import write_segment
from ..study.schema import Numerics


def sweep_points(model: ModelParams, numerics: Numerics, start: Continuation, s, zeta0: float, p: float,
                 restart_state: tuple[float, ...]) -> SweepResult:
    """``rotorkernel.sweep`` of the points ``s`` from ``start`` with a study's model and numerics."""
    n = numerics
    return sweep(np.array(start.state), s, zeta0, p, model, steps_per_rev=n.steps_per_rev,
                 transient_revs=n.transient_revs, record_revs=n.record_revs, lyapunov=n.lyapunov,
                 restart_state=np.array(restart_state), restarted=start.follows_divergence,
                 max_steps_per_rev=n.max_steps_per_rev, tolerance=n.tolerance,
                 after_divergence=n.after_divergence)


def compute_segment(task: SegmentTask, start: Continuation) -> tuple[SweepResult, float]:
    """Integrate ``task`` from ``start``; returns (SweepResult, kernel seconds)."""
    t0 = time.perf_counter()
    result = sweep_points(task.model, task.numerics, start, task.s, task.cell.zeta0, task.cell.p,
                          task.restart_state)
    return result, time.perf_counter() - t0


def run_segment(store: str, task: SegmentTask, start: Continuation | SegmentResult) -> SegmentResult:
    """Compute and store one segment. ``start`` may be the previous task's result."""
    begin = start.end if isinstance(start, SegmentResult) else start
    result, seconds = compute_segment(task, begin)
    write_segment(store, task, result, seconds)
    end = continuation_after(task.numerics, task.restart_state, result.status[-1], result.start_state[-1],
                             result.final_state[-1])
    return SegmentResult(task.name, end, seconds, result.steps,
                         task.segment.size, int(np.sum(result.status == DIVERGED)))
