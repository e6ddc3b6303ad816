"""Execution on dask.distributed: submit the chains on a connected cluster, follow them.

Each cell is submitted as a chain of futures (segment k receives segment k-1's
future), so continuation is exact and cells run in parallel. Connecting to a
cluster is :mod:`pipeline.execute.cluster`'s job.
"""

from __future__ import annotations

import time
import uuid
from concurrent.futures import CancelledError  # the base of distributed's cancellation errors
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..stages.chain import Continuation, SegmentResult
from .cluster import Connection
from ..errors import SegmentFailed
from ..plan.sweep import SegmentTask
from ..stages.sweep import run_segment

#: Retries of a task whose worker died (tasks are idempotent, so this is safe).
TASK_RETRIES = 3


def submit_chains(client, store: Path, chains: Sequence[tuple[Sequence[SegmentTask], Continuation]]) -> list:
    """Submit each chain (its pending tasks and its start); returns (future, task) pairs in submission order."""
    token = uuid.uuid4().hex[:8]
    submitted = []
    for tasks, start in chains:
        prev: object = start
        for task in tasks:
            fut = client.submit(run_segment, str(store), task, prev, key=f"segment-{task.name}-{token}",
                                retries=TASK_RETRIES, pure=False)
            submitted.append((fut, task))
            prev = fut
    return submitted


def describe_segment(task: SegmentTask) -> str:
    """A segment in words: its name, cell and s-range, e.g. ``z0-p1-seg2 (zeta0 = 0.05, p = 3, s = 1 to 1.5)``."""
    return (f"{task.name} (zeta0 = {task.cell.zeta0:g}, p = {task.cell.p:g}, "
            f"s = {task.s[0]:g} to {task.s[-1]:g})")


def _culprit(submitted: list, failed) -> SegmentTask:
    """The task that raised: the first erred one of the failed future's chain (dependents inherit errors)."""
    task = next(t for f, t in submitted if f.key == failed.key)
    chain = [(f, t) for f, t in submitted if t.cell == task.cell]
    return next((t for f, t in chain if f.status == "error"), task)


def follow(submitted: list, on_result: Callable[[SegmentResult], None]) -> list[SegmentResult]:
    """Wait for every future of ``submitted`` (future, task) pairs, calling ``on_result`` as each finishes.

    A task that fails beyond its retries raises :class:`SegmentFailed` naming the
    segment, with the worker's error as its cause; a lost scheduler's cancellation
    is re-raised as it is.
    """
    from distributed import as_completed

    futures = [f for f, _ in submitted]
    results = []
    try:
        for fut in as_completed(futures):
            try:
                res = fut.result()
            except CancelledError:
                raise
            except Exception as exc:
                raise SegmentFailed(describe_segment(_culprit(submitted, fut)), exc) from exc
            results.append(res)
            on_result(res)
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    return results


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


def execute(conn: Connection, store: Path, chains, on_result: Callable[[SegmentResult], None]) -> RunStats:
    """Run the chains on the connected cluster and return their statistics."""
    from distributed import get_task_stream

    t0 = time.perf_counter()
    with get_task_stream(conn.client) as stream:
        submitted = submit_chains(conn.client, store, chains)
        results = follow(submitted, on_result)
    wall = time.perf_counter() - t0
    keys = {fut.key for fut, _ in submitted}
    took_part = {rec["worker"] for rec in stream.data if rec.get("status") == "OK" and rec.get("key") in keys}
    return RunStats(wall, sum(r.kernel_seconds for r in results), sum(r.steps for r in results),
                    len(took_part), conn.requested)
