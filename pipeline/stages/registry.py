"""The stages of ``rotorpipe run``, in the order they run: the one place a stage is registered.

To add a computation, write its module in ``pipeline/stages/`` (a class with the members of
:class:`pipeline.stages.base.Stage`) and append an instance here, after the stages it needs.
"""

from __future__ import annotations

from .base import Stage
from .census import CensusStage
from .orbits import OrbitsStage
from .sweep import SweepStage

#: Every stage, each after the stages it needs.
STAGES: tuple[Stage, ...] = (SweepStage(), CensusStage(), OrbitsStage())


def study_stages(study, stages: tuple[Stage, ...] = STAGES) -> tuple[Stage, ...]:
    """The stages ``study`` asks for, in order; ValueError if one needs a stage not before it."""
    chosen: list[Stage] = []
    for stage in stages:
        if stage.applies(study):
            missing = [n for n in stage.needs if n not in {s.name for s in chosen}]
            if missing:
                raise ValueError(f"stage {stage.name!r} needs {missing}, which do not run before it")
            chosen.append(stage)
    return tuple(chosen)
