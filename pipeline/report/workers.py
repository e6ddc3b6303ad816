"""Where the report's worker processes come from: a fork server, started as early as the command can.

The figure workers (:mod:`pipeline.report.figures.pool`) fork from a fork server: a fresh process
that imports the figure modules once (:data:`PRELOAD`) and forks every worker from itself, never
from the command's process, whose zarr I/O thread a fork would copy half-alive. It is started with
``PYTHONSAFEPATH=1``: Python 3.11 would otherwise import its preloaded modules with the working
directory first on its path, and draw with the ``pipeline`` package of whatever checkout the command
runs in. Its imports take as long as the command's own (about 2 s), and the first worker waits for
them: ``rotorpipe report`` starts it (:func:`start_fork_server`) before it imports the report, so the
two import side by side. This module imports nothing heavy, so that it can.
"""

from __future__ import annotations

import multiprocessing
import os
from multiprocessing import forkserver

#: How worker processes start (see the module docstring) and what the fork server imports first.
START_METHOD = "forkserver"
PRELOAD = ["pipeline.report.figures.catalogue", "pipeline.store.repair"]

#: The environment variable that keeps the working directory off a new interpreter's path (Python >= 3.11).
SAFE_PATH = "PYTHONSAFEPATH"


def figure_workers() -> int:
    """Workers for the figures: the cores this process may run on."""
    return len(os.sched_getaffinity(0))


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
