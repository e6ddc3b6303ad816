"""Multistability counts per cell, from hand-made census arrays (a table of cases)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.report.multistability import cell_counts, multistability_json, multistability_markdown

P1, P2, QP = 1, 2, 3  # label codes: only their equality matters here


def _labels(*rows):
    out = np.full((len(rows), 4), -1, np.int8)
    for i, row in enumerate(rows):
        out[i, :len(row)] = row
    return out


def _sizes(*rows):
    out = np.full((len(rows), 4), np.nan)
    for i, row in enumerate(rows):
        out[i, :len(row)] = row
    return out


CASES = [
    # n_attractors, labels and sizes per point, n_diverged, up, down
    #   -> (points, several, kinds, sizes, most, differ, diverged)
    ([1, 1, 1], _labels([P1], [P1], [QP]), _sizes([0.5], [0.6], [12.0]), [0, 0, 0], [P1, P1, QP], [P1, P1, QP],
     (3, 0, 0, 0, 1, 0, 0)),
    # a torus beside a small period-2 orbit (12.7 against 1.5: different sizes), three period-2 arcs
    # of similar size (one kind, ratio 1.4: not different sizes)
    ([2, 1, 3], _labels([QP, P2], [P1], [P2, P2, P2]), _sizes([12.7, 1.5], [0.5], [1.42, 2.0, 1.8]), [1, 0, 2],
     [QP, P1, P2], [P2, P1, P2], (3, 2, 1, 1, 3, 1, 3)),
    # a small torus near a period-2 orbit: different kinds, not different sizes; uncomputed points
    # (n = -1) count nowhere, whatever their slots hold
    ([-1, 2, -1], _labels([], [QP, P2], [P1, P2]), _sizes([], [1.9, 1.6], [9.0, 1.0]), [5, 0, 7], [P1, P1, P1], None,
     (1, 1, 1, 0, 2, None, 0)),
    # the ratio is of the computed slots only, and exactly 2 is not more than 2
    ([2, 2], _labels([QP, QP, QP], [P1, P2]), _sizes([4.0, 2.0, 0.1], [1.0, 2.01]), [0, 0], [QP, P1], [QP, P1],
     (2, 2, 1, 1, 2, 0, 0)),
]


@pytest.mark.parametrize("n, labels, sizes, diverged, up, down, expected", CASES)
def test_cell_counts(n, labels, sizes, diverged, up, down, expected):
    r = cell_counts(0.05, 2.0, np.array(n), labels, sizes, np.array(diverged), np.array(up),
                    None if down is None else np.array(down))
    assert (r.points, r.several, r.different_kinds, r.different_sizes, r.max_attractors, r.up_down_differ,
            r.diverged_starts) == expected


def test_markdown_and_json_carry_every_cell_and_the_totals():
    rows = [cell_counts(z, 2.0, np.array(n), lab, sz, np.array(d), np.array(u), None if dn is None else np.array(dn))
            for z, (n, lab, sz, d, u, dn, _) in zip((0.01, 0.02, 0.05), CASES)]
    md = multistability_markdown(rows)
    assert md.count("\n| 0.0") == 3 and "| all |  | 7 | 3 | 2 | 1 | 3 | 1 | 3 |" in md
    doc = json.loads(multistability_json(rows))
    assert [c["zeta0"] for c in doc["cells"]] == [0.01, 0.02, 0.05] and doc["cells"][2]["up_down_differ"] is None
