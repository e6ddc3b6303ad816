"""The stage registry: every stage implements the protocol, runs after what it needs, and a study
gets exactly the stages it asks for."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.stages.base import After, Stage, Task
from pipeline.plan.census import census_plan
from pipeline.report.sections import LayersSection, Table1Section, study_sections
from pipeline.stages.audit import AuditStage
from pipeline.stages.census import CensusStage
from pipeline.stages.detail import DetailStage
from pipeline.stages.registry import STAGES, segment_flags, study_stages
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
    assert [type(s) for s in study_stages(load_study(JOBS / "smoke.yaml"))] == [SweepStage, DetailStage]
    assert [type(s) for s in study_stages(load_study(JOBS / "paper-census.yaml"))] == \
        [SweepStage, CensusStage, DetailStage]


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


def test_done_flags_are_declared_once_and_cover_only_their_own_arrays():
    """Each flag array belongs to one stage; a flag never covers itself or another stage's flag."""
    flags = segment_flags()
    names = [f.flag for f in flags]
    assert names == ["done", "census/down_done", "census/ensemble_done", "orbits/done", "chart/done"]
    for f in flags:
        assert f.owns(f.flag) and not any(f.covers(other) for other in names)
    sweep, down, ensemble, orbits, chart = flags
    assert orbits.per_cell and orbits.covers("orbits/point_state") and not sweep.covers("orbits/point_state")
    assert not orbits.covers("census/down_section") and not orbits.covers("section")
    assert chart.per_p and not chart.per_cell and chart.covers("chart/point_s") and not orbits.covers("chart/point_s")
    assert not chart.covers("orbits/point_s") and not chart.covers("section")
    assert sweep.covers("section") and sweep.covers("kernel_seconds") and not sweep.covers("label")
    assert down.covers("census/down_section") and not down.covers("census/ensemble_done")
    assert ensemble.covers("census/member_attractor") and not ensemble.covers("census/down_section")
    assert not any(f.covers("detail/trajectory") for f in flags)  # derived: removed on damage, not withdrawn
    assert AuditStage().segments == () and DetailStage().segments == ()


def test_every_stage_of_a_study_gives_plan_rows_and_the_audit_implements_the_protocol():
    study = load_study(JOBS / "paper-census.yaml")
    assert isinstance(AuditStage(), Stage) and AuditStage() not in STAGES
    parts = {stage.name: stage.plan_rows(study, 100.0, 4) for stage in study_stages(study)}
    assert [k for k, _ in parts["sweep"].work][:2] == ["cells (zeta0 x p)", "s-points per cell"]
    assert parts["census"].work[0] == ("census tasks", str(census_plan(study, study.census).n_tasks))
    assert all(p.seconds > 0 for p in parts.values())


def test_a_study_reports_the_sections_of_its_stages_in_page_order():
    smoke, census = load_study(JOBS / "smoke.yaml"), load_study(JOBS / "paper-census.yaml")
    names = {s.name for s in study_stages(census)}
    kinds = [type(s).__name__ for s in study_sections(census, names)]
    assert kinds == ["Table1Section", "ModelSection", "LayersSection", "AuditSection", "FiguresSection"]
    assert LayersSection not in [type(s) for s in study_sections(smoke, {s.name for s in study_stages(smoke)})]
    assert Table1Section not in [type(s) for s in study_sections(smoke, set())]  # its stage does not run
