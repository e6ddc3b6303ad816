"""The upward sweep as a stage: its pending chains, its segment task, its estimate and statistics.

The segment task is a plain function run by a dask worker (or in-process).

It knows nothing of dask: it integrates one segment with the kernel, writes
the segment's chunks and done flag to the store, and reports where the chain
continues. Running it twice writes the same bytes (idempotent), so a retry
after a lost worker is harmless.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rotorkernel import DIVERGED, ModelParams, SweepResult, sweep
from rotorkernel.integrate import LYAPUNOV_WARMUP_REVS
from rotorkernel.lanes import vector_width

from ..plan.scaling import scaling_prediction
from ..plan.sweep import Batching, SegmentTask, choose_batch, plan
from ..store.layout import SWEEP_SEGMENTS, open_store, write_segment
from ..study.schema import Numerics
from .base import After, Pending, PlanRows, Task
from .chain import Continuation, SegmentResult, continuation_after, pending_chains
from .sweep_batch import batch_tasks, group_chains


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


def estimated_seconds(study, steps: int, ns_per_step: float, workers: int) -> float:
    """Wall-time estimate of ``steps`` sweep steps: the Lyapunov companion included, perfect scaling."""
    n = study.numerics
    companion = (n.record_revs + min(LYAPUNOV_WARMUP_REVS, n.transient_revs)) if n.lyapunov else 0
    factor = 1.0 + companion / (n.transient_revs + n.record_revs)
    return steps * factor * ns_per_step * 1e-9 / max(workers, 1)


#: A sweep task of a batch of cells in SIMD lanes (at most a register's width) costs about this
#: many times one cell's task on the scalar kernel: a register of 8 lanes takes 8 x 19 ns per step
#: against the scalar kernel's 125 ns with AVX-512, 4 x 30 against 118 ns with AVX2 code
#: (docs/numerics.md, "Speed"); the estimate ignores refinement, as for the scalar kernel.
LANE_TASK_COST = 1.2


def chain_costs(study, chains, ns_per_step: float, batch: int) -> tuple[tuple[float, ...], ...]:
    """Estimated seconds of every task of the per-cell ``chains`` (tuples of segment tasks) when
    ``batch`` cells of one p share a task (:func:`pipeline.stages.sweep_batch.group_chains`)."""
    def one(task):
        return estimated_seconds(study, task.steps, ns_per_step, 1)

    if batch == 1:
        return tuple(tuple(one(t) for t in chain) for chain in chains)
    groups = group_chains([(chain, None) for chain in chains], batch)
    return tuple(tuple(LANE_TASK_COST * max(one(t) for t in tasks) for tasks in zip(*cell_tasks))
                 for cell_tasks, _ in groups)


def describe_segment(task: SegmentTask) -> str:
    """A segment in words: its name, cell and s-range, e.g. ``z0-p1-seg2 (zeta0 = 0.05, p = 3, s = 1 to 1.5)``."""
    return (f"{task.name} (zeta0 = {task.cell.zeta0:g}, p = {task.cell.p:g}, "
            f"s = {task.s[0]:g} to {task.s[-1]:g})")


def chain_tasks(store: Path | str, chains) -> list[Task]:
    """The tasks of ``chains`` (pending segment tasks and where each chain starts), chain by chain."""
    out = []
    for tasks, start in chains:
        prev: object = start
        for k, task in enumerate(tasks):
            out.append(Task(f"segment-{task.name}", run_segment, (str(store), task, prev), describe_segment(task),
                            len(tasks) - k))
            prev = After(out[-1].key)
    return out


@dataclass(frozen=True)
class RunStats:
    """Summary of an execution: wall time, kernel time, steps, and the workers that ran its tasks.

    ``workers``: how many workers finished at least one task; ``requested``: how
    many the cluster was asked for.
    """

    wall_seconds: float
    kernel_seconds: float
    steps: int
    workers: int
    requested: int

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.wall_seconds if self.wall_seconds > 0 else 0.0

    @property
    def efficiency(self) -> float:
        """Kernel time summed over tasks / (wall time x workers that took part)."""
        denom = self.wall_seconds * self.workers
        return self.kernel_seconds / denom if denom > 0 else 0.0


def study_batching(study, workers: int | None) -> Batching:
    """The batch :func:`pipeline.plan.sweep.choose_batch` gives ``study`` on ``workers`` (None: the
    study's own worker count, else this machine's cores) with this machine's vector width."""
    n = workers or study.execution.workers or os.cpu_count() or 1
    return choose_batch(study, n, vector_width())


