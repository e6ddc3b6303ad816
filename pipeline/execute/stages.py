"""Running a stage's tasks on dask.distributed: one task per worker thread at a time, results collected.

Nothing here names a stage: a stage hands out :class:`pipeline.stages.base.Task` objects (plain
functions and their arguments). A task is submitted once the tasks it receives
(:class:`~pipeline.stages.base.After` arguments) have finished, with their results as values, and
only while a worker thread is free for it: the client does the list scheduling. Among the tasks
ready at once the highest :attr:`~pipeline.stages.base.Task.priority` goes first, then the task
handed out first. So a chain's continuation is exact while chains run in parallel, and the next
segment of a chain goes to whichever worker is free. Left to dask, a chain's next task waited for
the worker that held its predecessor's result, behind a long task of another chain, while the other
worker had nothing else to do (the paper's sweep on 2 workers: 31 s of one chain's critical path).
"""

from __future__ import annotations

import heapq
import time
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import CancelledError  # the base of distributed's cancellation errors
from pathlib import Path

from ..errors import SegmentFailed
from ..stages.base import After, Pending, Stage, Task

#: Retries of a task whose worker died (tasks are idempotent, so this is safe).
TASK_RETRIES = 3


#: Seconds between looks for workers that joined (batch jobs start when the batch system lets them).
POLL_S = 1.0


def _threads(client) -> int:
    """Worker threads the scheduler had at the client's last look (at least 1: a cluster that lost
    its workers waits for new ones).

    The count is the client's own cache of the scheduler's identity, refreshed in the background
    every ``distributed.client.scheduler-info-interval`` (2 s): asking the scheduler here would
    block for the connect timeout (30 s) on a scheduler that has just died, before the run could
    report it.
    """
    return max(1, int(client._scheduler_identity.get("total_threads", 0) or 0))


class _Runner:
    """The tasks of one stage: which are ready, which run, what they returned."""

    def __init__(self, client, tasks: Sequence[Task]):
        self.client, self.tasks = client, list(tasks)
        self.token = uuid.uuid4().hex[:8]
        self.inputs = {t.key: len(set(t.after)) for t in self.tasks}
        self.receivers: dict[str, list[Task]] = {}
        for t in self.tasks:
            for key in set(t.after):
                self.receivers.setdefault(key, []).append(t)
        self.order = {t.key: i for i, t in enumerate(self.tasks)}
        self.queue = [self._rank(t) for t in self.tasks if not self.inputs[t.key]]
        heapq.heapify(self.queue)
        self.results: dict[str, object] = {}
        self.submitted: dict[str, tuple] = {}  # dask key -> (future, task)

    def _rank(self, task: Task) -> tuple[int, int]:
        return -task.priority, self.order[task.key]

    def submit_ready(self, n: int) -> list:
        """Submit up to ``n`` of the ready tasks, first to go first; their futures."""
        out = []
        while self.queue and len(out) < n:
            task = self.tasks[heapq.heappop(self.queue)[1]]
            args = [self.results[a.key] if isinstance(a, After) else a for a in task.args]
            fut = self.client.submit(task.fn, *args, key=f"{task.key}-{self.token}", retries=TASK_RETRIES,
                                     pure=False, priority=task.priority)
            self.submitted[fut.key] = (fut, task)
            out.append(fut)
        return out

    def finished(self, task: Task, result) -> None:
        self.results[task.key] = result
        for t in self.receivers.get(task.key, ()):
            self.inputs[t.key] -= 1
            if not self.inputs[t.key]:
                heapq.heappush(self.queue, self._rank(t))


def run_tasks(client, tasks: Sequence[Task], on_result: Callable[[object], None]) -> tuple[list, set[str]]:
    """Run ``tasks`` (each after those it receives), calling ``on_result`` as each finishes; returns
    their results in the order of ``tasks`` and the dask keys they ran under.

    A task that fails beyond its retries raises :class:`SegmentFailed` naming the task, with the
    worker's error as its cause; a lost scheduler's cancellation is re-raised as it is. Either way
    the tasks still running are cancelled and no more are submitted.
    """
    from distributed import wait
    from distributed.client import FuturesCancelledError

    run = _Runner(client, tasks)
    client.scheduler_info(n_workers=0)  # the thread count fresh at the start
    running: set = set()
    try:
        while True:
            running.update(run.submit_ready(_threads(client) - len(running)))
            if not running:
                break
            try:
                done = wait(list(running), timeout=POLL_S, return_when="FIRST_COMPLETED").done
            except TimeoutError:  # nothing finished: look again for free threads
                continue
            except FuturesCancelledError:  # each cancelled future's own error says why (a lost scheduler)
                done = [f for f in running if f.cancelled()]
                if not done:
                    raise
            for fut in done:
                running.discard(fut)
                task = run.submitted[fut.key][1]
                try:
                    res = fut.result()
                except CancelledError:
                    raise
                except Exception as exc:
                    raise SegmentFailed(task.what, exc) from exc
                run.finished(task, res)
                on_result(res)
    except BaseException:
        for fut, _ in run.submitted.values():
            fut.cancel()
        raise
    missing = [t.key for t in run.tasks if t.key not in run.results]
    if missing:  # a task that receives a task outside the list: a stage's bug, not a fault
        raise ValueError(f"tasks {missing[:3]} wait for tasks that are not in the stage's list")
    return [run.results[t.key] for t in run.tasks], set(run.submitted)


def run_stage(client, store: Path, study, stage: Stage, pending: Pending, on_result: Callable[[object], None],
              requested: int = 0):
    """Run the ``pending`` tasks of ``stage``; returns the stage's statistics.

    The workers that took part come from the scheduler's task stream, asked for once the tasks have
    finished: asked on the way out of a failure (as ``distributed.get_task_stream`` does), a scheduler
    that had died answered with a connect timeout, which then stood in for the failure itself.
    """
    from distributed import get_task_stream

    t0 = time.perf_counter()
    stream = get_task_stream(client)
    stream.__enter__()  # the scheduler's task-stream cursor, here
    results, keys = run_tasks(client, stage.tasks(study, store, pending), on_result)
    wall = time.perf_counter() - t0
    stream.__exit__(None, None, None)  # the records after the cursor, only after success
    took_part = {rec["worker"] for rec in stream.data if rec.get("status") == "OK" and rec.get("key") in keys}
    return stage.stats(results, wall, len(took_part), requested)
