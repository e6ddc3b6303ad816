"""``rotorpipe run --scheduler-file`` on a real dask scheduler and two worker processes."""

from __future__ import annotations


import pytest

from conftest import assert_same_arrays, cluster_logs, dask_processes, describe, flat, read_arrays, run_cli

@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """A scheduler (random port, no dashboard) and two single-threaded workers, run from their own directory."""
    with dask_processes(tmp_path_factory.mktemp("dask"), n_workers=2) as cluster:
        yield cluster


def test_scheduler_file_run_equals_local_run(dask_cluster, tiny_reference, tmp_path):
    sched_file, procs, logs = dask_cluster
    client_cwd = tmp_path / "client-cwd"
    client_cwd.mkdir()
    # a relative --out, resolved against the client's directory, not the workers'
    proc = run_cli("run", tiny_reference.yaml, "--scheduler-file", sched_file, "--out", "remote", cwd=client_cwd)
    assert proc.returncode == 0, describe(proc) + cluster_logs(logs)
    assert "computed 6 segments (0 already stored) on 2 workers" in flat(proc.stdout), describe(proc)
    assert all(p.poll() is None for p in procs), "a cluster process died during the run\n" + cluster_logs(logs)
    store = client_cwd / "remote" / "store.zarr"
    assert store.is_dir()
    assert not (sched_file.parent / "workers-cwd" / "remote").exists(), "workers wrote into their own cwd"
    assert_same_arrays(read_arrays(store), tiny_reference.arrays, "scheduler-file run vs local run: ")
