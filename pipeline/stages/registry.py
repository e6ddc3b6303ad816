"""The stages of ``rotorpipe run``, in the order they run: the one place a stage is registered.

To add a computation, write its module in ``pipeline/stages/`` (a class with the members of
:class:`pipeline.stages.base.Stage`) and append an instance here, after the stages it needs
(and those it uses when a study runs them).
"""

from __future__ import annotations

from ..store.segments import SegmentFlags
from .base import Stage
from .census import CensusStage
from .chart import ChartStage
from .detail import DetailStage
from .orbits import OrbitsStage
from .sweep import SweepStage

#: Every stage, each after the stages it needs and uses.
STAGES: tuple[Stage, ...] = (SweepStage(), CensusStage(), DetailStage(), OrbitsStage(), ChartStage())


def study_stages(study, stages: tuple[Stage, ...] = STAGES) -> tuple[Stage, ...]:
    """The stages ``study`` asks for, in order; ValueError if one needs a stage not before it, or uses
    one that the study runs after it."""
    applied = [stage for stage in stages if stage.applies(study)]
    for k, stage in enumerate(applied):
        before = {s.name for s in applied[:k]}
        missing = [n for n in stage.needs if n not in before]
        if missing:
            raise ValueError(f"stage {stage.name!r} needs {missing}, which do not run before it")
        later = [s.name for s in applied[k + 1:] if s.name in stage.uses]
        if later:
            raise ValueError(f"stage {stage.name!r} uses {later}, which the study runs after it")
    return tuple(applied)


def segment_flags(stages: tuple[Stage, ...] = STAGES) -> tuple[SegmentFlags, ...]:
    """Every done-flag declaration of ``stages``, in stage order: what verify and repair check against.

    Pass ``study_stages(study)`` for one study's; the default, every registered stage, suits a store
    whose study is not read (a stage whose arrays the store lacks finds nothing of its own).
    """
    return tuple(flags for stage in stages for flags in stage.segments)
