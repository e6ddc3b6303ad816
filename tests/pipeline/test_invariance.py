"""Segmentation and worker-count invariance: neither segment_points nor --workers changes a computed bit."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import zarr

from conftest import RESULT_ARRAYS, TINY, TINY_REFINED, assert_same_arrays, read_arrays, study_data, sweep_only
from pipeline.stages.chain import pending_chains
from pipeline.execute.cluster import connect
from pipeline.plan.sweep import plan
from pipeline.store.layout import store_path
from pipeline.study.study import study_from_data
from rotorkernel import CONTINUED, DIVERGED, NOT_RUN, OK, RESTARTED


def test_reference_exercises_divergence_and_restart(tiny_reference):
    """The tiny study must cross segment boundaries on DIVERGED and RESTARTED points to be a real check."""
    status = tiny_reference.arrays["status"]
    sp = tiny_reference.study.segment_points
    assert np.any(status == DIVERGED) and np.any(status == RESTARTED), status
    # some divergence ends a segment, so the next segment's first point restarts across the boundary
    ends = [i for i in range(sp - 1, status.shape[-1] - 1, sp)]
    assert any(status[0, ip, i] == DIVERGED and status[0, ip, i + 1] == RESTARTED
               for ip in range(status.shape[1]) for i in ends), status
    assert np.isnan(tiny_reference.arrays["lyapunov"][status == DIVERGED]).all()
    assert np.isfinite(tiny_reference.arrays["lyapunov"][status != DIVERGED]).all()


@pytest.mark.parametrize("workers", [2, 1])
def test_segmentation_and_workers_do_not_change_results(tiny_reference, tmp_path, workers):
    """segment_points 1, 3 and whole-cell on `workers` workers equal the reference (3, 2 workers) bit for bit."""
    want = {k: tiny_reference.arrays[k] for k in RESULT_ARRAYS}
    n_s = len(tiny_reference.study.s)
    variants = {1: 1, n_s: 100} if workers == 2 else {3: 3}  # effective -> requested segment_points
    with connect(tiny_reference.study, workers=workers) as conn:
        assert conn.workers == workers
        for effective, requested in variants.items():
            study = study_from_data(study_data(TINY, segment_points=requested))
            assert study.segment_points == effective
            store = sweep_only(study, tmp_path / f"sp{requested}", conn)
            got = read_arrays(store)
            assert np.all(got["done"] == 1) and got["done"].shape[-1] == -(-n_s // effective)
            assert_same_arrays({k: got[k] for k in RESULT_ARRAYS}, want,
                               f"segment_points={requested}, workers={workers}: ")


def test_refinement_and_continuation_do_not_depend_on_segmentation(tmp_path):
    """With refinement and after_divergence = continue, segment_points 7, 1 and 9, and a resume, give the same bits.

    The reference must refine some points, end a segment on a real divergence and
    start the next segment CONTINUED from the diverged point's start state.
    """
    n_s = len(TINY_REFINED["grid"]["s"])
    ip = TINY_REFINED["grid"]["p"].index(3)
    with connect(study_from_data(TINY_REFINED), workers=2) as conn:
        stores = {sp: read_arrays(sweep_only(study_from_data(study_data(TINY_REFINED, segment_points=sp)),
                                             tmp_path / f"sp{sp}", conn))
                  for sp in (7, 1, n_s)}
        # resume: forget p = 3's second segment; it must start again from the stored start state of s = 1.0
        study = study_from_data(TINY_REFINED)
        shutil.copytree(tmp_path / "sp7", tmp_path / "resumed")
        g = zarr.open_group(str(store_path(tmp_path / "resumed")), mode="r+", zarr_format=3)
        g["done"][0, ip, 1] = 0
        g["status"][0, ip, 7:] = NOT_RUN
        for name in ("section", "final_state", "start_state", "lyapunov", "error_estimate"):
            g[name][0, ip, 7:] = np.nan
        (tasks, start), = pending_chains(g, plan(study))
        assert start.follows_divergence and start.state == tuple(stores[7]["start_state"][0, ip, 6])
        stores["resumed"] = read_arrays(sweep_only(study, tmp_path / "resumed", conn))
    ref = stores[7]
    status, start = ref["status"], ref["start_state"]
    assert np.any(ref["refined"] & (status == OK)), ref["steps_per_rev"]
    assert np.all(ref["steps_per_rev"][ref["refined"]] == 400)
    assert np.all(ref["steps_per_rev"][~ref["refined"]] == 200)
    assert status[0, ip, 6] == DIVERGED and status[0, ip, 7] == CONTINUED, status
    assert np.array_equal(start[0, ip, 7], start[0, ip, 6])  # the last good state, not the initial one
    assert not np.any(status == RESTARTED)
    assert np.isnan(ref["error_estimate"][status == DIVERGED]).all()
    assert np.all(ref["error_estimate"][status == OK] >= 0)
    for sp in (1, n_s, "resumed"):
        assert_same_arrays({k: stores[sp][k] for k in RESULT_ARRAYS}, {k: ref[k] for k in RESULT_ARRAYS},
                           f"segment_points={sp}: ")
