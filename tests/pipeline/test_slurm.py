"""``execution.cluster.kind: slurm`` against a real single-node SLURM on localhost (see slurm_local).

Where SLURM cannot be installed or started, these tests skip with the reason;
with ``ROTORPIPE_REQUIRE_SLURM=1`` (set by ``.ci/run``) they fail instead.
"""

from __future__ import annotations

import os
import re
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import (LONGER, LONG_TASKS, ROTORPIPE, SMOKE, assert_same_arrays, cli_env, describe, done_count,
                      flat, read_arrays, run_cli, study_data, write_study)
from pipeline.execute.cluster import submission_error
from pipeline.store.layout import store_path
from slurm_local import SlurmUnavailable, local_slurm

#: Environment variable that turns a missing SLURM into a failure (CI).
REQUIRE_ENV = "ROTORPIPE_REQUIRE_SLURM"
#: Batch jobs of each run: one single-threaded dask worker each.
JOBS = 2
#: Memory of one worker job; the node offers NODE_MEMORY_MIB, so two fit.
JOB_MEMORY = "1GiB"
#: Memory no job on the test node can have (it offers 4 GiB), so sbatch refuses the job.
REFUSED_MEMORY = "64GiB"
#: Bound on waiting for a run to reach a given state, seconds.
WAIT_S = 120.0
#: A refused sbatch must be reported well before the old 120 s worker timeout.
REFUSAL_BOUND_S = 30.0


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    """A running single-node SLURM (munged, slurmctld, slurmd), stopped by PID after the module."""
    pytest.importorskip("dask_jobqueue", reason="dask-jobqueue is not installed (pip install -e '.[hpc]')")
    try:
        with local_slurm(tmp_path_factory.mktemp("slurm")) as cluster:
            yield cluster
    except SlurmUnavailable as exc:
        if os.environ.get(REQUIRE_ENV) == "1":
            pytest.fail(f"SLURM is required here ({REQUIRE_ENV}=1) but unavailable: {exc}")
        pytest.skip(f"no local SLURM: {exc}")


def _cluster(slurm, root: Path, memory: str = JOB_MEMORY) -> dict:
    """The study's ``execution`` block for this SLURM: JOBS single-core jobs, logs under ``root``."""
    logs = root / "job-logs"
    logs.mkdir(parents=True, exist_ok=True)
    return {"cluster": {"kind": "slurm", "jobs": JOBS,
                        "options": {"cores": 1, "processes": 1, "memory": memory, "walltime": "00:15:00",
                                    "queue": slurm.partition, "log_directory": str(logs),
                                    "local_directory": str(root / "worker-space"),
                                    # any free port: a shared machine's 8787 may be taken (a warning on stderr)
                                    "scheduler_options": {"dashboard_address": ":0"}}}}


def _smoke_with(execution: dict) -> dict:
    data = yaml.safe_load(SMOKE.read_text(encoding="utf-8"))
    data["execution"] = execution
    return data


def _took_part(stdout: str) -> int:
    """Workers that took part, from the run summary; says how many were requested when that differs."""
    m = re.search(r"computed \d+ segments \(0 already stored\) on (\d+) workers( \((\d+) requested\))? in", flat(stdout))
    assert m, stdout
    n = int(m.group(1))
    assert (m.group(3) is None) == (n == JOBS) and (m.group(3) is None or int(m.group(3)) == JOBS), stdout
    return n


