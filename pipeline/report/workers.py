"""Where the report's worker processes come from: a fork server, started as early as the command can.

The figure workers (:mod:`pipeline.report.figures.pool`) fork from a fork server: a fresh process
that imports the figure modules once (:data:`PRELOAD`) and forks every worker from itself, never
from the command's process, whose zarr I/O thread a fork would copy half-alive. It is started with
``PYTHONSAFEPATH=1``: Python 3.11 would otherwise import its preloaded modules with the working
directory first on its path, and draw with the ``pipeline`` package of whatever checkout the command
runs in. Its imports take as long as the command's own (about 2 s), and the first worker waits for
them: ``rotorpipe report`` starts it (:func:`start_fork_server`) before it imports the report, so the
two import side by side. This module imports nothing heavy, so that it can.

A small report is drawn in the command's own process instead (:func:`figure_workers`): the fork
server's imports and each worker's first figure (fonts, mathtext) cost more than such a report's
drawing, which one process does about as fast.
"""

from __future__ import annotations

import multiprocessing
import os
from multiprocessing import forkserver
from pathlib import Path

from ..stages.detail import detail_points
from ..study.study import Study

#: How worker processes start (see the module docstring) and what the fork server imports first.
START_METHOD = "forkserver"
PRELOAD = ["pipeline.report.figures.catalogue", "pipeline.store.repair"]

#: The environment variable that keeps the working directory off a new interpreter's path (Python >= 3.11).
SAFE_PATH = "PYTHONSAFEPATH"


#: Reports of at most this many figures are drawn in the command's process. Measured on the tiny test
#: study's report (5 figures, 2-core AMD EPYC): 6.7 s of CPU and 6.5 to 7.2 s of wall time drawn here,
#: against 9.7 s of CPU (the fork server's own not counted) and 7.4 to 8.3 s drawn by 2 workers;
#: the paper's 16 figures take 18.5 s drawn one after another, about half that on 2 workers.
SERIAL_FIGURES = 6


def figure_count(study: Study) -> int:
    """How many figures a report of ``study`` draws (census figures where the census has them)."""
    pts = detail_points(study)
    n = 1 + sum(p.kind == "orbit" for p in pts) + len(study.zeta0) + sum(p.kind == "forces" for p in pts)
    if study.census is not None:
        n += (len(study.zeta0) * len(study.p) if study.census.down else 0) + 1
    if study.orbits is not None and study.orbits.chart is not None:
        n += 1
    return n


def figure_workers(study: Study | None) -> int:
    """Workers for the figures of ``study``'s report: 1 (drawn in this process) for at most
    :data:`SERIAL_FIGURES` figures or no study, else the cores this process may run on."""
    if study is None or figure_count(study) <= SERIAL_FIGURES:
        return 1
    return len(os.sched_getaffinity(0))


def stored_study_or_none(output: Path) -> Study | None:
    """The study the store in ``output`` records, read without the output lock, to choose the figure
    workers before the report starts; None where it cannot be read (the report then says why, under
    the lock)."""
    from ..store.layout import open_store, store_path, stored_study
    from ..study.study import study_from_canonical

    try:
        return study_from_canonical(stored_study(open_store(store_path(output), mode="r")), output)
    except Exception:  # only a speed hint: report_study refuses such a store in its own words
        return None


def worker_context() -> multiprocessing.context.BaseContext:
    """The multiprocessing context the workers start from, its fork server preloading :data:`PRELOAD`."""
    ctx = multiprocessing.get_context(START_METHOD)
    ctx.set_forkserver_preload(PRELOAD)
    return ctx


def start_fork_server() -> None:
    """Start this process's fork server (if not running) without the working directory on its path;
    returns at once, while the server imports :data:`PRELOAD`."""
    worker_context()
    before = os.environ.get(SAFE_PATH)
    os.environ[SAFE_PATH] = "1"
    try:
        forkserver.ensure_running()
    finally:
        if before is None:
            del os.environ[SAFE_PATH]
        else:
            os.environ[SAFE_PATH] = before
