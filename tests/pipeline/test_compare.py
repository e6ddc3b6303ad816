"""Comparison with the published Table 1: Jaccard index over grid points and explanations from data."""

from __future__ import annotations

import json
from pathlib import Path
import math

import numpy as np
import pytest

from pipeline.report import compare as K
from tests.pipeline.conftest import REPO

PUBLISHED = REPO / "jobs" / "paper-table1.json"
GRID = np.round(np.arange(1, 121) * 0.05, 2)   # the paper study's s-grid
WINDOW = (2.35, 6.0)


def test_published_table_is_the_issue_table():
    pub = K.load_published(PUBLISHED)
    assert pub.s_window == WINDOW and pub.zeta0 == (0.01, 0.02, 0.05, 0.1, 0.2) and pub.p == (0.5, 1, 2, 3)
    assert pub.cell(0.02, 0.5) is None and pub.cell(0.1, 1) is None
    assert pub.cell(0.2, 2) == ()
    assert pub.cell(0.05, 2) == ((4.35, 4.50),) and pub.cell(0.01, 0.5) == ((3.45, 6.0),)
    assert sum(c is not None for row in pub.intervals for c in row) == 18


@pytest.mark.parametrize("a, b, expected", [
    ([(2.35, 4.55)], [(2.35, 4.55)], 1.0),
    ([], [], 1.0),
    ([(2.35, 2.40)], [], 0.0),
    ([(2.35, 2.50)], [(2.45, 2.60)], 2 / 6),          # {2.45, 2.50} of {2.35 .. 2.60}
    ([(4.35, 4.50)], [(4.35, 4.40)], 2 / 4),
    ([(2.0, 2.45)], [(2.35, 2.45)], 1.0),            # outside the window does not count
    ([(3.0, 3.0), (3.1, 3.2)], [(3.0, 3.2)], 4 / 5),  # a gap at 3.05
])
def test_jaccard_over_grid_points(a, b, expected):
    got = K.jaccard(K.interval_mask(GRID, a, WINDOW), K.interval_mask(GRID, b, WINDOW))
    assert got == pytest.approx(expected, abs=1e-12)


def test_the_fixed_step_table_agrees_at_the_stated_mean():
    """The fixed-step (600 steps, no refinement) Table 1 against the paper: mean Jaccard 0.645, 4 exact
    cells, the figure measured independently when the comparison was specified. The table is kept as
    test data (tests/pipeline/data/table1_fixed_step.json, results/paper/table1.json of that run)."""
    pub = K.load_published(PUBLISHED)
    ours = json.loads((Path(__file__).parent / "data" / "table1_fixed_step.json").read_text())
    rows = []
    for row in ours["rows"]:
        iv = tuple(tuple(x) for x in row["intervals"])
        mask = K.interval_mask(GRID, iv, WINDOW)
        ev = evidence(published=K.interval_mask(GRID, pub.cell(row["zeta0"], row["p"]) or (), WINDOW), strict=mask)
        rows.append(K.compare_cell(row["zeta0"], row["p"], pub.cell(row["zeta0"], row["p"]), GRID, WINDOW,
                                   {"strict": (iv, mask)}, ev))
    mean, exact, n = K.layer_summary(rows, "strict")
    assert (round(mean, 3), exact, n) == (0.645, 4, 18)


# ---------------------------------------------------------------------- explanations
S5 = np.array([3.0, 3.05, 3.1, 3.15, 3.2])


def evidence(**kw) -> K.CellEvidence:
    n = len(kw.get("s", kw.get("published", S5)))
    base = dict(s=S5 if n == 5 else GRID, published=np.zeros(n, bool), strict=np.zeros(n, bool),
                periodic_share=np.full(n, np.nan), nonperiodic_share=np.full(n, np.nan),
                down_periodic=np.zeros(n, bool), down_nonperiodic=np.zeros(n, bool),
                band_k=np.zeros(n, int), band_width=np.full(n, np.nan), refined=np.zeros(n, bool))
    base.update({k: v if k == "census" else np.asarray(v) for k, v in kw.items()})
    return K.CellEvidence(**base)


