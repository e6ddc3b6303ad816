"""Progress of a stage: a sweep's segments done/total, s-points per second, ETA; or a line per task.

On a terminal a rich progress bar; in a log (not a terminal) one line every
``LOG_EVERY_S`` seconds and at the end, so batch-job logs show progress too.
"""

from __future__ import annotations

import time

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from ..stages.chain import SegmentResult

#: Seconds between progress lines when the output is not a terminal.
LOG_EVERY_S = 15.0


class SweepProgress:
    """Context manager; :meth:`advance` is called with each finished segment."""

    def __init__(self, console: Console | None, n_pending: int, n_total: int, conn, estimate: str):
        self.console = console or Console(stderr=True)
        self.n_pending = n_pending
        self.n_total = n_total
        self.done = n_total - n_pending
        self.points = 0
        self.t0 = time.perf_counter()
        self.last_log = self.t0
        self.live = self.console.is_terminal
        self.header = (f"{conn.description}; dashboard: {conn.dashboard or 'not available'}\n"
                       f"{n_pending} of {n_total} segments to compute ({self.done} already stored); "
                       f"estimated {estimate}")
        self.progress = Progress(
            TextColumn("[bold]segments"), BarColumn(), MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"), TimeRemainingColumn(),
            console=self.console, transient=False, disable=not self.live,
        )
        self.task = self.progress.add_task("sweep", total=n_total, completed=self.done, rate="")

    def __enter__(self) -> SweepProgress:
        self.console.print(self.header)
        self.t0 = self.last_log = time.perf_counter()
        self.progress.start()
        return self

    def __exit__(self, *exc) -> None:
        self.progress.stop()

    def advance(self, result: SegmentResult) -> None:
        """Record one finished task: a segment, or a batch of segments (its ``segments``)."""
        self.points += result.n_points
        count = len(getattr(result, "segments", (result,)))
        self.done += count
        now = time.perf_counter()
        rate = self.points / max(now - self.t0, 1e-9)
        self.progress.update(self.task, advance=count, rate=f"{rate:.2f} s-points/s")
        if not self.live and (now - self.last_log >= LOG_EVERY_S or self.done == self.n_total):
            self.last_log = now
            computed = self.done - (self.n_total - self.n_pending)
            left = (self.n_pending - computed) * (now - self.t0) / max(computed, 1)
            self.console.print(f"segments {self.done}/{self.n_total}, {rate:.2f} s-points/s, "
                               f"about {left:.0f} s left")


class TaskLines:
    """Context manager for a stage shown line by line: a header, then one line per finished task."""

    def __init__(self, console: Console | None, name: str, n_pending: int, n_total: int):
        self.console = console or Console(stderr=True)
        self.name = name
        self.n_pending = n_pending
        self.n_total = n_total
        self.done = n_total - n_pending

    def __enter__(self) -> TaskLines:
        if self.n_pending:
            self.console.print(f"{self.name}: {self.n_pending} of {self.n_total} tasks to compute "
                               f"({self.done} already stored)")
        return self

    def __exit__(self, *exc) -> None:
        pass

    def advance(self, result) -> None:
        """Record one finished task (a result with ``name`` and ``kernel_seconds``)."""
        self.done += 1
        self.console.print(f"{self.name}: {self.done}/{self.n_total} tasks ({result.name}, "
                           f"{result.kernel_seconds:.1f} s)")


class _Silent:
    def __enter__(self) -> _Silent:
        return self

    def __exit__(self, *exc) -> None:
        pass

    def advance(self, result) -> None:
        pass


def stage_display(stage, console: Console | None, pending, conn, estimate: str):
    """How ``stage`` shows its progress: a bar of segments (``display = "bar"``), one line per task
    (``"lines"``), or nothing when it has nothing to compute."""
    if not pending:
        return _Silent()
    if stage.display == "bar":
        return SweepProgress(console, pending.n_pending, pending.n_total, conn, estimate)
    return TaskLines(console, stage.name, pending.n_pending, pending.n_total)
