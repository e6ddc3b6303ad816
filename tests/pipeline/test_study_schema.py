"""The study schema: identity and canonical form of the shipped studies, the stored form read back,
defaults that follow the grid, every problem of an invalid study at once, descending grids."""

from __future__ import annotations

import copy
from typing import Any

import pytest
import yaml

from conftest import REPO, describe, run_cli, write_study
from pipeline.errors import StudyError
from pipeline.report.page import picked_figures_note
from pipeline.study.study import Study, load_study, study_from_canonical, study_from_data

#: Identity hashes of the shipped studies, recorded before the schema became the domain object:
#: a change here means every existing store of these studies is refused. The paper's changed once
#: since, on purpose: jobs/paper.yaml (and paper-slurm.yaml, the same computation) gained the
#: orbits section (was 691815823c1a788a3c2f9c893a3850519aaf1b6780e1ea784d8175ee43a496e8), then
#: its stability chart (459c619a1bcf8b09832b739d483912ef907c0743ca00cda6defebf3a2bae1c1b).
IDENTITY = {
    "paper": "5192f50641dd2cf655cd681bcbd34eae58f30de2074e91d449cfb6ab10c0918f",
    "paper-slurm": "5192f50641dd2cf655cd681bcbd34eae58f30de2074e91d449cfb6ab10c0918f",
    "smoke": "44a30b16037ecaa27e22800f80e5b516d2fc425b87e8459255eba3a315925f7b",
    "paper-census": "69a4b1fc0370d7b00734afbfe70fe028e92e5da18434756a10c0a154f6a4f1ad",
}


def minimal(**changes: Any) -> dict[str, Any]:
    """A study with only a name, a grid and short numerics (ζ0 values exclude 0.05, s from 2.0 to 2.6)."""
    data = {"name": "mini", "grid": {"zeta0": [0.02, 0.1], "p": [1, 2], "s": {"start": 2.0, "stop": 2.6, "step": 0.2}},
            "numerics": {"transient_revs": 10, "record_revs": 8}}
    data.update(changes)
    return data


def problems(data: dict[str, Any]) -> list[str]:
    with pytest.raises(StudyError) as exc:
        study_from_data(data)
    return str(exc.value).splitlines()


@pytest.mark.parametrize("name", sorted(IDENTITY))
def test_shipped_identity_is_unchanged_and_the_canonical_form_reads_back(name, tmp_path):
    study = load_study(REPO / "jobs" / f"{name}.yaml")
    assert study.identity_hash() == IDENTITY[name]
    canonical = study.canonical()
    # the recorded figure form of every store so far: positional lists
    assert canonical["figures"]["bifurcation"] == [study.figures.bifurcation.zeta0, study.figures.bifurcation.p]
    assert "output" not in canonical and "execution" not in canonical
    back = study_from_canonical(canonical, tmp_path)
    assert back.canonical() == canonical and back.identity_hash() == IDENTITY[name]
    assert back.output == tmp_path and back.figures == study.figures and back.report == study.report


def test_paper_sets_its_s_window_and_the_defaults_match_it():
    """jobs/paper.yaml writes report.s_window and every figure setting; on its grid the defaults are
    the same values, so leaving them out would change neither the identity nor the report."""
    written = yaml.safe_load((REPO / "jobs" / "paper.yaml").read_text(encoding="utf-8"))
    assert written["report"]["s_window"] == [2.35, 6.0]
    paper = load_study(REPO / "jobs" / "paper.yaml")
    bare = copy.deepcopy(written)
    del bare["figures"]
    bare["report"] = {"published": written["report"]["published"]}
    bare["figures"] = {"detail_revs": written["figures"]["detail_revs"]}
    defaulted = study_from_data(bare, base=REPO / "jobs")
    assert defaulted.identity_hash() == paper.identity_hash()
    assert defaulted.figures.model_copy(update={"picked": ()}) == paper.figures.model_copy(update={"picked": ()})
    assert defaulted.figures.picked == ("bifurcation", "detail", "forces") and paper.figures.picked == ()
    assert defaulted.s_window == (0.05, 6.0) and paper.s_window == (2.35, 6.0)


@pytest.mark.parametrize(("grid", "bifurcation", "detail", "forces"), [
    pytest.param({"zeta0": [0.02, 0.1], "p": [1, 2], "s": {"start": 2.0, "stop": 2.6, "step": 0.2}},
                 (0.02, 2.0), (0.02, 2.0, (2.0, 2.4, 2.6)), (0.02, 2.6), id="issue-grid"),
    pytest.param({"zeta0": [0.2], "p": [0.5], "s": [0.5, 1.0, 4.0]},
                 (0.2, 0.5), (0.2, 0.5, (0.5, 1.0, 4.0)), (0.2, 4.0), id="one-cell-list"),
    pytest.param({"zeta0": [0.01, 0.05, 0.3], "p": [3, 5], "s": {"start": 0.05, "stop": 6.0, "step": 0.05}},
                 (0.05, 3.0), (0.05, 3.0, (0.5, 0.55, 1.2, 2.35, 4.6)), (0.05, 4.4), id="published-values-on-grid"),
])
def test_figure_defaults_follow_the_grid(grid, bifurcation, detail, forces):
    study = study_from_data(minimal(grid=grid))
    f = study.figures
    assert (f.bifurcation.zeta0, f.bifurcation.p) == bifurcation
    assert (f.detail.zeta0, f.detail.p, f.detail.s) == detail
    assert (f.forces.zeta0, f.forces.s) == forces
    assert f.picked == ("bifurcation", "detail", "forces")
    for z, p in ((f.bifurcation.zeta0, f.bifurcation.p), (f.detail.zeta0, f.detail.p)):
        assert z in study.zeta0 and p in study.p
    assert set(f.detail.s) <= set(study.s) and f.forces.s in study.s
    assert study.s_window == (study.s[0], study.s[-1])


