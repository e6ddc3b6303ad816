"""The one-line messages of runtime faults, from the exceptions the fault raises (EDQUOT cannot be
produced on a tmpfs; the faults injected for real are in test_runtime_faults.py)."""

from __future__ import annotations

import errno
import os

import pytest

from pipeline.errors import CorruptStore, SegmentFailed
from pipeline.execute.faults import DEBUG_ENV, FaultContext, debug_requested, fault_message

CTX = FaultContext("writing out/store.zarr", lambda: "4 of 8 segments are stored in out/store.zarr")


@pytest.mark.parametrize("code, what, fix", [
    (errno.ENOSPC, "no space left on device", "free space"),
    (errno.EDQUOT, "disk quota exceeded", "free space within the quota (or raise it)"),
    (errno.EROFS, "the file system became read-only", "make the output writable again"),
    (errno.EACCES, "permission denied", "make the output writable again"),
])
def test_a_file_system_fault_says_what_where_what_is_kept_and_what_to_do(code, what, fix):
    exc = OSError(code, os.strerror(code), "out/store.zarr/section/c/0/0/1/0/0")
    assert fault_message(exc, CTX) == (f"{what} writing out/store.zarr/section/c/0/0/1/0/0: 4 of 8 segments are "
                                       f"stored in out/store.zarr; {fix} and run the same command again to resume")


def test_a_fault_inside_a_task_names_the_segment_and_the_file():
    cause = OSError(errno.ENOSPC, "No space left on device", "out/store.zarr/status/c/0/1/2")
    msg = fault_message(SegmentFailed("z0-p1-seg2 (zeta0 = 0.05, p = 3, s = 1 to 1.2)", cause), CTX)
    assert msg.startswith("no space left on device writing out/store.zarr/status/c/0/1/2 (segment z0-p1-seg2 "
                          "(zeta0 = 0.05, p = 3, s = 1 to 1.2)): 4 of 8"), msg


def test_an_error_without_a_file_says_what_the_command_was_doing():
    try:
        try:
            raise OSError(errno.ENOSPC, "No space left on device")
        except OSError as inner:
            raise RuntimeError("zarr could not write") from inner
    except RuntimeError as exc:
        msg = fault_message(exc, CTX)
    assert msg.startswith("no space left on device writing out/store.zarr: "), msg


def test_a_task_failing_beyond_retries_gives_the_workers_error_in_one_line():
    msg = fault_message(SegmentFailed("z0-p0-seg1 (zeta0 = 0.05, p = 1, s = 0.3 to 0.8)",
                                      KeyError("section\nwith a second line")), CTX)
    assert "\n" not in msg
    assert msg.startswith("segment z0-p0-seg1 (zeta0 = 0.05, p = 1, s = 0.3 to 0.8) failed on its workers beyond "
                          "dask's retries: KeyError: 'section"), msg
    assert "4 of 8 segments are stored" in msg and "--debug" in msg


def test_a_corrupt_store_keeps_its_own_message():
    assert fault_message(CorruptStore("x/store.zarr fails verification: ..."), CTX) == \
        "x/store.zarr fails verification: ..."


@pytest.mark.parametrize("exc", [ZeroDivisionError("bug"), OSError(errno.ENOENT, "No such file"), KeyError("k")])
def test_anything_else_is_a_bug_and_keeps_its_traceback(exc):
    assert fault_message(exc, CTX) is None


def test_the_debug_variable(monkeypatch):
    for value, want in (("", False), ("0", False), ("1", True), ("yes", True)):
        monkeypatch.setenv(DEBUG_ENV, value)
        assert debug_requested() is want
    monkeypatch.delenv(DEBUG_ENV)
    assert not debug_requested()
