"""Table 1 layers and per-point evidence from label arrays; census figures written for real."""

from __future__ import annotations

import numpy as np

from pipeline.report.figures import census as cf
from pipeline.report import layers as L
from pipeline.report.figures import save_figure
from rotorkernel.bands import BandSettings, band_arrays
from rotorkernel.classify import Label
from rotorkernel.params import IPHI, IX0

P, Q, C, D = Label.PERIODIC, Label.QUASI_PERIODIC, Label.CHAOTIC, Label.DIVERGED


def test_layer_masks():
    up = np.array([P, Q, Q, D, Q])
    band_k = np.array([0, 2, 0, 0, 0])
    down = np.array([Q, Q, P, D, Q])
    att = np.array([[P, -1], [Q, -1], [Q, P], [-1, -1], [Q, C]])
    m = L.layer_masks(up, band_k, down, att)
    assert list(m) == list(L.LAYERS)
    assert m[L.STRICT].tolist() == [True, False, False, False, False]
    assert m[L.DOWN].tolist() == [False, False, True, False, False]
    assert m[L.ANY].tolist() == [True, False, True, False, False]
    assert m[L.BAND].tolist() == [True, True, False, False, False]
    assert list(L.layer_masks(up, band_k)) == [L.STRICT, L.BAND]   # no census: no down / any layer


def test_band_arrays_only_for_quasi_periodic_records():
    n = 100
    sec = np.zeros((3, n, 10))
    sec[:, :, IPHI] = 1.0
    wobble = 0.01 * np.sin(2 * np.pi * 0.618 * np.arange(n))
    sec[0, :, IX0] = np.where(np.arange(n) % 2, 1.0, -1.0) + wobble   # 2-band, width ~ 0.02/2
    sec[1, :, IX0] = np.sin(2 * np.pi * 0.618 * np.arange(n))           # a plain torus
    sec[2, :, IX0] = sec[0, :, IX0]
    k, w = band_arrays(sec, np.array([Q, Q, P]), BandSettings(fraction=0.05))
    assert k.tolist() == [2, 0, 0]
    assert 0.005 < w[0] < 0.02 and np.isnan(w[1:]).all()


def test_cell_evidence_shares_by_kind():
    s = np.array([2.3, 2.35, 2.4, 2.45])
    inside = s >= 2.35
    att = np.array([[Q, -1], [P, Q], [Q, C], [D, -1]])
    share = np.array([[1.0, np.nan], [0.25, 0.75], [0.5, 0.5], [np.nan, np.nan]])
    ev = L.cell_evidence(s, inside, np.array([False, True, True, False]), np.array([Q, Q, Q, D]),
                         np.zeros(4, int), np.full(4, np.nan), np.array([Q, P, Q, D]), att, share, np.zeros(4, bool))
    assert ev.s.tolist() == [2.35, 2.4, 2.45]
    assert ev.periodic_share.tolist() == [0.25, 0.0, 0.0]
    assert ev.nonperiodic_share.tolist() == [0.75, 1.0, 0.0]
    assert ev.down_periodic.tolist() == [True, False, False] and ev.down_nonperiodic.tolist() == [False, True, False]


def test_census_figures_are_written(tmp_path):
    rng = np.random.default_rng(0)
    s = np.array([1.0, 1.05, 1.1])
    sec = rng.normal(size=(3, 20, 10))
    paths = save_figure(cf.updown_figure(s, sec, sec + 1, title="up/down"), tmp_path / "updown")
    n = np.array([[[1, 2, 1]]])
    shares = np.array([[[[1, np.nan], [0.25, 0.75], [1, np.nan]]]])
    kinds = np.array([[[["period-2", ""], ["period-2", "torus"], ["torus", ""]]]], dtype=object)
    paths += save_figure(cf.multistability_figure(s, [0.05], [2.0], n, shares, kinds), tmp_path / "multi")
    fig = cf.attractors_figure(sec[:2], ["period-2", "torus"], [0.25, 0.75], ["ensemble", "up, ensemble"], title="t")
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "period-2, share 0.25, reached by ensemble", "torus, share 0.75, reached by up, ensemble"]
    paths += save_figure(fig, tmp_path / "att")
    assert sorted(p.name for p in paths) == sorted(f"{n}.{e}" for n in ("updown", "multi", "att") for e in ("png", "svg"))
    assert all(p.stat().st_size > 5000 for p in paths)
