"""Segmentation and worker-count invariance: neither segment_points nor --workers changes a computed bit."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import RESULT_ARRAYS, TINY, assert_same_arrays, read_arrays, study_data, sweep_only
from pipeline.cluster import connect
from pipeline.study import study_from_data
from rotorkernel import DIVERGED, RESTARTED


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