def _queue_empty(slurm, timeout: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not slurm.jobs():
            return True
        time.sleep(0.3)
    return False


def test_smoke_study_on_slurm_equals_local_run(slurm, smoke_run, tmp_path):
    yml = write_study(tmp_path / "smoke-slurm.yaml", _smoke_with(_cluster(slurm, tmp_path)))
    proc = run_cli("run", yml, "--out", tmp_path / "out")
    assert proc.returncode == 0, describe(proc) + slurm.logs()
    took_part = _took_part(proc.stdout)
    assert 1 <= took_part <= JOBS, describe(proc)
    assert_same_arrays(read_arrays(store_path(tmp_path / "out")), read_arrays(store_path(smoke_run)),
                       "slurm run vs local run: ")
    assert _queue_empty(slurm), f"batch jobs left after the run: {slurm.jobs()}"


def _wait(pred, proc: subprocess.Popen, what: str, log: Path):
    deadline = time.monotonic() + WAIT_S
    while not (value := pred()):
        assert proc.poll() is None, f"the run ended before {what}\n{log.read_text()}"
        assert time.monotonic() < deadline, f"timed out waiting for {what}\n{log.read_text()}"
        time.sleep(0.1)
    return value


def test_worker_job_cancelled_mid_run_run_completes_with_nothing_lost(slurm, longer_reference, tmp_path):
    """The longer study (about 5 s on 2 workers, so the cancel lands mid-run) on the batch jobs."""
    yml = write_study(tmp_path / "cancel.yaml", study_data(LONGER, execution=_cluster(slurm, tmp_path)))
    out, log = tmp_path / "out", tmp_path / "run.log"
    with open(log, "wb") as f:
        proc = subprocess.Popen([str(ROTORPIPE), "run", str(yml), "--out", str(out)], env=cli_env(),
                                stdout=f, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        running = _wait(lambda: (len(r := slurm.jobs("RUNNING")) == JOBS and (done_count(store_path(out)) or 0) >= 1
                                 and r), proc, "both jobs running and a segment stored", log)
        done_at_cancel = done_count(store_path(out))
        cancel = slurm.command("scancel", running[0])
        assert cancel.returncode == 0, cancel.stderr
        assert done_at_cancel is not None and done_at_cancel < LONG_TASKS, f"not mid-run: {done_at_cancel} done"
        proc.wait(timeout=WAIT_S * 2)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    text = log.read_text()
    assert proc.returncode == 0, f"exit {proc.returncode}\n{text}\n{slurm.logs()}"
    assert _took_part(text) >= 1
    assert running[0] not in slurm.jobs(), "the cancelled job is still queued"
    arrays = read_arrays(store_path(out))
    assert np.all(arrays["done"] == 1)
    assert_same_arrays(arrays, longer_reference.arrays, "run with a cancelled job vs clean run: ")
    again = run_cli("run", yml, "--out", out)
    assert again.returncode == 0 and f"all {LONG_TASKS} segments were already stored" in flat(again.stdout), describe(again)
    assert _queue_empty(slurm), f"batch jobs left after the runs: {slurm.jobs()}"


def test_refused_sbatch_is_reported_at_once_in_one_line_with_slurms_message(slurm, tmp_path):
    """A job asking for more memory than the node has: sbatch refuses it; the run says so within seconds."""
    yml = write_study(tmp_path / "refused.yaml", _smoke_with(_cluster(slurm, tmp_path, memory=REFUSED_MEMORY)))
    t0 = time.monotonic()
    proc = run_cli("run", yml, "--out", tmp_path / "out")
    elapsed = time.monotonic() - t0
    assert proc.returncode == 2, describe(proc)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, describe(proc)
    assert lines[0].startswith("error: execution.cluster.kind = 'slurm': sbatch refused the worker job"), lines[0]
    assert "Memory specification can not be satisfied" in lines[0], lines[0]  # SLURM's own words
    assert elapsed < REFUSAL_BOUND_S, f"took {elapsed:.0f} s"
    assert not (tmp_path / "out").exists(), "a refused run left an output directory"
    assert slurm.jobs() == []


def test_submission_error_keeps_the_batch_systems_words_on_one_line():
    """dask-jobqueue's failed-command text (as of 0.9) -> only the submit command's stderr, joined."""
    text = ("Command exited with non-zero exit code.\nExit code: 1\nCommand:\nsbatch /tmp/job.sh\nstdout:\n\n"
            "stderr:\nsbatch: error: Memory specification can not be satisfied\n"
            "sbatch: error: Batch job submission failed: Requested node configuration is not available\n\n")
    assert submission_error(text) == ("sbatch: error: Memory specification can not be satisfied; sbatch: error: "
                                      "Batch job submission failed: Requested node configuration is not available")
    assert submission_error("qsub: unknown queue\n") == "qsub: unknown queue"
