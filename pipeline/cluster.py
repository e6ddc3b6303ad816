"""Cluster start-up: connect to the dask cluster a run asks for, and close what was started.

Default: an embedded ``LocalCluster`` of worker processes with one thread each,
as many as cores. ``scheduler`` / ``scheduler_file`` connect to a running
cluster instead; a study whose ``execution.cluster.kind`` names a batch system
starts a dask-jobqueue cluster (``pip install rotorpipe[hpc]``). A cluster this
module starts is started and closed with interrupts held back, and closed again
if its client cannot be made.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from .errors import UserError
from .interrupts import DeferredInterrupts
from .study import Study

#: Seconds to wait for a scheduler to answer before giving up with a clear error.
CONNECT_TIMEOUT_S = 10.0
#: Seconds to wait for the first worker of a remote or batch cluster.
WORKER_TIMEOUT_S = 120.0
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
    with _started(lambda: LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=WORKER_LOG_LEVEL)) as client:
        yield Connection(client, n, client.dashboard_link, f"local cluster, {n} worker processes")


@contextlib.contextmanager
def _started(make_cluster, jobs: int | None = None) -> Iterator[object]:
    """Start a cluster with a client (then scale it to ``jobs`` batch jobs); close both at the end.

    Start-up and shutdown hold interrupts back; a client that cannot be made
    closes the cluster before the error goes on.
    """
    from distributed import Client

    with DeferredInterrupts() as starting:
        cluster = make_cluster()
        client = None
        try:
            client = Client(cluster)
            if jobs is not None:
                cluster.scale(jobs=jobs)  # once a client exists: no batch job is queued for nothing
        except BaseException:
            if client is not None:
                client.close()
            cluster.close()
            raise
    try:
        starting.raise_if_received()
        yield client
    finally:
        with DeferredInterrupts():
            client.close()
            cluster.close()


@contextlib.contextmanager
def _jobqueue(study: Study) -> Iterator[Connection]:
    spec = study.execution.cluster
    try:
        import dask_jobqueue
    except ImportError:
        raise UserError(
            f"execution.cluster.kind = {spec.kind!r} needs dask-jobqueue: pip install 'rotorpipe[hpc]'"
        ) from None
    cls = getattr(dask_jobqueue, JOBQUEUE_CLASSES[spec.kind])

    def make_cluster():
        try:
            return cls(**dict(spec.options))
        except (TypeError, ValueError) as exc:
            raise UserError(f"execution.cluster.options: {cls.__name__} refused them: {exc}") from None

    with _started(make_cluster, jobs=spec.jobs) as client:
        try:
            client.wait_for_workers(1, timeout=WORKER_TIMEOUT_S)
        except TimeoutError:
            raise UserError(f"execution.cluster.kind = {spec.kind!r}: no batch job started a worker within "
                            f"{WORKER_TIMEOUT_S:g} s; check the queue and execution.cluster.options") from None
        yield Connection(client, _worker_count(client), client.dashboard_link,
                         f"{spec.kind} cluster, {spec.jobs} jobs")
