"""Refusals of the API: one clear UserError naming the value and what is allowed; nothing written."""

from __future__ import annotations

import pytest

import rotorpipe
from rotorpipe import StoreError, StudyError, UserError

from .conftest import SMOKE


def test_run_refuses_bad_workers_before_creating_anything(tmp_path):
    out = tmp_path / "never"
    with pytest.raises(UserError, match=r"^workers = 0: must be >= 1$"):
        rotorpipe.run(SMOKE, out=out, workers=0)
    with pytest.raises(UserError, match="cannot be used with scheduler"):
        rotorpipe.run(SMOKE, out=out, workers=2, scheduler="tcp://127.0.0.1:1")
    assert not out.exists()


def test_load_study_names_a_missing_file(tmp_path):
    with pytest.raises(StudyError, match="does not exist"):
        rotorpipe.load_study(tmp_path / "missing.yaml")


def test_run_refuses_a_bad_study_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(SMOKE.read_text().replace("steps_per_rev: 600", "steps_per_rev: -1"))
    with pytest.raises(StudyError, match=r"numerics\.steps_per_rev"):
        rotorpipe.run(bad, out=tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_open_results_refuses_a_directory_without_a_store(tmp_path):
    with pytest.raises(StoreError, match="not a zarr store"):
        rotorpipe.open_results(tmp_path)


def test_selections_name_the_nearest_grid_values(results):
    with pytest.raises(UserError, match=r"^s = 2\.31: not on the grid's s values; nearest: 2, 2\.3, 2\.6$"):
        rotorpipe.detail_figure(results, 0.05, 3, 2.31)
    with pytest.raises(UserError, match=r"no detail trajectory stored; stored points: .*\(0\.05, 3, 2\.3\)"):
        rotorpipe.detail_trajectory(results, 0.05, 3, 1.1)
    with pytest.raises(UserError, match=r"^var = 'z2': must be one of x0, .*, x1, y1$"):
        rotorpipe.section_points(results, 0.05, 3, "z2")
