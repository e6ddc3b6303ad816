"""The task plan: segments, chains, task names and step counts, and their alignment with the store."""

from __future__ import annotations

import math

import numpy as np
import pytest
import zarr

from pipeline.plan.sweep import Segment, plan, segments
from pipeline.store.layout import prepare_store, store_path
from pipeline.study.study import study_from_data

from conftest import TINY, study_data


def grid_study(n_zeta0: int, n_p: int, n_s: int, segment_points: int, **numerics):
    """A valid study with the given grid sizes (figures point at the first grid values)."""
    zeta0 = [0.01 * (k + 1) for k in range(n_zeta0)]
    p = [0.5 * (k + 1) for k in range(n_p)]
    s = [round(0.5 + 0.25 * k, 2) for k in range(n_s)]
    data = study_data(
        TINY,
        model={},
        grid={"zeta0": zeta0, "p": p, "s": s},
        segment_points=segment_points,
        numerics={"steps_per_rev": 40, "transient_revs": 3, "record_revs": 2,
                  "max_steps_per_rev": numerics.get("steps_per_rev", 40), **numerics},
        report={"s_window": [s[0], s[-1]]},
        figures={"bifurcation": {"zeta0": zeta0[0], "p": p[0]},
                 "detail": {"zeta0": zeta0[0], "p": p[0], "s": [s[0]]},
                 "forces": {"zeta0": zeta0[0], "s": s[-1]}, "detail_revs": 1},
    )
    return study_from_data(data)


@pytest.mark.parametrize(
    ("n", "k", "expected"),
    [
        (1, 1, [(0, 1)]),
        (5, 1, [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]),
        (6, 3, [(0, 3), (3, 6)]),
        (7, 3, [(0, 3), (3, 6), (6, 7)]),
        (9, 4, [(0, 4), (4, 8), (8, 9)]),
        (4, 4, [(0, 4)]),
        (4, 10, [(0, 4)]),
    ],
)
def test_segments_table(n, k, expected):
    segs = segments(n, k)
    assert [(x.start, x.stop) for x in segs] == expected
    assert [x.index for x in segs] == list(range(len(expected)))
    assert all(isinstance(x, Segment) and x.size == x.stop - x.start for x in segs)


@pytest.mark.parametrize(("n", "k"), [(0, 1), (3, 0), (-1, 2), (2, -3)])
def test_segments_refuses_empty_grids_and_sizes(n, k):
    with pytest.raises(ValueError, match="must be >= 1"):
        segments(n, k)


# (n_zeta0, n_p, n_s, segment_points, transient_revs, record_revs, steps_per_rev)
CASES = [
    pytest.param(1, 1, 1, 1, 3, 2, 40, id="one-point"),
    pytest.param(1, 2, 9, 3, 3, 2, 40, id="exact-multiple"),
    pytest.param(2, 1, 10, 3, 5, 1, 40, id="short-last-segment"),
    pytest.param(2, 3, 7, 1, 0, 4, 12, id="one-point-segments-no-transient"),
    pytest.param(3, 2, 16, 2, 7, 3, 24, id="many-cells"),
    pytest.param(1, 2, 15, 4, 30, 24, 600, id="smoke-like"),
    pytest.param(1, 1, 6, 6, 2, 2, 40, id="whole-cell"),
    pytest.param(2, 2, 6, 50, 2, 2, 40, id="larger-than-cell-is-clamped"),
]


@pytest.mark.parametrize(("nz", "np_", "ns", "k", "transient", "record", "spr"), CASES)
def test_plan_properties(tmp_path, nz, np_, ns, k, transient, record, spr):
    study = grid_study(nz, np_, ns, k, transient_revs=transient, record_revs=record, steps_per_rev=spr)
    k_eff = min(k, ns)
    assert study.segment_points == k_eff
    p = plan(study)

    # segments: count, size bound, exact in-order cover of 0..n-1, boundaries on multiples of k
    assert len(p.segments) == math.ceil(ns / k_eff)
    assert all(1 <= seg.size <= k_eff for seg in p.segments)
    covered = [i for seg in p.segments for i in range(seg.start, seg.stop)]
    assert covered == list(range(ns))
    assert [seg.index for seg in p.segments] == list(range(len(p.segments)))
    assert all(seg.start % k_eff == 0 for seg in p.segments)
    assert all(seg.stop % k_eff == 0 or seg.stop == ns for seg in p.segments)

    # one chain per cell, in store order (zeta0 outer, p inner), each running the segments in order
    assert len(p.chains) == nz * np_ == len(p.cells)
    for i, chain in enumerate(p.chains):
        iz, ip = divmod(i, np_)
        assert [t.segment for t in chain] == list(p.segments)
        for t in chain:
            assert (t.cell.iz, t.cell.ip) == (iz, ip) == (p.cells[i].iz, p.cells[i].ip)
            assert (t.cell.zeta0, t.cell.p) == (study.zeta0[iz], study.p[ip])
            assert t.s == study.s[t.segment.start:t.segment.stop]
            assert t.restart_state == study.initial_state
            assert t.numerics == study.numerics and t.model == study.model.params

    # task names: unique and stable (the same plan twice gives the same names)
    names = [t.name for t in p.tasks]
    assert len(names) == len(set(names)) == nz * np_ * len(p.segments)
    assert names == [t.name for t in plan(study).tasks]

    # steps: every point of every cell, transient plus record, at steps_per_rev
    want = nz * np_ * ns * (transient + record) * spr
    assert p.total_steps == want == study.total_steps
    assert sum(t.steps for t in p.tasks) == want

    # the store's chunks along s are exactly the plan's segments
    path = store_path(tmp_path)
    assert prepare_store(path, study, p) is True
    g = zarr.open_group(str(path), mode="r", zarr_format=3)
    chunk = g["section"].chunks[2]
    assert chunk == k_eff
    for name in ("final_state", "start_state", "status", "lyapunov"):
        assert g[name].chunks[2] == chunk, name
    assert all(seg.start % chunk == 0 and (seg.stop % chunk == 0 or seg.stop == ns) for seg in p.segments)
    assert g["section"].shape == (nz, np_, ns, record, 10)
    assert g["done"].shape == (nz, np_, len(p.segments)) and g["done"].chunks == (1, 1, 1)
    np.testing.assert_array_equal(g["segment_start"][...], [seg.start for seg in p.segments])
    # a second prepare of the same study reuses the store
    assert prepare_store(path, study, p) is False
