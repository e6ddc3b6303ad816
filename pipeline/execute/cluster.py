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
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from .dask_logs import keep_out_of_batch_jobs
from ..errors import UserError
from .faults import debug_requested
from .interrupts import DeferredInterrupts, sigint_ignored
from ..study.study import Study

#: Seconds to wait for a scheduler to answer before giving up with a clear error.
CONNECT_TIMEOUT_S = 10.0
#: Seconds to wait for the first worker of a remote or batch cluster.
WORKER_TIMEOUT_S = 120.0
#: Seconds between checks for the first batch worker or a refused job submission.
WORKER_POLL_S = 0.2
#: Log level of the embedded cluster's processes. Task errors reach the client
#: through their futures and are reported there; below CRITICAL, an interrupted
#: run's shutdown races (heartbeats to a closing scheduler) print tracebacks.
WORKER_LOG_LEVEL = logging.CRITICAL
#: The local cluster's worker processes ignore Ctrl-C, which the client handles (the module says why).
WORKER_SETUP = "pipeline.execute.worker_setup"
#: Where the event loop logs exceptions of background callbacks (a batch cluster's job submissions).
EVENT_LOOP_LOG = logging.getLogger("tornado.application")
#: Log level of this process's dask client: its errors (a lost scheduler, reconnection attempts)
#: reach the user as the futures' exceptions, reported in one line (pipeline.execute.faults); with
#: ROTORPIPE_DEBUG set they are logged as well (shown with -v, pipeline.execute.dask_logs).
CLIENT_LOG_LEVEL = logging.CRITICAL
#: dask-jobqueue cluster classes by study ``execution.cluster.kind``.
JOBQUEUE_CLASSES = {"slurm": "SLURMCluster", "pbs": "PBSCluster", "sge": "SGECluster",
                    "lsf": "LSFCluster", "htcondor": "HTCondorCluster", "moab": "MoabCluster",
                    "oar": "OARCluster"}


@dataclass(frozen=True)
class Connection:
    """A connected client and what the summary reports about it.

    ``workers`` were connected when the run started; ``requested`` is how many
    the cluster was asked for (batch jobs may still be queued).
    """

    client: object
    workers: int
    dashboard: str | None
    description: str
    requested: int


def _worker_count(client) -> int:
    return len(client.scheduler_info().get("workers", {}))


@contextlib.contextmanager
def connect(study: Study, *, workers: int | None = None, scheduler: str | None = None,
            scheduler_file: str | None = None) -> Iterator[Connection]:
    """Yield a :class:`Connection` to the cluster the options and the study ask for."""
    from distributed import Client, LocalCluster

    if not debug_requested():
        logging.getLogger("distributed.client").setLevel(CLIENT_LOG_LEVEL)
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
            yield Connection(client, _worker_count(client), client.dashboard_link, f"scheduler {client.scheduler.address}",
                             _worker_count(client))
        finally:
            client.close()
        return
    kind = study.execution.cluster.kind
    if kind != "local":
        with _jobqueue(study) as conn:
            yield conn
        return
    n = workers or study.execution.workers or os.cpu_count() or 1
    with _started(lambda: _local_cluster(LocalCluster, n)) as client:
        yield Connection(client, n, client.dashboard_link, f"local cluster, {n} worker processes", n)


def _local_cluster(make, n: int):
    """The embedded cluster of ``n`` one-thread worker processes (``make``: distributed's LocalCluster).

    Its workers ignore Ctrl-C, which the client handles: started with SIGINT ignored, which they
    inherit, and with :data:`WORKER_SETUP` among the preloads the dask configuration names.
    """
    import dask

    configured = dask.config.get("distributed.worker.preload", [])
    preload = [*([configured] if isinstance(configured, str) else configured), WORKER_SETUP]
    with sigint_ignored():  # sigint_ignored says why, and what it costs
        return make(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                    silence_logs=WORKER_LOG_LEVEL, preload=preload)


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

    refusals = SubmissionRefusals()
    keep_out_of_batch_jobs()

    def make_cluster():
        try:
            return cls(job_cls=_recording_job_class(cls.job_cls, refusals), **dict(spec.options))
        except (TypeError, ValueError) as exc:
            raise UserError(f"execution.cluster.options: {cls.__name__} refused them: {exc}") from None

    EVENT_LOOP_LOG.addFilter(refusals)
    try:
        with _started(make_cluster, jobs=spec.jobs) as client:
            _wait_for_first_worker(client, spec.kind, cls.job_cls.submit_command.split()[0], refusals.messages)
            yield Connection(client, _worker_count(client), client.dashboard_link,
                             f"{spec.kind} cluster, {spec.jobs} jobs", spec.jobs)
    finally:
        EVENT_LOOP_LOG.removeFilter(refusals)


class SubmissionRefusals(logging.Filter):
    """Job submissions the batch system refused: their messages, one line each.

    Also a logging filter for the event loop's logger, which would print the
    traceback of each refusal that the run reports itself as one line.
    """

    def __init__(self) -> None:
        super().__init__()
        self.messages: list[str] = []
        self._errors: list[BaseException] = []

    def add(self, exc: RuntimeError) -> None:
        self._errors.append(exc)
        self.messages.append(submission_error(str(exc)))

    def filter(self, record: logging.LogRecord) -> bool:
        return not (record.exc_info and any(record.exc_info[1] is e for e in self._errors))


def _recording_job_class(job_cls: type, refusals: SubmissionRefusals) -> type:
    """``job_cls`` whose refused submissions are added to ``refusals``."""
    from distributed.core import Status

    class RecordingJob(job_cls):
        async def start(self):
            try:
                await super().start()
            except RuntimeError as exc:  # dask-jobqueue: the submit command exited non-zero
                self.status = Status.failed  # so that closing the cluster accounts for this job
                refusals.add(exc)
                raise

    return RecordingJob


def submission_error(text: str) -> str:
    """The batch system's own words from dask-jobqueue's failed-command message, on one line."""
    _, sep, stderr = text.partition("stderr:")
    lines = [line.strip() for line in (stderr if sep else text).splitlines() if line.strip()]
    return "; ".join(lines) or text.strip()


def _wait_for_first_worker(client, kind: str, submit: str, refusals: list[str]) -> None:
    """Return once a worker has connected; a refused job submission or the timeout is a UserError."""
    deadline = time.monotonic() + WORKER_TIMEOUT_S
    while _worker_count(client) < 1:
        if refusals:
            raise UserError(f"execution.cluster.kind = {kind!r}: {submit} refused the worker job: {refusals[0]} "
                            "(check execution.cluster.options)")
        if time.monotonic() > deadline:
            raise UserError(f"execution.cluster.kind = {kind!r}: no batch job started a worker within "
                            f"{WORKER_TIMEOUT_S:g} s; check the queue and execution.cluster.options")
        time.sleep(WORKER_POLL_S)
