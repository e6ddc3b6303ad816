"""Shared helpers and session-scoped runs for the pipeline's end-to-end tests.

Everything here is real: study YAML files on disk, zarr stores in temporary
directories, dask LocalClusters / scheduler and worker processes, and the
``rotorpipe`` console script run in subprocesses.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
import zarr

from session_builds import built_once

from pipeline.execute.chains import execute
from pipeline.execute.cluster import connect
from pipeline.plan.sweep import plan
from pipeline.stages.chain import pending_chains
from pipeline.commands.run import RunOptions, run_study
from pipeline.stages.base import After
from pipeline.store.layout import open_store, prepare_store, store_path
from pipeline.study.study import Study, load_study, study_from_data

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
ROTORPIPE = BIN / "rotorpipe"
DASK = BIN / "dask"
SMOKE = REPO / "jobs" / "smoke.yaml"
CHART_DEMO = REPO / "jobs" / "chart-demo.yaml"

#: The arrays the sweep computes; equal studies must give them bit for bit.
RESULT_ARRAYS = ("section", "final_state", "start_state", "status", "lyapunov", "steps_per_rev",
                 "error_estimate", "refined")
#: ... plus the bookkeeping array that must agree once a run is complete.
COMPARED_ARRAYS = RESULT_ARRAYS + ("done",)
#: Wall-clock bound of one CLI subprocess (a hang fails the test instead of the session).
CLI_TIMEOUT_S = 240

#: A tiny study: 2 cells x 9 s-points, seconds to run. The huge unbalance b makes
#: some points diverge and the next ones restart (p = 1: s = 0.8 diverges at the
#: end of segment 1 when segment_points is 3, so segment 2 starts RESTARTED; p = 3:
#: s = 1.0 and 1.2 diverge inside segment 2), so continuation across segment
#: boundaries is exercised on every status, not only on OK. It runs at a fixed step
#: (max_steps_per_rev = steps_per_rev) and restarts from the initial state after a
#: divergence, the behaviour before refinement; TINY_REFINED exercises refinement.
TINY: dict[str, Any] = {
    "name": "tiny",
    "model": {"b": 3000.0},
    "grid": {"zeta0": [0.05], "p": [1, 3], "s": [0.05, 0.1, 0.2, 0.3, 0.5, 0.8, 1.0, 1.2, 1.5]},
    "numerics": {"steps_per_rev": 200, "transient_revs": 20, "record_revs": 10, "lyapunov": True,
                 "max_steps_per_rev": 200, "after_divergence": "initial"},
    "segment_points": 3,
    "report": {"s_window": [0.5, 1.5]},
    "figures": {
        "bifurcation": {"zeta0": 0.05, "p": 3},
        "detail": {"zeta0": 0.05, "p": 3, "s": [1.5]},
        "forces": {"zeta0": 0.05, "s": 1.5},
        "detail_revs": 2,
    },
}


def study_data(base: dict[str, Any] = TINY, **changes: Any) -> dict[str, Any]:
    """A deep copy of ``base`` with top-level keys replaced (``numerics`` entries are merged)."""
    data = copy.deepcopy(base)
    for key, value in changes.items():
        if key == "numerics":
            data["numerics"] = {**data["numerics"], **value}
        else:
            data[key] = value
    return data


#: The tiny study with refinement up to 400 steps per revolution and the study default
#: after_divergence = continue: p = 1 refines s = 0.5 and 0.8 to 400 and passes; p = 3
#: still diverges at 400 at s = 1.0, the last point of the first segment of 7, so the
#: second segment starts CONTINUED from s = 1.0's start state.
TINY_REFINED: dict[str, Any] = study_data(
    TINY, name="tiny-refined", segment_points=7,
    numerics={"max_steps_per_rev": 400, "after_divergence": "continue"})


#: 2 cells x 16 s-points in segments of 2: 16 tasks of ~0.3 s each, a few seconds on 2 workers,
#: long enough for faults to land mid-run. With the tiny study's huge unbalance, p = 3 diverges
#: at s = 1.0, 1.1, 1.2 (indices 11-13) and restarts at s = 1.35: segment 5 ends on a diverged point.
LONG: dict[str, Any] = study_data(
    TINY,
    name="long",
    grid={"zeta0": [0.05], "p": [1, 3],
          "s": [0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.35, 1.5]},
    numerics={"steps_per_rev": 400, "transient_revs": 3000, "record_revs": 10, "max_steps_per_rev": 400},
    segment_points=2,
)
LONG_TASKS = 16
#: The long study with twice the transient: about 5 s on 2 workers, so that a stop or a cancelled
#: batch job lands mid-run (tests/pipeline/test_faults.py, test_slurm.py).
LONGER: dict[str, Any] = study_data(LONG, name="longer", numerics={"transient_revs": 6000})


#: Arrays of a store group that hold wall times: they differ between two runs of one computation.
TIMING = ("seconds",)


def run_in_process(stage, study, path: Path) -> list:
    """Every pending task of ``stage`` in this process, in order (an After argument is that task's result)."""
    results: dict = {}
    for task in stage.tasks(study, path, stage.pending(study, path)):
        results[task.key] = task.fn(*(results[a.key] if isinstance(a, After) else a for a in task.args))
    return list(results.values())


def group_arrays(store: Path, group: str) -> dict[str, np.ndarray]:
    """Every array of the store's ``group`` but its timings, read whole."""
    g = open_store(store, mode="r")[group]
    return {name: np.asarray(g[name][...]) for name in g.array_keys() if name not in TIMING}


def group_chunk_bytes(store: Path, group: str) -> dict[str, bytes]:
    """The bytes of every file of the store's ``group`` but its timings, by path inside the group."""
    root = Path(store) / group
    return {str(f.relative_to(root)): f.read_bytes() for f in sorted(root.rglob("*"))
            if f.is_file() and f.relative_to(root).parts[0] not in TIMING}


def done_count(store: Path) -> int | None:
    """Segments marked done, or None while the store is missing or mid-write."""
    try:
        return int(np.asarray(zarr.open_group(str(store), mode="r", zarr_format=3)["done"][...]).sum())
    except Exception:  # not created yet, or a chunk being written right now
        return None


def group_gone(pgid: int, timeout: float = 20.0) -> bool:
    """True once no process of group ``pgid`` is left (within ``timeout`` seconds)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory) -> Path:
    """jobs/smoke.yaml run once in-process (2 workers) for the whole session (:func:`built_once`);
    the output directory, shared by read-only tests."""
    root = built_once(tmp_path_factory, "smoke",
                      lambda d: run_study(load_study(SMOKE), RunOptions(d / "smoke", workers=2)))
    return root / "smoke"


@pytest.fixture(scope="session")
def chart_demo_run(tmp_path_factory) -> tuple[Path, str]:
    """``rotorpipe run jobs/chart-demo.yaml --workers 2`` once for the whole session (:func:`built_once`):
    its output directory and what it printed on stdout; read-only. Its report has more figures
    than ``pipeline.report.workers.SERIAL_FIGURES``, so they were drawn by the report's workers."""

    def build(root: Path) -> None:
        proc = run_cli("run", CHART_DEMO, "--out", root / "out", "--workers", "2", timeout=900)
        assert proc.returncode == 0, describe(proc)
        (root / "stdout.txt").write_text(proc.stdout, encoding="utf-8")

    root = built_once(tmp_path_factory, "chart-demo", build)
    return root / "out", (root / "stdout.txt").read_text(encoding="utf-8")


def write_study(path: Path, data: dict[str, Any]) -> Path:
    """Write ``data`` as a study YAML file at ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def cli_env() -> dict[str, str]:
    """Environment of CLI subprocesses: wide, colourless output that is easy to match."""
    return {**os.environ, "COLUMNS": "250", "NO_COLOR": "1", "TERM": "dumb"}


def run_cli(*args: str | Path, cwd: Path | None = None, timeout: float = CLI_TIMEOUT_S) -> subprocess.CompletedProcess:
    """Run ``rotorpipe ARGS`` to completion; returns the completed process (text output)."""
    return subprocess.run([str(ROTORPIPE), *map(str, args)], cwd=cwd or REPO, env=cli_env(),
                          capture_output=True, text=True, timeout=timeout)


def flat(text: str) -> str:
    """``text`` with every run of whitespace collapsed to one space (rich wraps long lines)."""
    return " ".join(text.split())


def describe(proc: subprocess.CompletedProcess) -> str:
    """Exit code and output of a finished subprocess, for assertion messages."""
    return f"exit {proc.returncode}\n--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"


def read_arrays(store: Path, names=COMPARED_ARRAYS) -> dict[str, np.ndarray]:
    """The named arrays of a store, read through zarr."""
    g = zarr.open_group(str(store), mode="r", zarr_format=3)
    return {name: np.asarray(g[name][...]) for name in names}


def assert_same_arrays(got: dict[str, np.ndarray], want: dict[str, np.ndarray], what: str = "") -> None:
    """Bitwise equality of every array (NaN at the same places counts as equal), and of dtypes."""
    assert got.keys() == want.keys()
    for name in want:
        a, b = got[name], want[name]
        assert a.dtype == b.dtype and a.shape == b.shape, f"{what}{name}: {a.dtype}{a.shape} != {b.dtype}{b.shape}"
        floats = a.dtype.kind == "f"
        if not np.array_equal(a, b, equal_nan=floats):
            same = (a == b) | (np.isnan(a) & np.isnan(b)) if floats else a == b
            bad = np.argwhere(~same)
            raise AssertionError(f"{what}{name} differs at {len(bad)} places, first {bad[0].tolist()}")
        assert a.tobytes() == b.tobytes(), f"{what}{name}: equal values but different bits (signed zero or NaN payload)"


def _undated_page(out: Path) -> str:
    """The report page of ``out`` with its store's creation time (the one date it shows) blanked."""
    from pipeline.store.meta import creation_time

    created = creation_time(zarr.open_group(str(out / "store.zarr"), mode="r").attrs.asdict())
    page = (out / "index.html").read_text(encoding="utf-8")
    assert created is not None and created in page, f"{out}: the page does not show its store's creation time"
    return page.replace(created, "<created>")


def assert_same_report(out: Path, reference: Path) -> None:
    """The reports of two runs (two stores) are equal byte for byte, but for the date each store was
    created, which the page shows: the manifests agree on every other artefact."""
    mine, theirs = (json.loads((d / "manifest.json").read_text()) for d in (out, reference))
    for m in (mine, theirs):
        m["artefacts"].pop("index.html")
    assert mine == theirs
    assert _undated_page(out) == _undated_page(reference)


def tree_digest(root: Path) -> dict[str, str]:
    """SHA-256 of every file under ``root`` by relative path (a bitwise fingerprint of a store)."""
    return {p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def sweep_only(study: Study, out: Path, conn) -> Path:
    """The sweep stage of ``run_study`` on an open connection: prepare the store, run the pending chains.

    No detail trajectories or report, so several variants can share one cluster.
    Returns the store's path.
    """
    the_plan = plan(study)
    path = store_path(out)
    prepare_store(path, study, the_plan)
    chains = pending_chains(open_store(path, mode="r"), the_plan)
    execute(conn, path, chains, lambda result: None)
    return path


def reference_store(root: Path, data: dict[str, Any], conn) -> tuple[Path, Study, Path, dict[str, np.ndarray]]:
    """Write study ``data`` under ``root`` and sweep it completely on ``conn``.

    Returns (study file, Study, store path, its arrays) of the uninterrupted run.
    """
    yml = write_study(root / f"{data['name']}.yaml", data)
    study = load_study(yml)
    store = sweep_only(study, root / "reference", conn)
    arrays = read_arrays(store)
    assert np.all(arrays["done"] == 1) and arrays["done"].size == len(plan(study).tasks)
    return yml, study, store, arrays


@dataclass(frozen=True)
class Reference:
    """A completed run of a study: its file, Study, output directory and arrays."""

    yaml: Path
    study: Study
    out: Path
    arrays: dict[str, np.ndarray]

    @property
    def store(self) -> Path:
        return store_path(self.out)


@pytest.fixture(scope="session")
def tiny_reference(tmp_path_factory) -> Reference:
    """The tiny study run once through ``run_study`` (embedded LocalCluster, 2 workers), once for
    the whole session (:func:`built_once`)."""

    def build(root: Path) -> None:
        summary = run_study(load_study(write_study(root / "tiny.yaml", TINY)), RunOptions(root / "out", workers=2))
        assert summary.computed == 6 and summary.skipped == 0, summary

    root = built_once(tmp_path_factory, "tiny-reference", build)
    yml, out = root / "tiny.yaml", root / "out"
    return Reference(yml, load_study(yml), out, read_arrays(store_path(out)))


def swept_reference(tmp_path_factory, data: dict[str, Any]) -> Reference:
    """Study ``data`` swept completely on a local cluster of 2 workers (:func:`reference_store`), once
    for the whole session (:func:`built_once`, in a folder named after the study); read-only."""

    def build(root: Path) -> None:
        with connect(study_from_data(data), workers=2) as conn:
            reference_store(root, data, conn)

    root = built_once(tmp_path_factory, data["name"], build)
    yml, out = root / f"{data['name']}.yaml", root / "reference"
    return Reference(yml, load_study(yml), out, read_arrays(store_path(out)))


@pytest.fixture(scope="session")
def long_reference(tmp_path_factory) -> Reference:
    """The long study's uninterrupted sweep, shared by the fault and resume tests."""
    return swept_reference(tmp_path_factory, LONG)


@pytest.fixture(scope="session")
def longer_reference(tmp_path_factory) -> Reference:
    """The longer study's uninterrupted sweep, shared by the fault and SLURM tests."""
    return swept_reference(tmp_path_factory, LONGER)


#: Bound on waiting for the scheduler file and the workers.
START_TIMEOUT_S = 60.0


def _spawn(args: list[str], cwd: Path, log: Path, env: dict[str, str] | None = None) -> subprocess.Popen:
    with open(log, "wb") as f:
        return subprocess.Popen([str(DASK), *args], cwd=cwd, env={**cli_env(), **(env or {})}, stdout=f,
                                stderr=subprocess.STDOUT, start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    """SIGTERM, then SIGKILL the process group of one process this module started."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # its own session: the nanny's worker process too
    except ProcessLookupError:
        pass
    proc.wait(timeout=10)


def cluster_logs(logs: list[Path]) -> str:
    return "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-3000:]}" for p in logs if p.exists())


@contextlib.contextmanager
def dask_processes(root: Path, n_workers: int = 2, env: dict[str, str] | None = None):
    """A real scheduler (random port, no dashboard) and ``n_workers`` single-threaded worker processes.

    ``env`` is added to the scheduler's environment (dask configuration, e.g. allowed failures).

    Yields (scheduler file, processes, logs). The workers run from their own
    directory, as on a real cluster; every process group is killed on exit.
    """
    cwd = root / "workers-cwd"
    cwd.mkdir()
    sched_file = root / "scheduler.json"
    procs: list[subprocess.Popen] = []
    logs = [root / "scheduler.log"] + [root / f"worker-{k}.log" for k in range(1, n_workers + 1)]
    try:
        procs.append(_spawn(["scheduler", "--scheduler-file", str(sched_file), "--port", "0", "--no-dashboard"],
                            cwd, logs[0], env))
        deadline = time.monotonic() + START_TIMEOUT_S
        while not (sched_file.is_file() and sched_file.stat().st_size > 0):
            assert procs[0].poll() is None, "the scheduler exited\n" + cluster_logs(logs)
            assert time.monotonic() < deadline, "no scheduler file\n" + cluster_logs(logs)
            time.sleep(0.1)
        for k in range(1, n_workers + 1):
            procs.append(_spawn(["worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                                 "--nworkers", "1", "--no-dashboard", "--name", f"w{k}"], cwd, logs[k]))
        from distributed import Client

        with Client(scheduler_file=str(sched_file), timeout="30s") as client:
            try:
                client.wait_for_workers(n_workers, timeout=START_TIMEOUT_S)
            except TimeoutError:
                pytest.fail(f"{n_workers} workers did not connect\n" + cluster_logs(logs))
            assert len(client.scheduler_info()["workers"]) == n_workers
        assert json.loads(sched_file.read_text())["address"].startswith("tcp://")
        yield sched_file, procs, logs
    finally:
        for proc in reversed(procs):
            _stop(proc)
