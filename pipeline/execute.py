"""Execution on dask.distributed: connect to a cluster, submit the chains, follow them.

Default: an embedded ``LocalCluster`` of worker processes with one thread each,
as many as cores. ``scheduler`` / ``scheduler_file`` connect to a running
cluster instead; a study whose ``execution.cluster.kind`` names a batch system
starts a dask-jobqueue cluster (``pip install rotorpipe[hpc]``).

Each cell is submitted as a chain of futures (segment k receives segment k-1's
future), so continuation is exact and cells run in parallel.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from .errors import UserError
from .plan import SegmentTask
from .store import SegmentResult, SegmentStart
from .study import Study
from .tasks import run_segment

#: Seconds to wait for a scheduler to answer before giving up with a clear error.
CONNECT_TIMEOUT_S = 10.0
#: Seconds to wait for the first worker of a remote or batch cluster.
WORKER_TIMEOUT_S = 120.0
#: Retries of a task whose worker died (tasks are idempotent, so this is safe).
TASK_RETRIES = 3
#: Log level of the embedded cluster's processes. Task errors reach the client
#: through their futures and are reported there; below CRITICAL, an interrupted
#: run's shutdown races (heartbeats to a closing scheduler) print tracebacks.
WORKER_LOG_LEVEL = logging.CRITICAL
#: dask-jobqueue cluster classes by study ``execution.cluster.kind``.
JOBQUEUE_CLASSES = {"slurm": "SLURMCluster", "pbs": "PBSCluster", "sge": "SGECluster",
                    "lsf": "LSFCluster", "htcondor": "HTCondorCluster", "moab": "MoabCluster",
                    "oar": "OARCluster"}


@dataclass(frozen=True)
class Connection:
    """A connected client and what the summary reports about it."""

    client: object
    workers: int
    dashboard: str | None
    description: str


def _worker_count(client) -> int:
    return len(client.scheduler_info().get("workers", {}))


@contextlib.contextmanager
def connect(study: Study, *, workers: int | None = None, scheduler: str | None = None,
            scheduler_file: str | None = None) -> Iterator[Connection]:
    """Yield a :class:`Connection` to the cluster the options and the study ask for."""
    from distributed import Client, LocalCluster

    if scheduler and scheduler_file:
        raise UserError("--scheduler and --scheduler-file were both given: choose one")
    if scheduler or scheduler_file:
        if scheduler_file and not Path(scheduler_file).is_file():
            raise UserError(f"--scheduler-file {scheduler_file!r} does not exist")
        where = scheduler or f"scheduler file {scheduler_file}"
        try:
            client = Client(address=scheduler, scheduler_file=scheduler_file,
                            timeout=f"{CONNECT_TIMEOUT_S}s")
        except (OSError, TimeoutError) as exc:
            raise UserError(f"no dask scheduler answered at {where} within {CONNECT_TIMEOUT_S:g} s ({exc})") from None
        except (ValueError, KeyError) as exc:  # a malformed address or scheduler file
            what = f"--scheduler {scheduler!r}" if scheduler else f"--scheduler-file {scheduler_file!r}"
            raise UserError(f"{what} is not usable ({exc}); expected an address like tcp://HOST:8786 "
                            "or a scheduler file written by `dask scheduler --scheduler-file`") from None
        try:
            try:
                client.wait_for_workers(1, timeout=WORKER_TIMEOUT_S)
            except TimeoutError:
                raise UserError(f"the dask scheduler at {where} has no workers after {WORKER_TIMEOUT_S:g} s; "
                                "start some (dask worker ADDRESS) and run again") from None
            yield Connection(client, _worker_count(client), client.dashboard_link, f"scheduler {client.scheduler.address}")
        finally:
            client.close()
        return
    kind = study.execution.cluster.kind
    if kind != "local":
        with _jobqueue(study) as conn:
            yield conn
        return
    n = workers or study.execution.workers or os.cpu_count() or 1
    with DeferredInterrupts() as starting:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=WORKER_LOG_LEVEL)
        client = Client(cluster)
    try:
        starting.raise_if_received()
        yield Connection(client, n, client.dashboard_link, f"local cluster, {n} worker processes")
    finally:
        with DeferredInterrupts():
            client.close()
            cluster.close()


class DeferredInterrupts:
    """Hold SIGINT and SIGTERM while a cluster starts or stops, so it is never cut in half.

    A signal received inside the block is re-raised as KeyboardInterrupt when
    the block ends (or at :meth:`raise_if_received`). Outside the main thread,
    where handlers cannot be set, it does nothing.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.received: list[int] = []
        self.previous: dict[int, object] = {}

    def __enter__(self) -> DeferredInterrupts:
        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, lambda signum, frame: self.received.append(signum))
                             for s in self.SIGNALS}
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        for s, handler in self.previous.items():
            signal.signal(s, handler)
        self.previous = {}

    def raise_if_received(self) -> None:
        """Raise the KeyboardInterrupt held back during the block, if any."""
        if self.received:
            raise KeyboardInterrupt


