"""An exclusive lock on a study's output directory, so two runs never write one store.

The lock is an advisory ``flock`` on ``<output>/.rotorpipe.lock``, held for the
whole run. The operating system releases it when the holder dies, however it
dies (SIGKILL included), so a lock left by a dead run is simply taken: there is
no staleness guess and no takeover race. The file records the holder's host and
pid so a refused run can name it; the holder removes the file when it ends.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
from collections.abc import Iterator
from pathlib import Path

from ..errors import StoreError

LOCK_NAME = ".rotorpipe.lock"


def _holder(path: Path) -> str:
    """``host H, pid P`` of the recorded holder, or a placeholder when unreadable."""
    try:
        h = json.loads(path.read_text())
        return f"host {h['host']}, pid {h['pid']}"
    except (OSError, ValueError, KeyError, TypeError):
        return "holder unknown"


@contextlib.contextmanager
def output_lock(out: Path) -> Iterator[Path]:
    """Hold the lock of output directory ``out`` for the duration of the block.

    Raises :class:`StoreError` naming the holder when another live run holds it.
    """
    path = Path(out) / LOCK_NAME
    while True:
        try:
            fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o644)
        except OSError as exc:
            raise StoreError(f"the lock file {path} cannot be opened ({exc.strerror or exc}); "
                             "check the output directory's permissions") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise StoreError(f"{out} is in use by another rotorpipe run ({_holder(path)}); "
                             "wait for it to finish") from None
        except OSError as exc:
            os.close(fd)
            raise StoreError(f"the file system of {out} does not support locking ({exc.strerror or exc}); "
                             "choose an output on a file system that supports flock") from None
        # the previous holder may have removed the file between our open and our lock:
        # then we hold a lock on a deleted file and must start again on the current one
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps({"host": socket.gethostname(), "pid": os.getpid()}).encode())
        os.fsync(fd)
        yield path
    finally:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()  # while still holding the lock, so nobody locks a file about to vanish
        os.close(fd)
