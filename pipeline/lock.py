"""An exclusive lock on a study's output directory, so two runs never write one store.

The lock is a file created with O_EXCL holding the holder's host, pid and the
process start time. A lock whose holder is a dead process on this host (or a
recycled pid) is taken over; a live holder, or one on another host, is refused
with a message naming it.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

from .errors import StoreError

LOCK_NAME = ".rotorpipe.lock"
#: Pause before re-reading a lock file that may be in the middle of being written.
LOCK_WRITE_GRACE_S = 0.05


def _start_time(pid: int) -> str | None:
    """The kernel's start time of process ``pid`` (clock ticks since boot), if known."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _alive(pid: int, started: str | None) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return started is None or _start_time(pid) in (None, started)


def _holder(path: Path, retries: int = 5) -> dict:
    """The holder recorded in the lock file ({} if unreadable; retried: it may be mid-write)."""
    for _ in range(retries):
        try:
            return json.loads(path.read_text())
        except FileNotFoundError:
            return {}
        except (OSError, ValueError):
            time.sleep(LOCK_WRITE_GRACE_S)
    return {}


def _describe(h: dict) -> str:
    return f"host {h.get('host', '?')}, pid {h.get('pid', '?')}"


@contextlib.contextmanager
def output_lock(out: Path) -> Iterator[Path]:
    """Hold the lock of output directory ``out`` for the duration of the block."""
    path = Path(out) / LOCK_NAME
    me = {"host": socket.gethostname(), "pid": os.getpid(), "started": _start_time(os.getpid())}
    for _ in range(3):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = _holder(path)
            local = holder.get("host") == me["host"]
            if holder and (not local or _alive(int(holder.get("pid", -1)), holder.get("started"))):
                raise StoreError(
                    f"{out} is in use by another rotorpipe run ({_describe(holder)}); wait for it to finish"
                    + ("" if local else f", or delete {path} if that run is gone")
                ) from None
            # stale (dead holder on this host, or an unreadable lock): move it aside atomically and retry
            with contextlib.suppress(FileNotFoundError):
                os.rename(path, path.with_name(f"{LOCK_NAME}.stale-{uuid.uuid4().hex[:8]}"))
                for stale in path.parent.glob(f"{LOCK_NAME}.stale-*"):
                    stale.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w") as f:
            json.dump(me, f)
        break
    else:
        raise StoreError(f"could not take the lock {path}: another run keeps taking it")
    try:
        yield path
    finally:
        if _holder(path, retries=1).get("pid") == me["pid"]:
            path.unlink(missing_ok=True)
