"""Resume: a run killed with SIGKILL (client and workers) completes on the next run, bit for bit."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time

import numpy as np
import pytest
import zarr

from conftest import (COMPARED_ARRAYS, LONG_TASKS, ROTORPIPE, done_count, group_gone, assert_same_arrays, cli_env, describe, flat,
                      read_arrays, run_cli, sweep_only)
from pipeline.execute.cluster import connect
from pipeline.store.lock import LOCK_NAME
from rotorkernel import DIVERGED, NOT_RUN

N_TASKS = LONG_TASKS
#: Bound on the killed run reaching a partial store.
PARTIAL_TIMEOUT_S = 120.0


@pytest.fixture(scope="module")
def resume_setup(long_reference):
    """The long study's file, Study, uninterrupted reference store and its arrays (the session's,
    tests/pipeline/conftest.py), and a 2-worker connection."""
    with connect(long_reference.study, workers=2) as conn:
        yield long_reference.yaml, long_reference.study, long_reference.store, long_reference.arrays, conn


def test_resume_after_sigkill(resume_setup, tmp_path):
    yml, study, _, reference, _ = resume_setup
    out = tmp_path / "out"
    store = out / "store.zarr"
    log = tmp_path / "killed.log"
    with open(log, "wb") as f:
        proc = subprocess.Popen([str(ROTORPIPE), "run", str(yml), "--out", str(out), "--workers", "2"],
                                env=cli_env(), stdout=f, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + PARTIAL_TIMEOUT_S
        while True:
            n = done_count(store)
            if n is not None and 0 < n < N_TASKS:
                break
            assert proc.poll() is None, f"the run ended before it could be killed (done {n})\n{log.read_text()}"
            assert time.monotonic() < deadline, f"no partial store within {PARTIAL_TIMEOUT_S} s\n{log.read_text()}"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)  # the client and its local cluster's workers
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    assert group_gone(proc.pid), "worker processes outlived SIGKILL of their process group"
    assert proc.returncode == -signal.SIGKILL

    partial = read_arrays(store)
    k = int(partial["done"].sum())
    assert 0 < k < N_TASKS, f"{k} of {N_TASKS} segments done after the kill"
    assert np.any(partial["status"] == NOT_RUN)
    lock = out / LOCK_NAME
    assert lock.is_file(), "SIGKILL cannot release the lock: it must still be there"
    assert json.loads(lock.read_text())["pid"] == proc.pid

    # run again, without any cleanup: the stale lock is taken over and only the rest is computed
    again = run_cli("run", yml, "--out", out, "--workers", "2")
    assert again.returncode == 0, describe(again)
    assert f"computed {N_TASKS - k} segments ({k} already stored)" in flat(again.stdout), describe(again)
    assert_same_arrays(read_arrays(store), reference, "resumed run vs uninterrupted run: ")
    assert not list(out.glob(f"{LOCK_NAME}*")), "lock files left behind"
    assert (out / "manifest.json").is_file()


def test_resume_continues_from_stored_states(resume_setup, tmp_path):
    """Forget the tail of each cell in a finished store: recomputing it from the stored states gives the same bits.

    Cell p = 1 resumes after an OK point; cell p = 3 after a diverged one, so the resumed
    segment must restart from the initial state with status RESTARTED, as the uninterrupted
    chain did.
    """
    _, study, ref_store, reference, conn = resume_setup
    first_lost = {0: 3, 1: 6}  # cell ip -> first segment whose data are dropped
    sp = study.segment_points
    assert reference["status"][0, 1, first_lost[1] * sp - 1] == DIVERGED, reference["status"]
    out = tmp_path / "out"
    shutil.copytree(ref_store, out / "store.zarr")
    g = zarr.open_group(str(out / "store.zarr"), mode="r+", zarr_format=3)
    for ip, seg in first_lost.items():
        a = seg * sp
        g["done"][0, ip, seg:] = 0
        g["status"][0, ip, a:] = NOT_RUN
        for name in ("section", "final_state", "start_state", "lyapunov"):
            g[name][0, ip, a:] = np.nan
    assert int(np.asarray(g["done"][...]).sum()) == N_TASKS - (8 - 3) - (8 - 6)

    store = sweep_only(study, out, conn)
    assert_same_arrays(read_arrays(store, COMPARED_ARRAYS), reference, "resumed from stored states: ")
