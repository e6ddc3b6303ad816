"""Multistability counts per cell, from hand-made census arrays (a table of cases)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.report.multistability import cell_counts, multistability_json, multistability_markdown
from rotorkernel.kinds import KIND_CHAOTIC, KIND_ORBIT, KIND_TORUS, KIND_TRANSIENT

PER, QP, CH = 1, 2, 3  # label codes (rotorkernel.classify.Label)
O, T, C, X = KIND_ORBIT, KIND_TORUS, KIND_CHAOTIC, KIND_TRANSIENT


def _slots(rows, fill=-1):
    out = np.full((len(rows), 4), fill, np.int16)
    for i, row in enumerate(rows):
        out[i, :len(row)] = row
    return out


CASES = [
    # n_attractors; per point (kind, label, period) of each slot; n_diverged; up; down
    #   -> (points, by_count, by_kinds, most, with_transients, differ, diverged)
    ([1, 1, 1], [[(O, PER, 1)], [(O, PER, 1)], [(T, QP, 0)]], [0, 0, 0], [PER, PER, QP], [PER, PER, QP],
     (3, {"1": 3}, {}, 1, 0, 0, 0)),
    # a torus beside a stable period-2 orbit; a period-2 record around an unstable orbit is a 2-band
    # torus (its period is the band count, its kind a torus); transients are no attractors
    ([2, 2, 3], [[(T, QP, 0), (O, PER, 2)], [(O, PER, 1), (T, PER, 2)], [(X, PER, 2), (X, QP, 0), (O, PER, 2)]],
     [1, 0, 2], [QP, PER, PER], [PER, PER, PER], (3, {"1": 1, "2": 2}, {"period-1 + torus": 1, "period-2 + torus": 1},
                                                  2, 1, 1, 3)),
    # uncomputed points (n = -1) count nowhere, whatever their slots hold; only transients: 0 attractors
    ([-1, 2, -1, 1], [[], [(C, CH, 0), (O, PER, 2)], [(O, PER, 1)], [(X, PER, 2)]], [5, 0, 7, 0],
     [PER, PER, PER, PER], None, (2, {"0": 1, "2": 1}, {"period-2 + chaotic": 1}, 2, 1, None, 0)),
]


def _arrays(slots):
    """(kinds, the orbits' periods): a period-k record whose orbit is unstable is a torus."""
    kinds = _slots([[k for k, _, _ in row] for row in slots])
    periods = _slots([[p if k in (O, T) else 0 for k, _, p in row] for row in slots])
    return kinds, periods


@pytest.mark.parametrize("n, slots, diverged, up, down, expected", CASES)
def test_cell_counts(n, slots, diverged, up, down, expected):
    r = cell_counts(0.05, 2.0, np.array(n), *_arrays(slots), np.array(diverged), np.array(up),
                    None if down is None else np.array(down))
    assert (r.points, r.by_count, r.by_kinds, r.max_attractors, r.with_transients, r.up_down_differ,
            r.diverged_starts) == expected


def test_markdown_and_json_carry_every_cell_and_the_totals():
    rows = [cell_counts(z, 2.0, np.array(n), *_arrays(sl), np.array(d), np.array(u), None if dn is None else np.array(dn))
            for z, (n, sl, d, u, dn, _) in zip((0.01, 0.02, 0.05), CASES)]
    md = multistability_markdown(rows)
    assert md.count("\n| 0.0") == 3
    assert "| 0 attractors | 1 attractor | 2 attractors |" in md
    assert "| all |  | 8 | 1 | 4 | 3 | period-1 + torus: 1; period-2 + chaotic: 1; period-2 + torus: 1 | 2 | 2 | 1 | 3 |" in md
    doc = json.loads(multistability_json(rows))
    assert [c["zeta0"] for c in doc["cells"]] == [0.01, 0.02, 0.05] and doc["cells"][2]["up_down_differ"] is None
    assert doc["cells"][1]["by_count"] == {"1": 1, "2": 2}