class SweepStage:
    """The upward sweep of every cell: chains of segment tasks, each task a batch of cells of one p
    advanced in SIMD lanes (one cell per task when the batch is 1) (every study has it).

    ``workers``: the worker count the batch is chosen for (:func:`study_batching`).
    """

    name = "sweep"
    needs: tuple[str, ...] = ()
    uses: tuple[str, ...] = ()
    summary = "stats"
    display = "bar"
    segments = (SWEEP_SEGMENTS,)

    def __init__(self, workers: int | None = None):
        self.workers = workers

    def for_workers(self, workers: int) -> SweepStage:
        """This stage with its batch chosen for ``workers`` (what ``rotorpipe run`` connected to)."""
        return SweepStage(workers)

    def applies(self, study) -> bool:
        return True

    def pending(self, study, store: Path) -> Pending:
        the_plan = plan(study)
        chains = pending_chains(open_store(store, mode="r"), the_plan)
        return Pending(chains, sum(len(tasks) for tasks, _ in chains), len(the_plan.tasks))

    def tasks(self, study, store: Path, pending: Pending) -> list[Task]:
        """One chain per batch of cells (:func:`study_batching`); per cell with batch 1 or no study."""
        batch = 1 if study is None else study_batching(study, self.workers).size
        if batch == 1:
            return chain_tasks(store, pending.work)
        return batch_tasks(store, pending.work, batch)

    def seconds(self, study, pending: Pending, ns_per_step: float, workers: int) -> float:
        """The pending chains, batched, on ``workers``, and never less than the longest chain alone."""
        batch = study_batching(study, self.workers or workers).size
        costs = chain_costs(study, [tasks for tasks, _ in pending.work], ns_per_step, batch)
        return max(sum(map(sum, costs)) / max(workers, 1), max(map(sum, costs), default=0.0))

    def stats(self, results: list[SegmentResult], wall_seconds: float, workers: int,
              requested: int) -> RunStats | None:
        """The run's statistics; None when no segment was computed."""
        if not results:
            return None
        return RunStats(wall_seconds, sum(r.kernel_seconds for r in results), sum(r.steps for r in results),
                        workers, requested)

    def plan_rows(self, study, ns_per_step: float, workers: int) -> PlanRows:
        """Cells, segments, tasks and steps; the critical path, useful workers and list-scheduled wall time."""
        the_plan = plan(study)
        per_cell = scaling_prediction(chain_costs(study, the_plan.chains, ns_per_step, 1), workers)
        batching = study_batching(study, workers)
        scale = scaling_prediction(chain_costs(study, the_plan.chains, ns_per_step, batching.size), workers)
        n = study.numerics
        work = (("cells (zeta0 x p)", f"{len(the_plan.cells)} = {len(study.zeta0)} x {len(study.p)}"),
                ("s-points per cell", f"{len(study.s)} ({study.s[0]:g} ... {study.s[-1]:g})"),
                ("segments per cell", f"{len(the_plan.segments)} of <= {study.segment_points} points"),
                ("tasks", str(len(the_plan.tasks))),
                ("batch", f"{batching.reason} of {len(the_plan.segments)} tasks each"),
                ("RK4 steps", f"{the_plan.total_steps:.4g} ({n.steps_per_point} per point "
                              f"at {n.steps_per_rev} steps per revolution)"))
        timing = (("critical path", f"{scale.critical_path_seconds:.1f} s (the longest chain of tasks)"),
                  ("largest useful worker count",
                   f"{per_cell.useful_workers} ({per_cell.chains} independent chains, one cell each)"),
                  ("sweep wall time", f"{scale.wall_seconds:.1f} s on {workers} workers (list-scheduled chains)"))
        return PlanRows(work, timing, scale.wall_seconds)
