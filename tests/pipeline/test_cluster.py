"""Cluster start-up: a cluster whose client cannot be made is closed again; progress prints once entered."""

from __future__ import annotations

import copy
import io

import distributed
import pytest
from distributed.core import Status
from rich.console import Console

from pipeline.execute.cluster import Connection, connect
from pipeline.execute.progress import SweepProgress
from pipeline.study.study import study_from_data

from conftest import TINY


def _refuse_clients(monkeypatch) -> None:
    def refuse(*args, **kwargs):
        raise OSError("client refused (test)")

    monkeypatch.setattr(distributed, "Client", refuse)


def test_local_cluster_is_closed_when_its_client_cannot_be_made(monkeypatch):
    made = []

    class Recording(distributed.LocalCluster):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(distributed, "LocalCluster", Recording)
    _refuse_clients(monkeypatch)
    with pytest.raises(OSError, match="client refused"), connect(study_from_data(TINY), workers=1):
        pass
    assert len(made) == 1 and made[0].status == Status.closed


def test_batch_cluster_is_closed_when_its_client_cannot_be_made(monkeypatch):
    dask_jobqueue = pytest.importorskip("dask_jobqueue", reason="the batch path needs rotorpipe[hpc]")
    made = []

    class Recording(dask_jobqueue.SLURMCluster):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(dask_jobqueue, "SLURMCluster", Recording)
    _refuse_clients(monkeypatch)
    data = copy.deepcopy(TINY)
    # any free dashboard port: 8787 may be taken by a cluster of another test running at the same time
    data["execution"] = {"cluster": {"kind": "slurm", "jobs": 1, "options": {
        "cores": 1, "memory": "1GB", "scheduler_options": {"dashboard_address": ":0"}}}}
    with pytest.raises(OSError, match="client refused"), connect(study_from_data(data)):
        pass
    assert len(made) == 1 and made[0].status == Status.closed


def test_progress_prints_nothing_until_it_is_entered():
    console = Console(file=io.StringIO(), force_terminal=False, width=200)
    progress = SweepProgress(console, 2, 4, Connection(None, 1, None, "test cluster", 1), "about 1.0 s")
    assert console.file.getvalue() == ""
    with progress:
        pass
    assert "2 of 4 segments to compute (2 already stored); estimated about 1.0 s" in console.file.getvalue()



def test_a_process_started_while_sigint_is_ignored_ignores_it_from_its_start():
    """The worker processes the cluster starts inherit the ignore, so a Ctrl-C while they import
    (before any preload runs) does not reach them either."""
    import signal
    import subprocess
    import sys

    from pipeline.execute.interrupts import sigint_ignored

    probe = [sys.executable, "-c", "import signal; print(signal.getsignal(signal.SIGINT) is signal.SIG_IGN)"]
    # as a command sets it (pipeline.execute.interrupts.guarded), whatever this process inherited: a
    # process started in the background by a non-interactive shell starts with SIGINT ignored
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with sigint_ignored():
            inside = subprocess.run(probe, capture_output=True, text=True, check=True).stdout.strip()
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        outside = subprocess.run(probe, capture_output=True, text=True, check=True).stdout.strip()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert (inside, outside) == ("True", "False")


def test_local_workers_ignore_ctrl_c_and_so_does_a_restarted_one():
    """Ctrl-C reaches the whole process group; the client handles it, the workers must not
    (tests/pipeline/test_faults.py checks a terminal's Ctrl-C end to end). A restarted worker
    process is started outside the cluster's start-up, so only the preload covers it."""
    import os
    import signal

    handler = signal.getsignal(signal.SIGINT)
    with connect(study_from_data(TINY), workers=2) as conn:
        assert signal.getsignal(signal.SIGINT) is handler  # the client's own handling is back
        # functions of real modules: a function of this test module would be imported by the workers
        assert set(conn.client.run(signal.getsignal, signal.SIGINT).values()) == {signal.SIG_IGN}
        before = set(conn.client.run(os.getpid).values())
        conn.client.restart()
        assert not before & set(conn.client.run(os.getpid).values())  # new processes
        assert set(conn.client.run(signal.getsignal, signal.SIGINT).values()) == {signal.SIG_IGN}
