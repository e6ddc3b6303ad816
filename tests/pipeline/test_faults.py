"""Faults with real processes: a worker killed mid-task, the client interrupted or killed at
random moments, two runs on one store, stale locks. Each ends with a store equal to a clean run."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import (LONG_TASKS, ROTORPIPE, assert_same_arrays, cli_env, dask_processes, describe, done_count,
                      flat, group_gone, read_arrays, run_cli)
from pipeline.errors import StoreError
from pipeline.store.lock import LOCK_NAME, output_lock

N_TASKS = LONG_TASKS
#: Seed of the random fault times (reproducible test).
SEED = 20261214
#: Bound on any wait for a run to reach a given state.
WAIT_S = 120.0
RESUME_HINT = "run the same command again to resume"
#: Done segments (of N_TASKS) each interrupted run waits for before it is stopped, and
#: the random delay after that (one segment takes ~0.3-0.6 s on 2 workers).
TARGETS = (2, 5, 8, 11)
STOP_JITTER_S = 0.3


@pytest.fixture
def faults_setup(longer_reference):
    """The longer study's file (about 5 s on 2 workers, so faults land mid-run) and the arrays of
    its uninterrupted sweep (the session's, tests/pipeline/conftest.py)."""
    return longer_reference.yaml, longer_reference.arrays


def _wait(pred, proc: subprocess.Popen | None, what: str, log: Path | None = None):
    deadline = time.monotonic() + WAIT_S
    while True:
        value = pred()
        if value:
            return value
        if proc is not None:
            assert proc.poll() is None, f"the run ended before {what}\n{log.read_text() if log else ''}"
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _start(yml: Path, out: Path, log: Path, *extra: str) -> subprocess.Popen:
    with open(log, "wb") as f:
        return subprocess.Popen([str(ROTORPIPE), "run", str(yml), "--out", str(out), *extra], env=cli_env(),
                                stdout=f, stderr=subprocess.STDOUT, start_new_session=True)


def _kill_group(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)


def test_worker_killed_mid_task_run_completes_and_equals_clean_run(faults_setup, tmp_path):
    """SIGKILL one worker process twice while tasks run; the nanny restarts it, dask retries the task."""
    from distributed import Client

    yml, reference = faults_setup
    out, log = tmp_path / "out", tmp_path / "run.log"
    (tmp_path / "dask").mkdir()
    with dask_processes(tmp_path / "dask", n_workers=2) as (sched_file, _, logs):
        proc = _start(yml, out, log, "--scheduler-file", str(sched_file))
        try:
            kills = 0
            with Client(scheduler_file=str(sched_file), timeout="30s") as client:
                for threshold in (2, 8):
                    _wait(lambda t=threshold: (done_count(out / "store.zarr") or 0) >= t, proc, f"{threshold} done", log)
                    pids = client.run(os.getpid)  # {worker address: pid of the worker process}
                    victim = sorted(pids.values())[kills % len(pids)]
                    os.kill(victim, signal.SIGKILL)
                    kills += 1
            proc.wait(timeout=WAIT_S)
        finally:
            _kill_group(proc)
        assert proc.returncode == 0, log.read_text()
    assert kills == 2
    assert_same_arrays(read_arrays(out / "store.zarr"), reference, "after killed workers: ")


def test_client_interrupted_or_killed_at_random_moments_then_resumed(faults_setup, tmp_path):
    """Four runs on one output, each stopped mid-sweep; the fifth finishes and equals a clean run.

    Run k is stopped at a random moment (up to STOP_JITTER_S) after the store holds
    TARGETS[k] done segments, so every stop lands while segments remain, however
    fast or loaded the machine; a stop that still comes too late fails the test
    instead of being skipped. The last SIGINT goes to the whole process group, as a
    terminal's Ctrl-C does: the workers must leave it to the client (no traceback of theirs).
    """
    yml, reference = faults_setup
    out = tmp_path / "out"
    rng = np.random.default_rng(SEED)
    stops = ((signal.SIGINT, False), (signal.SIGTERM, False), (signal.SIGKILL, True), (signal.SIGINT, True))
    for k, (sig, to_group) in enumerate(stops):
        log = tmp_path / f"run{k}.log"
        proc = _start(yml, out, log, "--workers", "2")
        try:
            _wait(lambda: (done_count(out / "store.zarr") or 0) >= TARGETS[k], proc,
                  f"{TARGETS[k]} segments done", log)
            time.sleep(float(rng.uniform(0.0, STOP_JITTER_S)))
            assert proc.poll() is None, f"run {k} finished before the {sig.name} landed\n{log.read_text()}"
            if to_group:
                os.killpg(proc.pid, sig)  # the client and its local cluster's workers
            else:
                proc.send_signal(sig)  # only the client: it must shut its cluster down itself
            proc.wait(timeout=WAIT_S)
        finally:
            _kill_group(proc)
        text = log.read_text()
        assert group_gone(proc.pid), f"processes outlived {sig.name}\n{text}"
        assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
        done = done_count(out / "store.zarr")
        assert done is not None and TARGETS[k] <= done < N_TASKS, (k, done, text)  # stopped mid-run
        if sig == signal.SIGKILL:
            assert proc.returncode == -signal.SIGKILL
        else:
            assert proc.returncode == 130, text
            assert RESUME_HINT in flat(text), text
            assert not (out / LOCK_NAME).exists(), "a clean interruption must release the lock"
    final = run_cli("run", yml, "--out", out, "--workers", "2")
    assert final.returncode == 0, describe(final)
    assert_same_arrays(read_arrays(out / "store.zarr"), reference, "after interruptions: ")


def test_second_run_is_refused_naming_the_holder_then_takes_over_a_dead_lock(faults_setup, tmp_path):
    yml, reference = faults_setup
    out, log = tmp_path / "out", tmp_path / "first.log"
    first = _start(yml, out, log, "--workers", "1")
    try:
        _wait(lambda: (out / LOCK_NAME).is_file() and done_count(out / "store.zarr") is not None, first, "the lock", log)
        second = run_cli("run", yml, "--out", out, "--workers", "1")
        assert second.returncode == 2, describe(second)
        message = flat(second.stderr)
        assert f"host {socket.gethostname()}, pid {first.pid}" in message, message
        assert "Traceback" not in second.stderr and len(second.stderr.strip().splitlines()) == 1
        assert first.poll() is None, "the refused run must not disturb the running one"
        os.killpg(first.pid, signal.SIGKILL)
        first.wait(timeout=30)
    finally:
        _kill_group(first)
    assert json.loads((out / LOCK_NAME).read_text())["pid"] == first.pid  # left behind by SIGKILL
    third = run_cli("run", yml, "--out", out, "--workers", "2")
    assert third.returncode == 0, describe(third)
    assert_same_arrays(read_arrays(out / "store.zarr"), reference, "after a stale lock: ")


@pytest.mark.parametrize(
    "content",
    [json.dumps({"host": socket.gethostname(), "pid": 999999}), json.dumps({"host": "elsewhere", "pid": 1}),
     "{not json", ""],
    ids=["dead-local-pid", "other-host", "garbage", "empty"],
)
def test_a_lock_file_nobody_holds_is_taken_whatever_it_says(tmp_path, content):
    lock = tmp_path / LOCK_NAME
    lock.write_text(content)
    with output_lock(tmp_path):
        assert json.loads(lock.read_text()) == {"host": socket.gethostname(), "pid": os.getpid()}
    assert not lock.exists()


def test_a_held_lock_is_refused_naming_the_holder_and_released_when_it_dies(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys, time; from pathlib import Path; from pipeline.store.lock import output_lock\n"
         "with output_lock(Path(sys.argv[1])):\n    print('held', flush=True); time.sleep(60)", str(tmp_path)],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(StoreError, match=f"host {socket.gethostname()}, pid {holder.pid}"):
            with output_lock(tmp_path):
                pass
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == holder.pid  # untouched
        holder.kill()
        holder.wait(timeout=30)
        with output_lock(tmp_path):  # the kernel released the dead holder's lock
            pass
    finally:
        holder.kill()
        holder.wait(timeout=30)
