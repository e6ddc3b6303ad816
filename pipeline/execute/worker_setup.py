"""Set-up of the embedded cluster's worker processes (a dask preload module: :func:`dask_setup`).

Ctrl-C at a terminal sends SIGINT to the whole process group: the client and the local
cluster's worker processes alike. The client owns the interruption: it stops the cluster and
prints one line (:mod:`pipeline.execute.interrupts`). A worker that took the signal itself
would print a ``KeyboardInterrupt`` traceback from its event loop, one per worker, before the
client's line. So the worker processes ignore SIGINT: those the cluster starts inherit the
ignore (:func:`pipeline.execute.interrupts.sigint_ignored`), and this preload sets it again in
every worker process when its worker starts, one that the nanny restarts later included. The
client's shutdown (or the nanny, should the client die) still ends them.
"""

from __future__ import annotations

import signal
import threading


def dask_setup(worker) -> None:
    """Ignore SIGINT in this worker process (run by dask in the worker's main thread at its start)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
