"""Figures drawn in parallel: a pool of local processes, one figure job at a time each.

The pool is local, sized to this machine's cores, not the run's dask workers: ``rotorpipe run``
writes its report after its cluster is closed, ``rotorpipe report`` has none, and the figure
files go to the output directory on this machine, which a batch cluster's workers need not see.
Workers fork from a fork server (:mod:`pipeline.report.workers`), never from this process. Each
worker opens the store read-only and keeps what it read for its next figures
(:class:`pipeline.report.figures.jobs.FigureData`). With one worker everything runs in this
process, in order; the figures' bytes are the same either way.
"""

from __future__ import annotations

import signal
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

from ...stages.classify import Labels
from ...study.study import Study
from ..workers import start_fork_server, worker_context
from .jobs import Drawn, FigureData, FigureJob, draw_job

_DATA: FigureData | None = None  # a worker's store, set by _start_worker


def _start_worker(store: str) -> None:
    global _DATA
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's to report, in one line
    _DATA = FigureData(Path(store))


def _draw_in_worker(job: FigureJob, study: Study, labels: Labels) -> Drawn | None:
    return draw_job(job, _DATA, study, labels)


def _done(fn, *args) -> Future:
    future: Future = Future()
    try:
        future.set_result(fn(*args))
    except Exception as exc:  # handed over as a pool's future would: raised by result()
        future.set_exception(exc)
    return future


class FigurePool:
    """``workers`` processes drawing figures of the store at ``store`` (see the module docstring).

    Use as a context manager; :meth:`submit` runs any picklable function (the store's verification,
    say), :meth:`draw` the figure jobs; both return futures. With ``workers`` = 1 both run at once,
    in this process.
    """

    def __init__(self, store: Path, workers: int):
        self.store = Path(store).absolute()
        self.workers = max(1, int(workers))
        self._pool: ProcessPoolExecutor | None = None
        self._data = FigureData(self.store)

    def __enter__(self) -> FigurePool:
        if self.workers > 1:
            start_fork_server()
            self._pool = ProcessPoolExecutor(self.workers, mp_context=worker_context(),
                                             initializer=_start_worker, initargs=(str(self.store),))
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)

    def submit(self, fn, *args) -> Future:
        """``fn(*args)`` in a worker (here with one worker)."""
        return _done(fn, *args) if self._pool is None else self._pool.submit(fn, *args)

    def draw(self, jobs: list[FigureJob], study: Study, labels: Labels) -> list[Future]:
        """A future :class:`Drawn` (or None) of every job, in the jobs' order."""
        if self._pool is None:
            return [_done(draw_job, job, self._data, study, labels) for job in jobs]
        return [self._pool.submit(_draw_in_worker, job, study, labels) for job in jobs]
