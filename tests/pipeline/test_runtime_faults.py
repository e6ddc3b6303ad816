"""Runtime faults, injected for real: the disk full (a small tmpfs in a private mount namespace),
the output made read-only mid-run, the dask scheduler SIGKILLed, every worker of a task killed.

Each fault must be reported in one line with exit code 3, saying what happened, what is
kept and what to do; after the cause is gone the same command resumes, and the store ends
bitwise equal to a clean run's.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import (LONG_TASKS, RESULT_ARRAYS, ROTORPIPE, assert_same_arrays, assert_same_report, cli_env,
                      cluster_logs, dask_processes, describe, done_count, flat, read_arrays, run_cli, tree_digest)
from pipeline.execute.faults import EXIT_FAULT

#: Bound on one scenario (several CLI runs on a loaded machine).
SCENARIO_TIMEOUT_S = 1200
#: Bound on waiting for a run to reach a state.
WAIT_S = 600.0
#: Size of the tmpfs after the cause is fixed: far more than any of these runs writes.
ROOMY = "64m"
#: tmpfs sizes measured on the tiny study's files (tmpfs counts whole 4 KiB pages per file):
#: the empty store takes 112 KiB, each segment about 24 KiB more, the complete store 468 KiB and
#: the whole output (figures included) 1392 KiB.
TMPFS_CREATION = "64k"   # less than the empty store: the creation fails
TMPFS_SWEEP = "172k"     # the empty store, the lock and about two segments
TMPFS_REPORT = "800k"    # the complete store, the lock and a part of the figures
FAULT_LINE = "error: "


def _namespaces() -> str | None:
    """None if this process can mount a tmpfs in a private mount namespace, else why not."""
    if os.geteuid() != 0:
        return "mounting a tmpfs in a private mount namespace needs root"
    if shutil.which("unshare") is None:
        return "unshare(1) is not installed"
    probe = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c",
                            "mount -t tmpfs -o size=64k tmpfs /mnt"], capture_output=True, text=True)
    return None if probe.returncode == 0 else f"unshare -m cannot mount a tmpfs here: {probe.stderr.strip()}"


def _require_namespaces() -> None:
    why = _namespaces()
    if why is not None:
        if os.environ.get("CI"):
            pytest.fail(f"in CI these faults must be injected: {why}")
        pytest.skip(why)


def _in_namespace(script: str, env: dict[str, str], timeout: float = SCENARIO_TIMEOUT_S) -> subprocess.CompletedProcess:
    """Run a bash ``script`` in a private mount namespace (its mounts vanish with it)."""
    return subprocess.run(["unshare", "-m", "--propagation", "private", "bash", "-c", "set -u\n" + script],
                          env={**cli_env(), **env}, capture_output=True, text=True, timeout=timeout)


def _result(logs: Path, k: int) -> tuple[int, str, str]:
    return (int((logs / f"{k}.rc").read_text()), (logs / f"{k}.out").read_text(), (logs / f"{k}.err").read_text())


def _assert_one_line_fault(rc: int, stdout: str, stderr: str, *phrases: str) -> str:
    text = f"exit {rc}\n--- stdout\n{stdout}\n--- stderr\n{stderr}"
    assert rc == EXIT_FAULT, text
    assert "Traceback" not in stderr + stdout, text
    lines = [line for line in stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith(FAULT_LINE)]
    assert len(errors) == 1, text
    message = flat(stderr[stderr.index(FAULT_LINE):])
    for phrase in phrases:
        assert phrase in message, f"{phrase!r} missing from: {message}"
    print(f"fault message: {message}")  # shown with pytest -rP, for the record
    return message


def _assert_store_equal(store: Path, reference: Path, what: str) -> None:
    """Bitwise: every result array read back, and the bytes of every result chunk file."""
    assert_same_arrays(read_arrays(store), read_arrays(reference), what)
    for name in RESULT_ARRAYS:
        assert tree_digest(store / name) == tree_digest(reference / name), f"{what}{name} chunk files differ"


TMPFS_SCRIPT = """
mount -t tmpfs -o size="$SIZE" tmpfs "$OUT"
"$RP" run "$YML" --out "$OUT" --workers 2 >"$LOGS/1.out" 2>"$LOGS/1.err"; echo $? >"$LOGS/1.rc"
df -k "$OUT" >"$LOGS/df"
mount -o remount,size="$ROOMY" "$OUT"
"$RP" run "$YML" --out "$OUT" --workers 2 >"$LOGS/2.out" 2>"$LOGS/2.err"; echo $? >"$LOGS/2.rc"
cp -a "$OUT/." "$KEEP/"
"""


@pytest.mark.parametrize("size, stage", [(TMPFS_CREATION, "creation"), (TMPFS_SWEEP, "sweep"),
                                         (TMPFS_REPORT, "report")])
def test_disk_full_is_one_line_then_the_same_command_resumes(tiny_reference, tmp_path, size, stage):
    _require_namespaces()
    out, logs, keep = tmp_path / "mnt", tmp_path / "logs", tmp_path / "keep"
    for d in (out, logs, keep):
        d.mkdir()
    proc = _in_namespace(TMPFS_SCRIPT, {"SIZE": size, "OUT": str(out), "RP": str(ROTORPIPE), "LOGS": str(logs),
                                        "YML": str(tiny_reference.yaml), "KEEP": str(keep), "ROOMY": ROOMY})
    assert proc.returncode == 0, proc.stderr
    n = len(tiny_reference.arrays["done"].ravel())
    phrases = {"creation": ["no space left on device", "nothing was computed yet",
                            "free space and run the same command again to resume"],
               "sweep": ["no space left on device writing", "segments are stored in", "free space and run the same "
                         "command again to resume"],
               "report": ["no space left on device writing", f"all {n} segments are stored in",
                          "the report in", "may be incomplete"]}[stage]
    message = _assert_one_line_fault(*_result(logs, 1), *phrases)
    if stage == "sweep":
        assert f"{n} of {n} segments" not in message and f"all {n}" not in message, message
    rc, stdout, stderr = _result(logs, 2)
    assert rc == 0, f"exit {rc}\n{stdout}\n{stderr}"
    if stage == "report":
        assert f"all {n} segments were already stored; report rewritten" in flat(stdout), stdout
        assert_same_report(keep, tiny_reference.out)
    _assert_store_equal(keep / "store.zarr", tiny_reference.store, f"after disk full ({stage}): ")


READ_ONLY_DRIVER = r"""
import os, subprocess, sys, time
sys.path[:0] = [os.environ["TESTS"], os.path.dirname(os.environ["TESTS"])]  # as pytest sees them
from conftest import done_count
out, logs = os.environ["OUT"], os.environ["LOGS"]
store = os.path.join(out, "store.zarr")
def run(k):
    with open(f"{logs}/{k}.out", "w") as o, open(f"{logs}/{k}.err", "w") as e:
        return subprocess.Popen([os.environ["RP"], "run", os.environ["YML"], "--out", out, "--workers", "2"],
                                stdout=o, stderr=e)
