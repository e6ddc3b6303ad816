"""Running a stage's tasks on dask.distributed: submit them in order, follow them, collect results.

Nothing here names a stage: a stage hands out :class:`pipeline.stages.base.Task` objects (plain
functions and their arguments), and each :class:`~pipeline.stages.base.After` argument becomes
the future of the task it names, so a chain's continuation is exact while chains run in parallel.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import CancelledError  # the base of distributed's cancellation errors
from pathlib import Path

from ..errors import SegmentFailed
from ..stages.base import After, Pending, Stage, Task

#: Retries of a task whose worker died (tasks are idempotent, so this is safe).
TASK_RETRIES = 3


def submit_tasks(client, tasks: Sequence[Task]) -> list:
    """Submit ``tasks`` in order (each after those it receives); returns (future, task) pairs."""
    token = uuid.uuid4().hex[:8]
    futures: dict[str, object] = {}
    submitted = []
    for task in tasks:
        args = [futures[a.key] if isinstance(a, After) else a for a in task.args]
        fut = client.submit(task.fn, *args, key=f"{task.key}-{token}", retries=TASK_RETRIES, pure=False)
        futures[task.key] = fut
        submitted.append((fut, task))
    return submitted


def _culprit(submitted: list, failed) -> Task:
    """The task that raised: follow the failed task back through the erred tasks it received."""
    by_key = {t.key: (f, t) for f, t in submitted}
    fut, task = next((f, t) for f, t in submitted if f.key == failed.key)
    while True:
        erred = [by_key[k] for k in task.after if k in by_key and by_key[k][0].status == "error"]
        if not erred:
            return task
        fut, task = erred[0]


def follow(submitted: list, on_result: Callable[[object], None]) -> list:
    """Wait for every future of ``submitted`` (future, task) pairs, calling ``on_result`` as each finishes;
    the results in the order of ``submitted``.

    A task that fails beyond its retries raises :class:`SegmentFailed` naming the
    task, with the worker's error as its cause; a lost scheduler's cancellation
    is re-raised as it is.
    """
    from distributed import as_completed

    futures = [f for f, _ in submitted]
    results = {}
    try:
        for fut in as_completed(futures):
            try:
                res = fut.result()
            except CancelledError:
                raise
            except Exception as exc:
                raise SegmentFailed(_culprit(submitted, fut).what, exc) from exc
            results[fut.key] = res
            on_result(res)
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    return [results[fut.key] for fut in futures]


def run_stage(client, store: Path, study, stage: Stage, pending: Pending, on_result: Callable[[object], None],
              requested: int = 0):
    """Run the ``pending`` tasks of ``stage``; returns the stage's statistics."""
    from distributed import get_task_stream

    t0 = time.perf_counter()
    with get_task_stream(client) as stream:
        submitted = submit_tasks(client, stage.tasks(study, store, pending))
        results = follow(submitted, on_result)
    wall = time.perf_counter() - t0
    keys = {fut.key for fut, _ in submitted}
    took_part = {rec["worker"] for rec in stream.data if rec.get("status") == "OK" and rec.get("key") in keys}
    return stage.stats(results, wall, len(took_part), requested)
