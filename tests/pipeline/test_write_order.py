"""A segment is marked done only after all of its data are written, whatever fails in between.

Timing a kill into the gap between the data and the done flag is luck; here the last
data array a segment writes (``kernel_seconds``) is made unwritable instead, so every
write of it fails. A run must then leave every done flag unset, and a later run must
compute everything and equal the clean run bit for bit.
"""

from __future__ import annotations

import os
import shutil
import subprocess

import zarr

from conftest import ROTORPIPE, SMOKE, assert_same_arrays, cli_env, describe, read_arrays, run_cli

#: Bind-mount $RO read-only onto itself in a private mount namespace, then run the command.
READ_ONLY_MOUNT = 'mount --bind "$RO" "$RO" && mount -o remount,bind,ro "$RO" && exec "$@"'


def _run_with_read_only(ro, *args):
    cmd = [str(ROTORPIPE), *map(str, args)]
    if os.geteuid() == 0:  # root ignores permissions: a read-only mount it cannot write through
        cmd = ["unshare", "-m", "--propagation", "private", "env", f"RO={ro}", "sh", "-c", READ_ONLY_MOUNT,
               "sh", *cmd]
    else:
        for d in [ro, *ro.rglob("*")]:
            d.chmod(0o555 if d.is_dir() else 0o444)
    try:
        return subprocess.run(cmd, env=cli_env(), capture_output=True, text=True, timeout=600)
    finally:
        if os.geteuid() != 0:
            for d in [ro, *ro.rglob("*")]:
                d.chmod(0o755 if d.is_dir() else 0o644)


def test_no_segment_is_done_when_its_last_write_fails(smoke_run, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(smoke_run, out)
    store = out / "store.zarr"
    clean = read_arrays(store)
    g = zarr.open_group(str(store), mode="r+", zarr_format=3)
    g["done"][...] = 0  # every segment pending again: the run recomputes and rewrites them all
    failed = _run_with_read_only(store / "kernel_seconds", "run", SMOKE, "--out", out, "--workers", "1")
    assert failed.returncode != 0, describe(failed)
    assert not read_arrays(store, ("done",))["done"].any(), "a segment was marked done before its data"
    again = run_cli("run", SMOKE, "--out", out, "--workers", "1")
    assert again.returncode == 0, describe(again)
    assert_same_arrays(read_arrays(store), clean, "after the failed run: ")