first = run(1)
deadline = time.monotonic() + float(os.environ["WAIT"])
while (done_count(store) or 0) < int(os.environ["AFTER"]):
    assert first.poll() is None and time.monotonic() < deadline, "the run ended before the fault"
    time.sleep(0.05)
subprocess.run(["mount", "--bind", store, store], check=True)
while subprocess.run(["mount", "-o", "remount,bind,ro", store]).returncode != 0:  # busy while a chunk is open
    time.sleep(0.01)
open(f"{logs}/1.rc", "w").write(str(first.wait()))
subprocess.run(["umount", store], check=True)  # writable again
second = run(2)
open(f"{logs}/2.rc", "w").write(str(second.wait()))
"""


def test_output_made_read_only_mid_run_is_one_line_then_resumes(long_reference, tmp_path):
    _require_namespaces()
    yml, reference = long_reference.yaml, long_reference.store
    out, logs = tmp_path / "out", tmp_path / "logs"
    logs.mkdir()
    proc = _in_namespace(f'"{sys.executable}" -c "$DRIVER"',
                         {"DRIVER": READ_ONLY_DRIVER, "OUT": str(out), "LOGS": str(logs), "RP": str(ROTORPIPE),
                          "YML": str(yml), "AFTER": "3", "WAIT": str(WAIT_S),
                          "TESTS": str(Path(__file__).parent)})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    message = _assert_one_line_fault(*_result(logs, 1), "read-only", "segments are stored in",
                                     "make the output writable again and run the same command again to resume")
    assert f"{LONG_TASKS} of {LONG_TASKS}" not in message
    rc, stdout, stderr = _result(logs, 2)
    assert rc == 0, f"exit {rc}\n{stdout}\n{stderr}"
    _assert_store_equal(out / "store.zarr", reference, "after a read-only output: ")


def _start_run(yml: Path, out: Path, log: Path, *extra: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    with open(log, "wb") as f:
        return subprocess.Popen([str(ROTORPIPE), "run", str(yml), "--out", str(out), *extra],
                                env={**cli_env(), **(env or {})}, stdout=subprocess.PIPE, stderr=f,
                                start_new_session=True)


#: Directory of the start-up hook that makes the lost-scheduler race happen every time (its docstring says how).
BATCHED_RACE = Path(__file__).parent / "batched_race"


def _batched_race_env(marker: Path) -> dict[str, str]:
    """Environment of a run in which a client message waits in the batched stream when the scheduler dies."""
    path = os.pathsep.join(p for p in (str(BATCHED_RACE), os.environ.get("PYTHONPATH", "")) if p)
    return {"PYTHONPATH": path, "ROTORPIPE_TEST_RACE_MARKER": str(marker)}


def _wait_done(out: Path, at_least: int, proc: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + WAIT_S
    while (done_count(out / "store.zarr") or 0) < at_least:
        assert proc.poll() is None, f"the run ended before {at_least} segments were done\n{log.read_text()}"
        assert time.monotonic() < deadline, f"timed out waiting for {at_least} segments"
        time.sleep(0.02)


def test_scheduler_killed_mid_run_is_one_line_then_resumes_on_a_new_one(long_reference, tmp_path):
    """With a client message waiting in the batched stream when the scheduler dies, which distributed
    logs with a CommClosedError traceback: the log record must not reach the terminal."""
    yml, reference = long_reference.yaml, long_reference.store
    out, log, race = tmp_path / "out", tmp_path / "run.log", tmp_path / "race"
    (tmp_path / "dask1").mkdir()
    with dask_processes(tmp_path / "dask1", n_workers=2) as (sched_file, procs, logs):
        proc = _start_run(yml, out, log, "--scheduler-file", str(sched_file), env=_batched_race_env(race))
        try:
            _wait_done(out, 3, proc, log)
            os.killpg(procs[0].pid, signal.SIGKILL)  # the scheduler (its own process group)
            stdout, _ = proc.communicate(timeout=WAIT_S)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
        stderr = log.read_text()
    assert race.is_file(), "the race was not provoked: no batched write on the closed comm\n" + stderr
    message = _assert_one_line_fault(proc.returncode, stdout.decode(), stderr, "lost the connection to the dask "
                                     "scheduler", "segments are stored in", "run the same command again to resume")
    assert f"{LONG_TASKS} of {LONG_TASKS}" not in message, message
    (tmp_path / "dask2").mkdir()
    with dask_processes(tmp_path / "dask2", n_workers=2) as (sched_file, _, logs):
        again = run_cli("run", yml, "--out", out, "--scheduler-file", sched_file)
        assert again.returncode == 0, describe(again) + cluster_logs(logs)
    _assert_store_equal(out / "store.zarr", reference, "after a lost scheduler: ")


def test_every_worker_of_a_task_killed_names_the_segment_then_resumes(long_reference, tmp_path):
    """With no failure allowed, the worker killed while it runs a task takes the task with it."""
    from distributed import Client

    yml, reference = long_reference.yaml, long_reference.store
    out, log = tmp_path / "out", tmp_path / "run.log"
    (tmp_path / "dask").mkdir()
    env = {"DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}
    with dask_processes(tmp_path / "dask", n_workers=2, env=env) as (sched_file, _, logs):
        proc = _start_run(yml, out, log, "--scheduler-file", str(sched_file))
        try:
            _wait_done(out, 2, proc, log)
            with Client(scheduler_file=str(sched_file), timeout="30s") as client:
                deadline = time.monotonic() + WAIT_S
                while not (busy := [w for w, keys in client.processing().items() if keys]):
                    assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
                    time.sleep(0.01)
                victim = client.run(os.getpid, workers=busy[:1])[busy[0]]
                os.kill(victim, signal.SIGKILL)
            stdout, _ = proc.communicate(timeout=WAIT_S)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
        stderr = log.read_text()
    message = _assert_one_line_fault(proc.returncode, stdout.decode(), stderr, "every worker that ran segment z0-p",
                                     "died while running it", "segments are stored in",
                                     "run the same command again to resume")
    assert "zeta0 = 0.05" in message, message
    again = run_cli("run", yml, "--out", out, "--workers", "2")
    assert again.returncode == 0, describe(again)
    _assert_store_equal(out / "store.zarr", reference, "after a killed task: ")


def test_every_worker_lost_is_one_line_once_the_scheduler_gives_up_then_resumes(long_reference, tmp_path):
    """Both workers (and their nannies) SIGKILLed: the scheduler fails the waiting tasks after its
    no-workers-timeout, and the run says so."""
    yml, reference = long_reference.yaml, long_reference.store
    out, log = tmp_path / "out", tmp_path / "run.log"
    (tmp_path / "dask").mkdir()
    env = {"DASK_DISTRIBUTED__SCHEDULER__NO_WORKERS_TIMEOUT": "3s"}
    with dask_processes(tmp_path / "dask", n_workers=2, env=env) as (sched_file, procs, logs):
        proc = _start_run(yml, out, log, "--scheduler-file", str(sched_file))
        try:
            _wait_done(out, 2, proc, log)
            for worker in procs[1:]:
                os.killpg(worker.pid, signal.SIGKILL)  # the nanny and its worker process
            stdout, _ = proc.communicate(timeout=WAIT_S)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
        stderr = log.read_text()
    message = _assert_one_line_fault(proc.returncode, stdout.decode(), stderr, "no dask worker was left to run "
                                     "segment z0-p", "every worker was lost", "segments are stored in",
                                     "start workers (dask worker ADDRESS) and run the same command again to resume")
    assert f"{LONG_TASKS} of {LONG_TASKS}" not in message, message
    again = run_cli("run", yml, "--out", out, "--workers", "2")
    assert again.returncode == 0, describe(again)
    _assert_store_equal(out / "store.zarr", reference, "after every worker was lost: ")
