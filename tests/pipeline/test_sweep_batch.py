"""The sweep in SIMD lanes: plan's batch, and batched tasks writing the bits of per-cell ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import RESULT_ARRAYS, TINY_REFINED, assert_same_arrays, read_arrays, study_data
from pipeline.execute.cluster import connect
from pipeline.execute.stages import run_stage
from pipeline.plan.sweep import choose_batch, plan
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


@pytest.mark.parametrize(("workers", "width", "size", "chains", "bound"), [
    (2, 8, 5, 4, "the 5 zeta0 of one p"),
    (20, 8, 1, 20, "20 cells / 20 workers"),
    (64, 8, 1, 20, "20 cells / 64 workers"),
    (2, 4, 4, 8, "the vector width (4 doubles)"),
    (8, 8, 2, 12, "20 cells / 8 workers"),
])
def test_plan_chooses_the_batch_from_the_vector_width_and_the_workers(workers, width, size, chains, bound):
    paper = load_study(JOBS / "paper.yaml")
    b = choose_batch(paper, workers, width)
    assert (b.size, b.chains) == (size, chains)
    assert bound in b.reason and f"{chains} chains" in b.reason
    assert (f"{size} cells of one p per task (SIMD lanes)" if size > 1 else "1 cell per task") in b.reason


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
