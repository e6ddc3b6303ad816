"""Where dask's log records go: to the terminal only with ``-v``.

On import, distributed configures its loggers from the dask config key
``distributed.logging`` (distributed/config.py); without one it gives
``distributed``, ``tornado`` and ``bokeh`` a stderr handler, so that a record
of any distributed submodule, from any thread, reaches the terminal: e.g. the
client's batched stream logging ``CommClosedError`` with its traceback when the
scheduler dies while a message waits to be sent. A command's faults are
reported in one line by pipeline.faults instead, so unless ``-v`` is given the
records of the dask stack are dropped, in this process and in the worker
processes of the embedded cluster, which read the same environment variable
when they import distributed.
"""

from __future__ import annotations

import logging
import os
import sys

#: The environment variable of the dask config key ``distributed.logging`` (dask's DASK_ + path rule).
LOGGING_ENV = "DASK_DISTRIBUTED__LOGGING"
#: Loggers of the dask stack: distributed (its submodules' loggers are children of it), the two it
#: gives handlers of their own (distributed/config.py), dask, dask-jobqueue, and the event loop's.
DASK_LOGGERS = ("distributed", "distributed.client", "distributed.gc", "dask", "dask_jobqueue",
                "tornado", "bokeh", "asyncio")
#: ``logging.config.dictConfig`` schema that drops every record of those loggers.
DROPPED = {"version": 1, "disable_existing_loggers": False,
           "handlers": {"dropped": {"class": "logging.NullHandler"}},
           "loggers": {name: {"handlers": ["dropped"], "propagate": False} for name in DASK_LOGGERS}}


def route_dask_logs(verbose: bool) -> None:
    """Show dask's log records on stderr if ``verbose``, else drop them (a user's own
    ``DASK_DISTRIBUTED__LOGGING`` is kept). Call before the command imports dask."""
    if verbose:
        logging.basicConfig(level=logging.INFO)
        logging.getLogger("distributed").setLevel(logging.INFO)
        return
    if LOGGING_ENV in os.environ:
        return
    os.environ[LOGGING_ENV] = repr(DROPPED)  # read by dask.config on import, here and in worker processes
    if "dask.config" in sys.modules:  # imported already by an embedding process
        import dask.config

        dask.config.set({"distributed.logging": DROPPED})
    if "distributed" in sys.modules:  # its loggers are configured already
        from logging.config import dictConfig

        dictConfig(DROPPED)


def keep_out_of_batch_jobs() -> None:
    """Leave batch jobs' workers to log as their site configures it (their job output, not a terminal).

    A submitted job inherits the environment; this process has imported
    distributed, so its own routing no longer needs the variable.
    """
    if os.environ.get(LOGGING_ENV) == repr(DROPPED):
        del os.environ[LOGGING_ENV]
