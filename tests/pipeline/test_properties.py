"""Properties of the grid, the plan, Table 1's intervals and the study identity (hypothesis).

Every property runs a fixed, derandomised set of examples, so the suite stays
deterministic; ``max_examples`` is modest to keep the file within seconds.
"""

from __future__ import annotations

import tempfile
from decimal import Decimal
from pathlib import Path

import numpy as np
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.plan.sweep import plan, segments
from pipeline.study.grid import s_grid
from pipeline.study.study import load_study
from pipeline.report.table import periodic_intervals

FAST = settings(derandomize=True, max_examples=60, deadline=None)


# ---------------------------------------------------------------------- s-grid
@FAST
@given(a=st.integers(1, 500), d=st.integers(1, 50), n=st.integers(0, 150), extra=st.integers(0, 99))
def test_s_grid_is_exact_in_decimal(a, d, n, extra):
    """start + k step is the decimal number as written, for k = 0 .. n, and stop is honoured."""
    start, step = a / 100, d / 100
    stop_dec = Decimal(a) / 100 + n * Decimal(d) / 100 + Decimal(extra) / 10000 * d  # < one step past
    grid = s_grid(start, step=step, stop=float(stop_dec))
    expected = [float(Decimal(a) / 100 + k * Decimal(d) / 100) for k in range(n + 1)]
    assert list(grid) == expected
    # stored as written: the float of the decimal literal, e.g. 2.35, not 0.05 * 47 = 2.3500000000000001
    assert all(Decimal(repr(x)) == Decimal(a + k * d) / 100 for k, x in enumerate(grid))


# -------------------------------------------------------------------- segments
@FAST
@given(n=st.integers(1, 300), m=st.integers(1, 40))
def test_segments_partition_the_grid(n, m):
    segs = segments(n, m)
    assert [g.index for g in segs] == list(range(len(segs)))
    assert segs[0].start == 0 and segs[-1].stop == n
    assert all(a.stop == b.start for a, b in zip(segs, segs[1:]))
    assert all(g.size == m for g in segs[:-1]) and 1 <= segs[-1].size <= m
    assert len(segs) == -(-n // m)


# --------------------------------------------------------- periodic_intervals
def _naive_intervals(s, periodic, lo, hi):
    out, run = [], None
    for x, per in zip(s, periodic):
        inside = lo <= x <= hi
        if per and inside:
            run = (run[0], x) if run else (x, x)
        elif run:
            out.append(run)
            run = None
    if run:
        out.append(run)
    return out


@FAST
@given(flags=st.lists(st.booleans(), min_size=1, max_size=80), data=st.data())
def test_periodic_intervals_equal_a_naive_scan(flags, data):
    n = len(flags)
    s = [float(Decimal(k + 1) * Decimal("0.05")) for k in range(n)]  # exact decimals
    # window edges on grid points, and one step beyond either end of the grid
    lo_k = data.draw(st.integers(0, n + 1), label="lo_k")
    hi_k = data.draw(st.integers(lo_k, n + 1), label="hi_k")
    lo, hi = float(Decimal(lo_k) * Decimal("0.05")), float(Decimal(hi_k) * Decimal("0.05"))
    got = periodic_intervals(np.array(s), np.array(flags), (lo, hi))
    assert got == _naive_intervals(s, flags, lo, hi)


# ------------------------------------------------------------- study identity
BASE = {
    "name": "prop",
    "model": {"Pm": 0.2, "Pk": 0.5, "Pr": 0.3, "b": 0.5, "alpha": 0.735, "zeta2": 0.02, "gamma": 0.0285775},
    "grid": {"zeta0": [0.05], "p": [1.0, 3.0], "s": {"start": 0.5, "stop": 4.7, "step": 0.3}},
    "numerics": {"steps_per_rev": 600, "transient_revs": 30, "record_revs": 24, "lyapunov": True},
    "initial_state": "static",
    "segment_points": 4,
    "report": {"s_window": [2.3, 4.7]},
    "figures": {"bifurcation": {"zeta0": 0.05, "p": 3.0}, "detail": {"zeta0": 0.05, "p": 3.0, "s": [0.5, 2.3]},
                "forces": {"zeta0": 0.05, "s": 4.4}, "detail_revs": 8},
}
STATIC = [0.0, 0.0, -0.42, 0.0, 0.0, 0.0, -1.72, 0.0, 0.99, 0.0]


def _study(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.yaml"
        path.write_text(yaml.safe_dump(data))
        return load_study(path)


def _changed(section, key, value):
    data = yaml.safe_load(yaml.safe_dump(BASE))
    if section is None:
        data[key] = value
    else:
        data[section][key] = value
    return data


BASE_HASH = _study(BASE).identity_hash()

MODEL_CHANGE = st.tuples(st.sampled_from(sorted(BASE["model"])), st.floats(1.001, 3.0)).map(
    lambda kv: _changed("model", kv[0], BASE["model"][kv[0]] * kv[1]))
GRID_CHANGE = st.one_of(
    st.floats(0.06, 0.5).map(lambda z: _changed("grid", "zeta0", [0.05, z])),
    st.floats(0.5, 2.9).map(lambda p: _changed("grid", "p", [1.0, 3.0, p])),
    st.integers(1, 5).map(lambda k: _changed("grid", "s", {"start": 0.5, "stop": round(4.7 + 0.3 * k, 2),
                                                           "step": 0.3})),
    st.just(_changed("grid", "p", [3.0, 1.0])),
)
NUMERICS_CHANGE = st.one_of(
    st.tuples(st.sampled_from(["steps_per_rev", "transient_revs", "record_revs"]), st.integers(1, 50)).map(
        lambda kv: _changed("numerics", kv[0], BASE["numerics"][kv[0]] + kv[1])),
    st.just(_changed("numerics", "lyapunov", False)),
)
STATE_CHANGE = st.tuples(st.integers(0, 9), st.floats(0.001, 0.005)).map(
    lambda kv: _changed(None, "initial_state", [x + (kv[1] if i == kv[0] else 0.0) for i, x in enumerate(STATIC)]))
NEUTRAL_CHANGE = st.one_of(
    st.sampled_from(["other", "prop-2", "x.y"]).map(lambda n: _changed(None, "name", n)),
    st.sampled_from(["/tmp/elsewhere", "out/a"]).map(lambda o: _changed(None, "output", o)),
    st.integers(1, 50).map(lambda r: _changed("figures", "detail_revs", r)),
    st.just(_changed("figures", "detail", {"zeta0": 0.05, "p": 1.0, "s": [4.4]})),
    st.just(_changed(None, "report", {"s_window": [2.0, 4.0]})),
    st.just(_changed(None, "initial_state", STATIC)),  # 'static' written out in full
)


@settings(derandomize=True, max_examples=40, deadline=None)
@given(data=st.one_of(MODEL_CHANGE, GRID_CHANGE, NUMERICS_CHANGE, STATE_CHANGE))
def test_identity_changes_with_what_determines_the_numbers(data):
    assert _study(data).identity_hash() != BASE_HASH


@settings(derandomize=True, max_examples=20, deadline=None)
@given(data=NEUTRAL_CHANGE)
def test_identity_ignores_names_paths_and_figures(data):
    assert _study(data).identity_hash() == BASE_HASH


def test_plan_chains_cover_the_grid_in_order():
    study = _study(BASE)
    p = plan(study)
    for chain in p.chains:
        assert tuple(x for task in chain for x in task.s) == study.s
        assert {task.identity_hash for task in chain} == {BASE_HASH}