T, F = True, False
CASES = [
    # name, evidence overrides, expected [(reason, s points)]
    ("agree", dict(published=[T, T, F, F, F], strict=[T, T, F, F, F]), []),
    ("coexisting periodic from the ensemble",
     dict(published=[T] * 5, strict=[T, F, F, T, T], periodic_share=[1, .1, .2, 1, 1]),
     [("coexisting attractor", (3.05, 3.1))]),
    ("coexisting periodic on the coast-down",
     dict(published=[T] * 5, strict=[F, T, T, T, T], down_periodic=[T, F, F, F, F]),
     [("coexisting attractor", (3.0,))]),
    ("coexisting torus where the paper says not periodic",
     dict(published=[F] * 5, strict=[T, T, F, F, F], nonperiodic_share=[0.5, 0, 0, 0, 0]),
     [("coexisting attractor", (3.0,)), ("unexplained", (3.05,))]),
    ("a periodic share does not explain a point the paper calls not periodic",
     dict(published=[F] * 5, strict=[T, F, F, F, F], periodic_share=[1, 0, 0, 0, 0]),
     [("unexplained", (3.0,))]),
    ("k-band torus",
     dict(published=[T] * 5, strict=[T, T, F, F, T], band_k=[0, 0, 2, 2, 0], band_width=[0, 0, .004, .012, 0]),
     [("k-band torus", (3.1, 3.15))]),
    ("coexisting comes before k-band",
     dict(published=[T] * 5, strict=[F] * 5, band_k=[2] * 5, band_width=[.01] * 5, periodic_share=[0, .5, 0, 0, 0]),
     [("coexisting attractor", (3.05,)), ("k-band torus", (3.0, 3.1, 3.15, 3.2))]),
    ("refinement just before a run explains the run",
     dict(published=[T] * 5, strict=[T, T, F, F, T], refined=[F, T, F, F, F]),
     [("refined near-wall path", (3.1, 3.15))]),
    ("refinement after a point does not explain it",
     dict(published=[T] * 5, strict=[F, F, T, T, T], refined=[F, T, F, F, F]),
     [("refined near-wall path", (3.05,)), ("unexplained", (3.0,))]),
    ("refinement two points before a run does not explain it",
     dict(published=[T] * 5, strict=[T, T, T, F, T], refined=[F, T, F, F, F]),
     [("unexplained", (3.15,))]),
]


@pytest.mark.parametrize("name, over, expected", CASES, ids=[c[0] for c in CASES])
def test_explanations(name, over, expected):
    got = K.explain_cell(evidence(**over))
    assert [(e.reason, e.s) for e in got] == expected


def test_explanation_details_carry_the_numbers():
    ev = evidence(published=[T] * 5, strict=[F] * 5, band_k=[2, 2, 0, 0, 0], band_width=[.004, .012, 0, 0, 0],
                  periodic_share=[0, 0, .0625, .125, 0], down_periodic=[F, F, F, T, T])
    got = {e.reason: e.detail for e in K.explain_cell(ev)}
    assert got["k-band torus"] == "k = 2; band width 0.0040-0.0120 of the attractor's size"
    assert "share of the ensemble 0.00-0.12" in got["coexisting attractor"]
    assert "downward sweep at 2 of 3 points" in got["coexisting attractor"]
    one = K.explain_cell(evidence(published=[T] * 5, strict=[F, T, T, T, T], band_k=[2, 0, 0, 0, 0],
                                  band_width=[.004, 0, 0, 0, 0]))
    assert one[0].detail == "k = 2; band width 0.0040 of the attractor's size"
    blind = K.explain_cell(evidence(published=[T] * 5, strict=[F, T, T, T, T], census=False))
    assert blind[0].reason == "unexplained" and "no census" in blind[0].detail


def test_unreadable_cell_has_no_jaccard_and_writers_say_so():
    pub = K.load_published(PUBLISHED)
    mask = K.interval_mask(GRID, [(4.0, 4.2)], WINDOW)
    layers = {"strict": (((4.0, 4.2),), mask), "any start": (((4.0, 4.3),), K.interval_mask(GRID, [(4.0, 4.3)], WINDOW))}
    rows = [K.compare_cell(0.02, 0.5, None, GRID, WINDOW, layers, None),
            K.compare_cell(0.02, 1, pub.cell(0.02, 1), GRID, WINDOW, layers,
                           evidence(s=GRID, published=K.interval_mask(GRID, pub.cell(0.02, 1), WINDOW), strict=mask))]
    assert [a.jaccard for a in rows[0].layers] == [None, None]
    # published 4.15-4.40 (6 points); strict 4.00-4.20 (5 points); 2 shared, 9 in the union
    assert rows[1].layers[0].jaccard == pytest.approx(2 / 9)
    doc = json.loads(K.compare_json(rows, pub))
    assert doc["summary"][0] == {"layer": "strict", "mean_jaccard": pytest.approx(2 / 9), "exact": 0, "cells": 1}
    assert doc["cells"][0]["published"] is None and doc["cells"][1]["published"] == [[4.15, 4.4]]
    md = K.compare_markdown(rows, pub, GRID)
    assert "| 0.02 | 0.5 | (unreadable) | 4.00–4.20 | 4.00–4.30 |" in md
    assert "unexplained at s = 4.00–4.10, 4.25–4.40" in md
    assert not math.isnan(K.layer_summary(rows, "any start")[0])