@contextlib.contextmanager
def _jobqueue(study: Study) -> Iterator[Connection]:
    from distributed import Client

    spec = study.execution.cluster
    try:
        import dask_jobqueue
    except ImportError:
        raise UserError(
            f"execution.cluster.kind = {spec.kind!r} needs dask-jobqueue: pip install 'rotorpipe[hpc]'"
        ) from None
    cls = getattr(dask_jobqueue, JOBQUEUE_CLASSES[spec.kind])
    try:
        cluster = cls(**dict(spec.options))
    except (TypeError, ValueError) as exc:
        raise UserError(f"execution.cluster.options: {cls.__name__} refused them: {exc}") from None
    cluster.scale(jobs=spec.jobs)
    client = Client(cluster)
    try:
        try:
            client.wait_for_workers(1, timeout=WORKER_TIMEOUT_S)
        except TimeoutError:
            raise UserError(f"execution.cluster.kind = {spec.kind!r}: no batch job started a worker within "
                            f"{WORKER_TIMEOUT_S:g} s; check the queue and execution.cluster.options") from None
        yield Connection(client, _worker_count(client), client.dashboard_link,
                         f"{spec.kind} cluster, {spec.jobs} jobs")
    finally:
        client.close()
        cluster.close()


def submit_chains(client, store: Path, chains: Sequence[tuple[Sequence[SegmentTask], SegmentStart]]) -> list:
    """Submit each chain (its pending tasks and its start); returns the futures in submission order."""
    token = uuid.uuid4().hex[:8]
    futures = []
    for tasks, start in chains:
        prev: object = start
        for task in tasks:
            fut = client.submit(run_segment, str(store), task, prev, key=f"segment-{task.name}-{token}",
                                retries=TASK_RETRIES, pure=False)
            futures.append(fut)
            prev = fut
    return futures


def follow(futures: list, on_result: Callable[[SegmentResult], None]) -> list[SegmentResult]:
    """Wait for every future, calling ``on_result`` as each finishes; re-raises a task's error."""
    from distributed import as_completed

    results = []
    try:
        for fut in as_completed(futures):
            res = fut.result()
            results.append(res)
            on_result(res)
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    return results


@dataclass(frozen=True)
class RunStats:
    """Summary of an execution: wall time, kernel time, steps and workers."""

    wall_seconds: float
    kernel_seconds: float
    steps: int
    points: int
    workers: int

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.wall_seconds if self.wall_seconds > 0 else 0.0

    @property
    def efficiency(self) -> float:
        """Kernel time summed over tasks / (wall time x workers)."""
        denom = self.wall_seconds * self.workers
        return self.kernel_seconds / denom if denom > 0 else 0.0


def execute(conn: Connection, store: Path, chains, on_result: Callable[[SegmentResult], None]) -> RunStats:
    """Run the chains on the connected cluster and return their statistics."""
    t0 = time.perf_counter()
    results = follow(submit_chains(conn.client, store, chains), on_result)
    wall = time.perf_counter() - t0
    return RunStats(wall, sum(r.kernel_seconds for r in results), sum(r.steps for r in results),
                    sum(r.n_points for r in results), conn.workers)
