"""The stage registry: every stage implements the protocol, runs after what it needs, and a study
gets exactly the stages it asks for."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.stages.base import After, Stage, Task
from pipeline.stages.census import CensusStage
from pipeline.stages.registry import STAGES, study_stages
from pipeline.stages.sweep import SweepStage, chain_tasks
from pipeline.study.study import load_study

JOBS = Path(__file__).resolve().parents[2] / "jobs"


def test_every_registered_stage_implements_the_protocol_after_what_it_needs():
    names = [s.name for s in STAGES]
    assert len(set(names)) == len(names)
    for k, stage in enumerate(STAGES):
        assert isinstance(stage, Stage), stage
        assert set(stage.needs) <= set(names[:k]), (stage.name, stage.needs)
        assert stage.display in ("bar", "lines")


def test_a_study_gets_the_stages_it_asks_for():
    assert [type(s) for s in study_stages(load_study(JOBS / "smoke.yaml"))] == [SweepStage]
    assert [type(s) for s in study_stages(load_study(JOBS / "paper-census.yaml"))] == [SweepStage, CensusStage]


def test_a_stage_listed_before_what_it_needs_is_refused():
    study = load_study(JOBS / "paper-census.yaml")
    with pytest.raises(ValueError, match="stage 'census' needs \\['sweep'\\]"):
        study_stages(study, (CensusStage(), SweepStage()))


def test_sweep_tasks_chain_each_cell_by_its_predecessor():
    """Each segment after the first of a chain receives its predecessor's result; cells are independent."""
    study = load_study(JOBS / "smoke.yaml")
    from pipeline.plan.sweep import plan

    the_plan = plan(study)
    chains = [(tuple(t for t in the_plan.tasks if t.cell == c), "start") for c in the_plan.cells]
    tasks = chain_tasks("/store", chains)
    assert all(isinstance(t, Task) for t in tasks) and len(tasks) == len(the_plan.tasks)
    for tasks_of_cell, _ in chains:
        keys = [f"segment-{t.name}" for t in tasks_of_cell]
        by_key = {t.key: t for t in tasks}
        assert by_key[keys[0]].args[2] == "start" and by_key[keys[0]].after == ()
        for prev, key in zip(keys, keys[1:]):
            assert by_key[key].args[2] == After(prev) and by_key[key].after == (prev,)
