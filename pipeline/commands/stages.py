"""One stage run alone on a client, outside ``rotorpipe run`` (tests and scripts use it)."""

from __future__ import annotations

from pathlib import Path

from ..execute.progress import stage_display
from ..execute.stages import run_stage
from ..stages.census import CensusStage, CensusStats


def run_alone(client, path: Path, study, stage, console=None):
    """Run whatever ``stage`` of ``study`` still lacks in the store at ``path``; its statistics."""
    pending = stage.pending(study, path)
    with stage_display(stage, console, pending, None, "") as display:
        return run_stage(client, path, study, stage, pending, display.advance)


def run_census(client, path: Path, study, console=None) -> CensusStats:
    """The census of ``study`` (which has one): whatever the store at ``path`` still lacks of it."""
    return run_alone(client, path, study, CensusStage(), console)
