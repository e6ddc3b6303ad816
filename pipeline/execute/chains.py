"""The sweep's chains on dask.distributed: each cell a chain of futures (segment k receives
segment k-1's future), so continuation is exact and cells run in parallel.

The chains are the sweep stage's tasks (:class:`pipeline.stages.sweep.SweepStage`), run by
:func:`pipeline.execute.stages.run_stage`; connecting to a cluster is :mod:`pipeline.execute.cluster`'s job.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..stages.base import Pending
from ..stages.chain import SegmentResult
from ..stages.sweep import RunStats, SweepStage
from .cluster import Connection
from .stages import TASK_RETRIES, run_stage

__all__ = ["RunStats", "TASK_RETRIES", "execute"]


def execute(conn: Connection, store: Path, chains, on_result: Callable[[SegmentResult], None]) -> RunStats:
    """Run the chains (pending segment tasks and where each starts) on the connected cluster; their statistics."""
    pending = Pending(chains, sum(len(tasks) for tasks, _ in chains), 0)
    stats = run_stage(conn.client, store, None, SweepStage(), pending, on_result, conn.requested)
    return stats or RunStats(0.0, 0.0, 0, 0, conn.requested)
