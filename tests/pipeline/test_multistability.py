"""Multistability counts per cell, from hand-made census arrays (a table of cases)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.multistability import cell_counts, multistability_json, multistability_markdown

P1, P2, QP = 1, 2, 3  # label codes: only their equality matters here


def _labels(*rows):
    out = np.full((len(rows), 4), -1, np.int8)
    for i, row in enumerate(rows):
        out[i, :len(row)] = row
    return out


CASES = [
    # n_attractors, labels per point, n_diverged, up, down -> (points, several, kinds, most, differ, diverged)
    ([1, 1, 1], _labels([P1], [P1], [QP]), [0, 0, 0], [P1, P1, QP], [P1, P1, QP], (3, 0, 0, 1, 0, 0)),
    ([2, 1, 3], _labels([QP, P2], [P1], [P2, P2, P2]), [1, 0, 2], [QP, P1, P2], [P2, P1, P2], (3, 2, 1, 3, 1, 3)),
    ([-1, 2, -1], _labels([], [P1, P2], []), [5, 0, 7], [P1, P1, P1], None, (1, 1, 1, 2, None, 0)),
]


@pytest.mark.parametrize("n, labels, diverged, up, down, expected", CASES)
def test_cell_counts(n, labels, diverged, up, down, expected):
    r = cell_counts(0.05, 2.0, np.array(n), labels, np.array(diverged), np.array(up),
                    None if down is None else np.array(down))
    assert (r.points, r.several, r.different_kinds, r.max_attractors, r.up_down_differ, r.diverged_starts) == expected


def test_markdown_and_json_carry_every_cell_and_the_totals():
    rows = [cell_counts(z, 2.0, np.array(n), lab, np.array(d), np.array(u), None if dn is None else np.array(dn))
            for z, (n, lab, d, u, dn, _) in zip((0.01, 0.02, 0.05), CASES)]
    md = multistability_markdown(rows)
    assert md.count("\n| 0.0") == 3 and "| all |  | 7 | 3 | 2 | 3 | 1 | 3 |" in md
    doc = json.loads(multistability_json(rows))
    assert [c["zeta0"] for c in doc["cells"]] == [0.01, 0.02, 0.05] and doc["cells"][2]["up_down_differ"] is None
