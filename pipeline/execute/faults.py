"""Runtime faults in one line: what happened, what is safe, and what to do.

A runtime fault is a failure of the environment while rotorpipe works, as
opposed to bad input (exit code 2) or an interruption (130): the disk full or
a quota exceeded, the output made unwritable, the dask scheduler or every
worker lost, a task failing on its workers beyond dask's retries, a store that
fails verification. :func:`fault_message` turns such an exception (or one in
its chain of causes) into one line; anything else is a bug and keeps its
traceback. ``--debug`` or ``ROTORPIPE_DEBUG=1`` shows the traceback of a
fault too, for a bug report.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from ..errors import CorruptStore, SegmentFailed, one_line

#: Exit code of a runtime fault; 1 stays Python's code for an unexpected error (a bug, with traceback).
EXIT_FAULT = 3
#: Environment variable that makes every fault show its full traceback (any value but "", "0").
DEBUG_ENV = "ROTORPIPE_DEBUG"
#: What each file-system errno means for the user, by errno: (what happened, what to do).
DISK_FAULTS = {
    errno.ENOSPC: ("no space left on device", "free space"),
    errno.EDQUOT: ("disk quota exceeded", "free space within the quota (or raise it)"),
    errno.EROFS: ("the file system became read-only", "make the output writable again"),
    errno.EACCES: ("permission denied", "make the output writable again"),
    errno.EPERM: ("operation not permitted", "make the output writable again"),
}
#: distributed's cancellation reason when the client loses its scheduler (distributed/client.py).
SCHEDULER_LOST_REASON = "scheduler-connection-lost"
#: Start of the ValueError message of zarr's Crc32cCodec (zarr/codecs/crc32c_.py, zarr 3.0 to 3.1.6).
CHECKSUM_MISMATCH = "Stored and computed checksum do not match"


@dataclass(frozen=True)
class FaultContext:
    """Where a command was when it failed.

    doing : what it was doing, e.g. "writing results/paper/store.zarr" (used when the
        error names no file).
    safe : called only when a message is built: what is kept, e.g. "4 of 8 segments are stored".
    again : what running the same command again does, e.g. "resume".
    """

    doing: str
    safe: Callable[[], str]
    again: str = "resume"


def debug_requested() -> bool:
    """True if ``ROTORPIPE_DEBUG`` is set to anything but "" or "0" (``--debug`` sets it)."""
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


def _chain(exc: BaseException) -> Iterator[BaseException]:
    """``exc``, the errors it wraps and its causes, outermost first, each once."""
    seen: set[int] = set()
    todo = [exc]
    while todo:
        e = todo.pop(0)
        if id(e) in seen:
            continue
        seen.add(id(e))
        yield e
        todo.extend(x for x in (getattr(e, "error", None), e.__cause__, e.__context__) if isinstance(x, BaseException))


def _disk(exc: OSError, ctx: FaultContext, segment: str | None) -> str | None:
    if exc.errno not in DISK_FAULTS:
        return None
    what, fix = DISK_FAULTS[exc.errno]
    where = f"writing {exc.filename}" if exc.filename else ctx.doing
    during = f" (segment {segment})" if segment else ""
    return f"{what} {where}{during}: {ctx.safe()}; {fix} and run the same command again to {ctx.again}"


def _scheduler_lost(exc: BaseException) -> bool:
    from distributed.client import FutureCancelledError
    from distributed.comm.core import CommClosedError

    if isinstance(exc, FutureCancelledError):
        return exc.reason == SCHEDULER_LOST_REASON
    return isinstance(exc, CommClosedError)


def _killed_worker(exc: BaseException, segment: str | None, ctx: FaultContext) -> str | None:
    from distributed.scheduler import KilledWorker

    if not isinstance(exc, KilledWorker):
        return None
    return (f"every worker that ran segment {segment or exc.task} died while running it "
            f"({exc.allowed_failures + 1} attempt{'s' if exc.allowed_failures else ''}, the last on "
            f"{exc.last_worker.address}): {ctx.safe()}; "
            f"check the workers' logs and memory, then run the same command again to {ctx.again}")


def _no_workers(exc: BaseException, segment: str | None, ctx: FaultContext) -> str | None:
    from distributed.scheduler import NoValidWorkerError, NoWorkerError

    if not isinstance(exc, NoWorkerError | NoValidWorkerError):
        return None
    return (f"no dask worker was left to run segment {segment or exc.task} for {exc.timeout:g} s (the "
            f"scheduler's no-workers-timeout; every worker was lost): {ctx.safe()}; start workers "
            f"(dask worker ADDRESS) and run the same command again to {ctx.again}")


def _one(exc: BaseException, ctx: FaultContext, segment: str | None) -> str | None:
    """The message for ``exc`` itself, or None if it is not a known fault."""
    if isinstance(exc, CorruptStore):
        return str(exc)
    if isinstance(exc, OSError) and (msg := _disk(exc, ctx, segment)):
        return msg
    if _scheduler_lost(exc):
        return (f"lost the connection to the dask scheduler: {ctx.safe()}; start the scheduler again "
                f"(or run without --scheduler) and run the same command again to {ctx.again}")
    if (msg := _killed_worker(exc, segment, ctx) or _no_workers(exc, segment, ctx)) is not None:
        return msg
    if isinstance(exc, ValueError) and str(exc).startswith(CHECKSUM_MISMATCH):
        return (f"a chunk failed its checksum while {ctx.doing}: the store is damaged; "
                "`rotorpipe verify` lists the bad chunks, and `rotorpipe run` on the study recomputes them")
    return None


def fault_message(exc: BaseException, ctx: FaultContext) -> str | None:
    """One line for a runtime fault in ``exc`` or its causes; None if it is none (a bug)."""
    segment = next((e.segment for e in _chain(exc) if isinstance(e, SegmentFailed)), None)
    for e in _chain(exc):
        if (msg := _one(e, ctx, segment)) is not None:
            return msg
    if segment is not None:
        failed = next(e for e in _chain(exc) if isinstance(e, SegmentFailed))
        return (f"segment {segment} failed on its workers beyond dask's retries: {one_line(failed.error)}; "
                f"{ctx.safe()}; run the same command again to {ctx.again}, and if it fails the same way, "
                f"again with --debug for the worker's traceback")
    return None


def stored_segments(store: Path, report: Path | None = None) -> str:
    """What a failed run kept, read from the done flags, e.g. "4 of 8 segments are stored in DIR".

    With every segment stored, the failure came after the sweep: the report in ``report``
    may then be incomplete.
    """
    import numpy as np
    import zarr

    if not (store / "zarr.json").exists():
        return f"nothing was computed yet ({store} does not exist)"
    try:
        done = np.asarray(zarr.open_group(str(store), mode="r", zarr_format=3)["done"][...])
    except Exception:  # the store itself may be what failed: say what is true of every store
        return f"every segment marked done is stored in {store}"
    if report is not None and done.all():
        return f"all {done.size} segments are stored in {store}; the report in {report} may be incomplete"
    return f"{int(done.sum())} of {done.size} segments are stored in {store}"
