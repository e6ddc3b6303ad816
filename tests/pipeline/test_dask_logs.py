"""dask's log records reach the terminal only with -v: from this process, from its threads and from the
worker processes of an embedded cluster, whatever the logger of distributed and whatever the level."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import cli_env

#: Run in a fresh interpreter, as a command would: route the records, then log through a real
#: LocalCluster: a record with a traceback in the client's thread, in a worker process and in its thread.
SCRIPT = r"""
import logging, sys, threading
from pipeline.execute.dask_logs import route_dask_logs
route_dask_logs(sys.argv[1] == "verbose")
from distributed import Client, LocalCluster

def log_everywhere(where):
    def emit():
        try:
            raise RuntimeError(f"boom in {where}")
        except RuntimeError:
            logging.getLogger("distributed.batched").info("INFO-RECORD %s", where, exc_info=True)
            logging.getLogger("distributed.gc").warning("WARNING-RECORD %s", where)
            logging.getLogger("tornado.application").error("ERROR-RECORD %s", where, exc_info=True)
    emit()
    t = threading.Thread(target=emit)
    t.start()
    t.join()

with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
    with Client(cluster) as client:
        log_everywhere("the client")
        client.run(log_everywhere, "a worker")
        client.submit(log_everywhere, "a task").result()
print("done")
"""


@pytest.mark.parametrize("mode", ["quiet", "verbose"])
def test_dask_records_reach_stderr_only_when_verbose(mode):
    proc = subprocess.run([sys.executable, "-c", SCRIPT, mode], env=cli_env(), capture_output=True, text=True,
                          timeout=240)
    assert proc.returncode == 0 and proc.stdout == "done\n", proc.stdout + proc.stderr
    if mode == "quiet":
        assert proc.stderr == "", proc.stderr
    else:
        for record in ("INFO-RECORD the client", "ERROR-RECORD the client", "Traceback", "boom in the client"):
            assert record in proc.stderr, f"{record!r} missing from: {proc.stderr}"
