"""Table 1: periodic s-intervals and their writers."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from pipeline.report import table as T
from rotorkernel.classify import Label, classify_cell

PERIODIC = Label.PERIODIC
from rotorkernel.status import DIVERGED as DIVERGED_STATUS

# The study's grid: s = 0.05 .. 6.00 in steps of 0.05, computed by rounding.
S_GRID = np.round(0.05 * np.arange(1, 121), 2)
WINDOW = (2.35, 6.0)


#: Position of each grid value: masks are built by index, without the tolerant
#: comparisons of the code under test (a value off the grid is a KeyError).
INDEX = {float(x): i for i, x in enumerate(S_GRID)}


def mask(*ranges: tuple[float, float]) -> np.ndarray:
    """Periodic at the grid points from a to b (both grid values) of each range."""
    out = np.zeros(S_GRID.size, dtype=bool)
    for a, b in ranges:
        out[INDEX[a]:INDEX[b] + 1] = True
    return out


@pytest.mark.parametrize(
    ("periodic", "expected"),
    [
        pytest.param(mask((2.0, 2.6)), [(2.35, 2.6)], id="starts-before-window-2.30-excluded"),
        pytest.param(mask((2.35, 2.35)), [(2.35, 2.35)], id="single-point-at-lower-edge"),
        pytest.param(mask((5.9, 6.0)), [(5.9, 6.0)], id="upper-edge-6.0-included"),
        pytest.param(mask((2.30, 2.30)), [], id="only-2.30-is-outside"),
        pytest.param(mask((3.0, 3.0), (4.1, 4.1)), [(3.0, 3.0), (4.1, 4.1)], id="single-points"),
        pytest.param(mask((2.5, 2.8), (2.9, 3.2)), [(2.5, 2.8), (2.9, 3.2)], id="one-point-gap"),
        pytest.param(np.ones(S_GRID.size, bool), [(2.35, 6.0)], id="all-periodic"),
        pytest.param(np.zeros(S_GRID.size, bool), [], id="none-periodic"),
    ],
)
def test_periodic_intervals(periodic, expected):
    assert T.periodic_intervals(S_GRID, periodic, WINDOW) == expected  # exact: S_GRID is rounded


def test_window_edges_survive_float_noise():
    s = 0.05 * np.arange(1, 121)  # 0.05 * 47 = 2.3500000000000001 or 2.3499999999999996
    s[46] = np.nextafter(2.35, 0.0)
    s[-1] = np.nextafter(6.0, 7.0)
    got = T.periodic_intervals(s, np.ones(s.size, bool), WINDOW)
    assert len(got) == 1 and got[0][0] == s[46] and got[0][1] == s[-1]


def test_diverged_point_breaks_a_run():
    """A diverged point inside a periodic run: the classifier labels it (not the test), Table 1 splits the run."""
    rng = np.random.default_rng(7)
    rows = rng.uniform(0.1, 0.9, size=(S_GRID.size, 1, 10))
    sections = np.repeat(rows, 12, axis=1)  # every point a fixed point (period-1)
    status = np.zeros(S_GRID.size, dtype=np.int8)  # rotorkernel.status.OK
    status[INDEX[3.2]] = DIVERGED_STATUS
    labels = classify_cell(sections, np.full(S_GRID.size, -0.5), status)
    periodic = (labels.code == PERIODIC) & mask((3.0, 3.5))
    assert T.periodic_intervals(S_GRID, periodic, WINDOW) == [(3.0, 3.15), (3.25, 3.5)]


def test_periodic_intervals_rejects_unsorted_grid_and_bad_shapes():
    with pytest.raises(ValueError, match="increasing"):
        T.periodic_intervals(S_GRID[::-1], np.ones(S_GRID.size, bool), WINDOW)
    with pytest.raises(ValueError, match="periodic"):
        T.periodic_intervals(S_GRID, np.ones(3, bool), WINDOW)
    with pytest.raises(ValueError, match="window"):
        T.periodic_intervals(S_GRID, np.ones(S_GRID.size, bool), (6.0, 2.35))


# ------------------------------------------------------------------------- Table1
ZETA0 = (0.05, 0.1)
P = (0.5, 3.0)


@pytest.fixture
def table() -> T.Table1:
    periodic = np.zeros((2, 2, S_GRID.size), dtype=bool)
    periodic[0, 0] = mask((2.0, 2.8), (4.1, 4.1))
    periodic[0, 1] = mask((5.0, 6.0))
    periodic[1, 1] = mask((1.0, 2.3))  # periodic only outside the window
    return T.table1(S_GRID, ZETA0, P, periodic, WINDOW)


def test_table1_intervals_and_decimals(table):
    assert table.decimals == 2
    assert table.intervals[0][0] == ((2.35, 2.8), (4.1, 4.1))  # rounded: exact floats
    assert table.intervals[1][1] == ()
    assert table.cell(0, 0) == "2.35–2.80, 4.10"
    assert table.cell(1, 0) == "–"


def test_table1_rejects_wrong_mask_shape():
    with pytest.raises(ValueError, match="n_zeta0, n_p, n_s"):
        T.table1(S_GRID, ZETA0, P, np.zeros((2, 3, S_GRID.size), bool), WINDOW)


def test_json_structure_is_exact(table):
    data = json.loads(T.table1_json(table))
    assert data == {
        "s_window": [2.35, 6.0],
        "rows": [
            {"zeta0": 0.05, "p": 0.5, "intervals": [[2.35, 2.8], [4.1, 4.1]]},
            {"zeta0": 0.05, "p": 3.0, "intervals": [[5.0, 6.0]]},
            {"zeta0": 0.1, "p": 0.5, "intervals": []},
            {"zeta0": 0.1, "p": 3.0, "intervals": []},
        ],
    }
    assert list(data) == ["s_window", "rows"] and list(data["rows"][0]) == ["zeta0", "p", "intervals"]
    assert T.table1_json(table) == json.dumps(data, indent=2)


def test_markdown_cells(table):
    md = T.table1_markdown(table)
    rows = [line for line in md.splitlines() if line.startswith("|")]
    assert rows[0] == "| ζ0 | p = 0.5 | p = 3 |"
    assert rows[2] == "| 0.05 | 2.35–2.80, 4.10 | 5.00–6.00 |"
    assert rows[3] == "| 0.1 | – | – |"


def test_csv_round_trips(table):
    rows = list(csv.reader(io.StringIO(T.table1_csv(table))))
    assert rows == [
        ["zeta0 (s in [2.35, 6.00])", "p=0.5", "p=3"],
        ["0.05", "2.35–2.80, 4.10", "5.00–6.00"],
        ["0.1", "–", "–"],
    ]


def test_latex_booktabs(table):
    tex = T.table1_latex(table)
    lines = tex.splitlines()
    for rule in (r"\toprule", r"\midrule", r"\bottomrule"):
        assert lines.count(rule) == 1
    assert lines.index(r"\toprule") < lines.index(r"\midrule") < lines.index(r"\bottomrule")
    assert r"0.05 & 2.35--2.80, 4.10 & 5.00--6.00 \\" in lines
    assert r"0.1 & -- & -- \\" in lines
    assert "–" not in tex


def test_writers_are_deterministic(table):
    periodic = np.zeros((2, 2, S_GRID.size), dtype=bool)
    periodic[0, 0] = mask((2.0, 2.8), (4.1, 4.1))
    periodic[0, 1] = mask((5.0, 6.0))
    periodic[1, 1] = mask((1.0, 2.3))
    again = T.table1(S_GRID, ZETA0, P, periodic, WINDOW)
    for writer in (T.table1_markdown, T.table1_csv, T.table1_latex, T.table1_json):
        assert writer(again) == writer(table)
