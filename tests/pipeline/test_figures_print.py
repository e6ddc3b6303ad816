"""Figures to a journal's standard: page widths, 8-9 pt text, 300 dpi, printable dots, panel letters,
units on the axes, and a Poincaré point set below the integration noise drawn as one point."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from matplotlib.text import Text

from pipeline.report.figures import (PNG_DPI, bifurcation_figure, bifurcation_grid_figure, detail_figure, force_figure,
                              save_figure)
from pipeline.report.figures import census as cf
from pipeline.report.figures.detail import POINCARE_NOISE
from pipeline.report.figures.style import BIFURCATION_MARKER_PT, DOUBLE_COLUMN_IN, SINGLE_COLUMN_IN, panel_letter
from rotorkernel.params import STATE_VARS
from rotorkernel.refine import TOLERANCE

I = {name: i for i, name in enumerate(STATE_VARS)}
SPR = 48
#: Smallest printed dot accepted, in pixels of the PNG (a dot must not be sub-pixel).
MIN_DOT_PX = 3.0


def period1_traj(n_rev: int = 8, jitter: float = 1e-12) -> np.ndarray:
    """A period-1 orbit on a circle of radius 0.6; section rows moved by +-``jitter`` alternately."""
    tau = 2 * np.pi * np.arange(n_rev * SPR + 1) / SPR
    u = np.zeros((tau.size, 10))
    u[:, I["x2"]], u[:, I["vx2"]] = 0.1 + 0.6 * np.cos(tau), -0.6 * np.sin(tau)
    u[:, I["y2"]], u[:, I["vy2"]] = -1.17 + 0.6 * np.sin(tau), 0.6 * np.cos(tau)
    u[:, I["eps"]] = 0.3
    rows = np.arange(0, tau.size, SPR)
    u[rows, I["x2"]] += jitter * (-1.0) ** np.arange(rows.size)
    return u


def sweep(n_s: int = 12, revs: int = 5):
    rng = np.random.default_rng(3)
    s = np.round(np.linspace(0.5, 6.0, n_s), 2)
    return s, rng.normal(size=(n_s, revs, 10)), np.zeros(n_s, dtype=np.int8)


def all_figures():
    s, sec, st = sweep()
    rng = np.random.default_rng(4)
    n = rng.integers(1, 3, (2, 2, s.size))
    shares = rng.random((2, 2, s.size, 2)) / 2
    kinds = np.array(["period-2", "torus"], dtype=object)[rng.integers(0, 2, (2, 2, s.size, 2))]
    return {
        "bifurcation": bifurcation_figure(s, sec, st),
        "grid": bifurcation_grid_figure(s, [sec, sec], [st, st], [1.0, 3.0]),
        "detail": detail_figure(period1_traj(), SPR),
        "forces": force_figure(period1_traj()),
        "updown": cf.updown_figure(s, sec, sec),
        "map": cf.multistability_figure(s, [0.01, 0.05], [1.0, 3.0], n, shares, kinds),
        "attractors": cf.attractors_figure(rng.normal(size=(2, 4, 10)), ["period-1", "chaotic"], [0.5, 0.5],
                                           ["up", "ensemble"]),
    }


def _main_axes(fig):
    """Axes that are panels (not the count panels of the multistability map, each under its share panel)."""
    return [ax for ax in fig.axes if ax.get_label() != cf.COUNT_AXES]


@pytest.mark.parametrize("name", list(all_figures()))
def test_page_width_text_size_and_panel_letters(name):
    fig = all_figures()[name]
    width = fig.get_size_inches()[0]
    assert min(abs(width - SINGLE_COLUMN_IN), abs(width - DOUBLE_COLUMN_IN)) < 1e-9, width
    fig.canvas.draw()
    sizes = {t.get_fontsize() for t in fig.findobj(Text) if t.get_text().strip() and t.get_visible()}
    assert sizes and min(sizes) >= 8 and max(sizes) <= 9, sizes
    panels = _main_axes(fig)
    if len(panels) > 1:
        titles = [ax.get_title(loc="left") or ax.get_title() for ax in panels]
        assert [t.split(" ")[0] for t in titles] == [panel_letter(i) for i in range(len(panels))], titles


def test_panel_letters_go_on_past_z():
    assert [panel_letter(i) for i in (0, 1, 25, 26, 27)] == ["(a)", "(b)", "(z)", "(aa)", "(ab)"]


def test_png_is_300_dpi_and_bifurcation_dots_are_printable(tmp_path):
    s, sec, st = sweep()
    fig = bifurcation_figure(s, sec, st)
    png, _ = save_figure(fig, tmp_path / "bif")
    data = png.read_bytes()
    at = data.index(b"pHYs")
    ppm_x, ppm_y, unit = struct.unpack(">IIB", data[at + 4:at + 13])
    assert unit == 1 and ppm_x == ppm_y == round(300 / 0.0254)  # pixels per metre
    assert PNG_DPI == 300
    dots = fig.axes[0].lines[0]
    assert dots.get_markersize() == BIFURCATION_MARKER_PT
    assert BIFURCATION_MARKER_PT / 72 * PNG_DPI >= MIN_DOT_PX


def test_axes_state_units_and_what_the_prime_means():
    detail = detail_figure(period1_traj(), SPR)
    a, b, c, d = detail.axes[:4]
    for label in (a.get_xlabel(), a.get_ylabel(), b.get_xlabel(), d.get_xlabel(), d.get_ylabel()):
        assert r"[\delta]" in label, label
    assert r"x_2'=\mathrm{d}x_2/\mathrm{d}\tau" in b.get_ylabel() and r"\delta/\mathrm{rad}" in b.get_ylabel()
    assert r"y_2'=\mathrm{d}y_2/\mathrm{d}\tau" in c.get_ylabel()
    forces = force_figure(period1_traj())
    assert r"[k_2\delta]" in forces.axes[0].get_xlabel()
    assert all(r"[\delta]" in ax.get_xlabel() for ax in forces.axes[1:])
    s, sec, st = sweep()
    assert all(r"(nT)\ [\delta]" in ax.get_ylabel() for ax in bifurcation_figure(s, sec, st).axes)


def test_poincare_points_within_the_noise_are_one_point_on_the_orbit_scale():
    assert POINCARE_NOISE == TOLERANCE  # the refinement's error tolerance, not a figure-made number
    traj = period1_traj(jitter=1e-12)
    fig = detail_figure(traj, SPR)
    d = fig.axes[3]
    fig.canvas.draw()
    pts = d.lines[0].get_xydata()
    section = traj[::SPR][:, [I["x2"], I["y2"]]]
    assert pts.shape == (1, 2)
    np.testing.assert_allclose(pts[0], section.mean(axis=0), rtol=0, atol=1e-15)
    assert d.xaxis.get_offset_text().get_text() == "" and d.yaxis.get_offset_text().get_text() == ""
    (x0, x1), (y0, y1) = d.get_xlim(), d.get_ylim()
    orbit = traj[:, [I["x2"], I["y2"]]]
    assert x0 <= orbit[:, 0].min() and x1 >= orbit[:, 0].max()  # the rotor orbit's frame, not 1e-12
    assert y0 <= orbit[:, 1].min() and y1 >= orbit[:, 1].max()
    assert any("below the noise" in t.get_text() for t in d.texts)


def test_poincare_points_spread_beyond_the_noise_are_all_drawn():
    traj = period1_traj(jitter=10 * POINCARE_NOISE)
    d = detail_figure(traj, SPR).axes[3]
    np.testing.assert_array_equal(d.lines[0].get_xydata(), traj[::SPR][:, [I["x2"], I["y2"]]])
    assert not d.texts
    # a study's own tolerance decides: the same points are one point under a coarser one
    assert detail_figure(traj, SPR, noise=100 * POINCARE_NOISE).axes[3].lines[0].get_xydata().shape == (1, 2)
    with pytest.raises(ValueError, match="noise"):
        detail_figure(traj, SPR, noise=-1.0)