def test_only_the_left_out_figure_settings_are_picked_and_said_so(tmp_path):
    study = study_from_data(minimal(figures={"detail": {"zeta0": 0.1, "p": 1, "s": [2.2]}}))
    assert study.figures.picked == ("bifurcation", "forces")
    assert study.figures.detail.s == (2.2,)
    note = picked_figures_note(study)
    assert "bifurcation cell zeta0 = 0.02, p = 2" in note and "forces at zeta0 = 0.02, s = 2.6" in note
    assert "detail" not in note
    back = study_from_canonical(study.canonical(), tmp_path)
    assert back.figures.picked == ("bifurcation", "forces") and picked_figures_note(back) == note
    assert picked_figures_note(load_study(REPO / "jobs" / "paper.yaml")) == ""


@pytest.mark.parametrize(("s", "where"), [
    pytest.param({"start": 2.6, "stop": 2.0, "step": 0.2}, "grid.s.stop = 2.0", id="start-above-stop"),
    pytest.param({"start": 2.6, "stop": 2.0, "step": -0.2}, "grid.s.stop = 2.0", id="negative-step-downward"),
    pytest.param({"start": 2.0, "stop": 2.6, "step": -0.2}, "grid.s.step = -0.2", id="negative-step"),
    pytest.param([2.6, 2.4, 2.2], "grid.s[1] = 2.4", id="descending-list"),
])
def test_a_descending_grid_is_refused_with_how_to_coast_down(s, where):
    grid = {"zeta0": [0.02], "p": [1], "s": s}
    lines = problems(minimal(grid=grid))
    assert len(lines) == 1 and lines[0].startswith(where), lines
    assert "upward" in lines[0] and "census: {directions: [up, down]}" in lines[0] and "docs/census.md" in lines[0]


#: A study with six independent problems: three the schema finds (a bound, a kernel's own value
#: check, an unknown key) and three across sections (Table 1's window, a figure point off the
#: grid, RK4 stability at the lowest s).
BROKEN = minimal(
    segment_points=0,
    numerics={"steps_per_rev": 20, "transient_revs": 10, "record_revs": 8},
    classify={"k_max": 8, "rtol": 2.0},
    execution={"colour": "red"},
    report={"s_window": [2.6, 2.0]},
    figures={"forces": {"zeta0": 0.07, "s": 2.2}},
    grid={"zeta0": [0.02, 0.1], "p": [1, 2], "s": {"start": 0.05, "stop": 2.6, "step": 0.05}},
)
#: What each problem's line starts with.
BROKEN_LINES = ("segment_points = 0: must be >= 1", "classify.rtol = 2.0: must be in [0, 1)",
                "execution.colour: unknown key", "report.s_window = [2.6, 2.0]",
                "figures.forces.zeta0 = 0.07: not on the grid", "numerics.steps_per_rev = 20: must be >= ")


def test_an_invalid_study_reports_every_problem_at_once():
    lines = problems(BROKEN)
    for start in BROKEN_LINES:
        assert sum(line.startswith(start) for line in lines) == 1, (start, lines)
    assert len(lines) == len(BROKEN_LINES), lines


def test_each_problem_alone_is_one_line():
    """Each mutation of BROKEN on a valid study gives exactly its own line (none hides another)."""
    for key in ("segment_points", "classify", "execution", "report", "figures"):
        lines = problems(minimal(**{key: BROKEN[key]}))
        assert len(lines) == 1, lines


def test_the_cli_prints_every_problem_one_line_each_exit_2(tmp_path):
    res = run_cli("plan", write_study(tmp_path / "broken.yaml", BROKEN), cwd=tmp_path)
    assert res.returncode == 2, describe(res)
    assert "Traceback" not in res.stdout + res.stderr and res.stdout.strip() == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == len(BROKEN_LINES), describe(res)
    for start in BROKEN_LINES:
        assert sum(f"broken.yaml: {start}" in line and line.startswith("error: ") for line in lines) == 1, \
            describe(res)


def test_a_kernel_refusal_names_the_study_key():
    assert problems(minimal(model={"Pm": -1.0})) == [
        "model.Pm = -1.0: must be > 0 (it divides or scales the equations of motion)"]
    assert problems(minimal(census={"box": {"perturbed": -1}})) == [
        "census.box.perturbed = -1: must be an integer >= 0"]


def test_kernel_objects_are_built_once_from_the_sections():
    study = study_from_data(minimal(model={"b": 1.5}, classify={"k_max": 4, "band_fraction": 0.05}))
    assert study.model.params.b == 1.5 and study.model.params is study.model.params
    assert study.classify.settings.k_max == 4 and study.classify.bands.fraction == 0.05
    assert isinstance(study, Study) and hash(study.numerics) == hash(study.numerics.model_copy())
