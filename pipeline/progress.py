"""A rich progress display for a sweep: segments done/total, s-points per second, ETA."""

from __future__ import annotations

import time

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from .store import SegmentResult


class SweepProgress:
    """Context manager; :meth:`advance` is called with each finished segment."""

    def __init__(self, console: Console | None, n_pending: int, n_total: int, conn, eta_seconds: float):
        self.console = console or Console(stderr=True)
        self.n_pending = n_pending
        self.points = 0
        self.t0 = time.perf_counter()
        self.progress = Progress(
            TextColumn("[bold]segments"), BarColumn(), MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"), TimeRemainingColumn(),
            console=self.console, transient=False,
        )
        done = n_total - n_pending
        self.console.print(
            f"{conn.description}; dashboard: {conn.dashboard or 'not available'}\n"
            f"{n_pending} of {n_total} segments to compute ({done} already stored); "
            f"estimated {eta_seconds:.0f} s"
        )
        self.task = self.progress.add_task("sweep", total=n_total, completed=done, rate="")

    def __enter__(self) -> SweepProgress:
        self.progress.start()
        return self

    def __exit__(self, *exc) -> None:
        self.progress.stop()

    def advance(self, result: SegmentResult) -> None:
        """Record one finished segment."""
        self.points += result.n_points
        rate = self.points / max(time.perf_counter() - self.t0, 1e-9)
        self.progress.update(self.task, advance=1, rate=f"{rate:.2f} s-points/s")
