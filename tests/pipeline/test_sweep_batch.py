"""The sweep in SIMD lanes: plan's batch, and batched tasks writing the bits of per-cell ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import RESULT_ARRAYS, TINY_REFINED, assert_same_arrays, read_arrays, study_data
from pipeline.execute.cluster import connect
from pipeline.execute.stages import run_stage
from pipeline.plan.sweep import batches, choose_batch, plan
from pipeline.stages.base import After
from pipeline.stages.sweep import SweepStage, chain_tasks
from pipeline.stages.sweep_batch import BatchResult
from pipeline.store.layout import prepare_store, store_path
from pipeline.study.study import load_study, study_from_data
from rotorkernel import DIVERGED

JOBS = Path(__file__).resolve().parents[2] / "jobs"
#: Three cells of one p in segments of 4: a batch of 3, with refinement and divergences.
BATCHED = study_data(TINY_REFINED, name="tiny-batched", segment_points=4,
                     grid={**TINY_REFINED["grid"], "zeta0": [0.02, 0.05, 0.2], "p": [3]})


@pytest.mark.parametrize(("workers", "width", "size", "chains", "bound", "what"), [
    # 8 lanes: every p's 5 cells are left over, so the 20 cells fill 8 + 8 + 4 lanes (two chains mix p)
    (2, 8, 8, 3, "the vector width (8 doubles)", "together in 2 of the chains"),
    (20, 8, 1, 20, "20 cells / 20 workers", "1 cell per task"),
    (64, 8, 1, 20, "20 cells / 64 workers", "1 cell per task"),
    # 4 lanes: 4 cells of each p, and the four left over (zeta0 = 0.2, one per p) together
    (2, 4, 4, 5, "the vector width (4 doubles)", "together in 1 of the chains"),
    (8, 8, 2, 10, "20 cells / 8 workers", "together in 2 of the chains"),
])
def test_plan_chooses_the_batch_from_the_vector_width_and_the_workers(workers, width, size, chains, bound, what):
    paper = load_study(JOBS / "paper.yaml")
    b = choose_batch(paper, workers, width)
    assert (b.size, b.chains) == (size, chains)
    assert bound in b.reason and f"{chains} chains" in b.reason and what in b.reason


def test_cells_of_a_general_p_are_batched_by_p_alone():
    study = study_from_data(study_data(BATCHED, grid={**BATCHED["grid"], "p": [1.7, 3]}))
    b = choose_batch(study, 1, 4)
    assert (b.size, b.chains) == (3, 2)
    assert "3 cells of one p per task" in b.reason and "the 3 zeta0 of one p" in b.reason


@pytest.mark.parametrize(("cell_p", "size", "want"), [
    ([1, 1, 1, 3, 3, 3], 2, [(0, 1), (3, 4), (2, 5)]),        # one left over from each p: together
    ([1, 1, 3, 3], 2, [(0, 1), (2, 3)]),                      # nothing left over
    ([0.5, 1, 2, 3, 0.5], 4, [(0, 4, 1, 2), (3,)]),           # leftovers in the order of their p
    ([1, 1, 1, 1, 1, 3, 3, 3], 4, [(0, 1, 2, 3), (4, 5, 6, 7)]),  # full batches of one p first
    ([1.7, 1.7, 1.7, 3, 3, 3], 2, [(0, 1), (2,), (3, 4), (5,)]),  # a general p is never mixed
    ([1, 3, 2], 1, [(0,), (1,), (2,)]),
])
def test_batches_fill_one_p_first_then_mix_the_leftovers_of_closed_form_p(cell_p, size, want):
    assert [tuple(g) for g in batches(cell_p, size)] == want


def test_plan_rows_report_the_batch():
    study = study_from_data(BATCHED)
    rows = dict(SweepStage().plan_rows(study, 200.0, 1).work)
    assert rows["batch"].startswith("3 cells of one p per task")
    assert "1 chains" in rows["batch"]


def _run_in_process(tasks):
    """Run ``tasks`` in order here, each ``After`` replaced by that task's result."""
    results = {}
    for t in tasks:
        results[t.key] = t.fn(*(results[a.key] if isinstance(a, After) else a for a in t.args))
    return list(results.values())


def _store(study, root: Path):
    path = store_path(root)
    prepare_store(path, study, plan(study))
    return path


def test_batched_tasks_write_the_bits_of_per_cell_tasks(tmp_path):
    study, seen = study_from_data(BATCHED), []
    stage = SweepStage(workers=1)
    alone = _store(study, tmp_path / "alone")
    _run_in_process(chain_tasks(alone, stage.pending(study, alone).work))
    together = _store(study, tmp_path / "together")
    pending = stage.pending(study, together)
    assert len(stage.tasks(study, together, pending)) == len(plan(study).segments)  # one chain of 3 cells
    with connect(study, workers=1) as conn:  # a real dask worker: results handed along the chain
        stats = run_stage(conn.client, together, study, stage.for_workers(conn.workers), pending, seen.append)
    assert all(isinstance(r, BatchResult) and len(r.segments) == 3 for r in seen)
    assert stats.steps == sum(r.steps for r in seen) == 3 * len(study.s) * study.numerics.steps_per_point
    want, got = read_arrays(alone), read_arrays(together)
    assert np.any(want["status"] == DIVERGED) and np.any(want["steps_per_rev"] > 200)  # a real check
    assert_same_arrays({k: got[k] for k in RESULT_ARRAYS}, {k: want[k] for k in RESULT_ARRAYS}, "batched: ")
    assert np.all(got["done"] == 1)


#: Three zeta0 x p = 1 and 3 in segments of 4: on 1 worker every batch holds cells of both p.
MIXED = study_data(BATCHED, name="tiny-mixed", grid={**BATCHED["grid"], "p": [1, 3]})


def test_batches_of_cells_of_different_p_write_the_bits_of_per_cell_tasks(tmp_path):
    study = study_from_data(MIXED)
    stage = SweepStage(workers=1)
    alone = _store(study, tmp_path / "alone")
    _run_in_process(chain_tasks(alone, stage.pending(study, alone).work))
    together = _store(study, tmp_path / "together")
    tasks = stage.tasks(study, together, stage.pending(study, together))
    assert any(t.key.startswith("segment-z0-p0+") for t in tasks), [t.key for t in tasks]  # a mixed batch
    results = _run_in_process(tasks)
    assert any(len({s.name.split("-")[1] for s in r.segments}) == 2 for r in results)
    want, got = read_arrays(alone), read_arrays(together)
    assert np.any(want["steps_per_rev"] > 200)  # refinement in a lane while the others pass
    assert_same_arrays({k: got[k] for k in RESULT_ARRAYS}, {k: want[k] for k in RESULT_ARRAYS}, "mixed: ")
