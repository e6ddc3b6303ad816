"""What ``rotorpipe run`` reports back: the :class:`RunSummary` of the CLI and the Python API."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..stages.census import CensusStats
from ..stages.chart import ChartStats
from ..stages.detail import DetailResult
from ..stages.orbits import OrbitsStats
from ..stages.sweep import RunStats


@dataclass(frozen=True)
class RunSummary:
    """What a run did: segments computed and skipped, execution statistics, where things are."""

    store: Path
    manifest: Path
    computed: int
    skipped: int
    stats: RunStats | None
    total_seconds: float
    diverged: int
    census: CensusStats | None = None
    detail: DetailResult | None = None
    orbits: OrbitsStats | None = None
    chart: ChartStats | None = None
