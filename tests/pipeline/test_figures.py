"""Tests of pipeline.report.figures on real matplotlib output (Agg)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib import image as mpimg

from pipeline.report import figures
from pipeline.report.figures import (
    bifurcation_figure,
    bifurcation_grid_figure,
    detail_figure,
    force_figure,
    param_title,
    save_figure,
)
from rotorkernel import CONTINUED, DIVERGED, NOT_RUN, RESTARTED, bearing_force, journal_position
from rotorkernel.params import STATE_VARS

I = {name: i for i, name in enumerate(STATE_VARS)}
SPR = 48  # steps per revolution in the synthetic data (light tests)


def synthetic_traj(n_rev=6, spr=SPR, seed=0):
    """A smooth 2T-periodic trajectory starting on the section, shape (n_rev*spr+1, 10)."""
    rng = np.random.default_rng(seed)
    tau = 2 * np.pi * np.arange(n_rev * spr + 1) / spr
    u = np.zeros((tau.size, 10))
    a, b = 0.8, 0.3
    u[:, I["x2"]] = a * np.cos(tau) + b * np.cos(tau / 2)
    u[:, I["vx2"]] = -a * np.sin(tau) - 0.5 * b * np.sin(tau / 2)
    u[:, I["y2"]] = -1.0 + a * np.sin(tau)
    u[:, I["vy2"]] = a * np.cos(tau)
    u[:, I["x0"]] = 0.01 * np.cos(tau)
    u[:, I["y0"]] = -0.42 + 0.01 * np.sin(tau)
    u[:, I["eps"]] = 0.5 + 0.1 * rng.random() * np.cos(tau)
    u[:, I["phi"]] = 0.3 + tau / 2  # unbounded, grows by pi per revolution
    return u


def synthetic_sweep(n_s=30, n_r=8, seed=1):
    rng = np.random.default_rng(seed)
    s = np.round(np.linspace(0.05, 1.5, n_s), 10)
    sec = rng.normal(size=(n_s, n_r, 10)) * 0.1
    sec[:, :, I["eps"]] = 0.5
    status = np.zeros(n_s, dtype=np.int64)
    return s, sec, status


# ------------------------------------------------------------------------ helpers


def test_param_title_compact_mathtext():
    assert param_title(zeta0=0.05, p=3.0, s=2.35) == r"$\zeta_0=0.05,\ p=3,\ s=2.35$"
    assert param_title(p=0.5) == "$p=0.5$"
    assert param_title(s=0.1 + 0.2) == "$s=0.3$"
    assert param_title(zeta0=1.5e-5) == r"$\zeta_0=1.5\times10^{-5}$"
    assert param_title() == ""


# ---------------------------------------------------------------------- save


def test_save_figure_deterministic_and_decodable(tmp_path):
    s, sec, status = synthetic_sweep()
    status[3] = RESTARTED
    outs = []
    for k in range(2):
        fig = bifurcation_figure(s, sec, status, ("x0", "y0", "x2", "y2"), param_title(0.05, 3))
        outs.append(save_figure(fig, tmp_path / f"run{k}" / "fig03_s2.35"))
    (png_a, svg_a), (png_b, svg_b) = outs
    # suffixes are appended, not substituted for ".35"
    assert png_a.name == "fig03_s2.35.png" and svg_a.name == "fig03_s2.35.svg"
    assert png_a.stat().st_size > 1000 and svg_a.stat().st_size > 1000
    assert png_a.read_bytes() == png_b.read_bytes()
    assert svg_a.read_bytes() == svg_b.read_bytes()
    svg_text = svg_a.read_text()
    assert "<dc:date>" not in svg_text
    assert b"Software" not in png_a.read_bytes()[:4096]
    img = mpimg.imread(png_a)
    w_in, h_in = figures.BIFURCATION_FIGSIZE
    assert img.shape[:2] == (round(h_in * figures.PNG_DPI), round(w_in * figures.PNG_DPI))
    # no stray temporary files left behind
    assert sorted(p.name for p in png_a.parent.iterdir()) == [png_a.name, svg_a.name]


# ---------------------------------------------------------------- bifurcation


def test_bifurcation_figure_panels_labels_and_data():
    s, sec, status = synthetic_sweep()
    vars_ = ("x0", "y0", "x2", "y2")
    fig = bifurcation_figure(s, sec, status, vars_, "t")
    assert len(fig.axes) == 4
    for ax, v in zip(fig.axes, vars_):
        assert ax.get_ylabel() == "$" + {"x0": "x_0", "y0": "y_0", "x2": "x_2", "y2": "y_2"}[v] + r"(nT)\ [\delta]$"
        assert ax.get_xlabel() == r"$s=\omega/\omega_n$"
        dots = ax.lines[0].get_xydata()
        assert dots.shape == (sec.shape[0] * sec.shape[1], 2)
        # every sample of that variable against its own s
        np.testing.assert_array_equal(dots[:, 0], np.repeat(s, sec.shape[1]))
        np.testing.assert_array_equal(dots[:, 1], sec[:, :, I[v]].ravel())
        assert ax.lines[0].get_rasterized()
        assert ax.get_legend() is None  # nothing to flag
    fig2 = bifurcation_figure(s, sec, status, ("y2",), "t")
    assert len(fig2.axes) == 1


def test_bifurcation_figure_marks_diverged_and_restarted(tmp_path):
    s, sec, status = synthetic_sweep()
    status[10] = DIVERGED
    sec[10, 3:, :] = np.nan  # partial samples before the divergence
    status[12] = RESTARTED
    status[14] = CONTINUED
    status[-2:] = NOT_RUN
    sec[-2:] = np.nan
    fig = bifurcation_figure(s, sec, status, ("x2", "y2"), "t")
    assert len(fig.axes) == 2
    for ax in fig.axes:
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "diverged" in legend and "restarted" in legend and "not-run" in legend and "continued" in legend
        marks = {c.get_label(): c.get_segments() for c in ax.collections if c.get_label() in ("restarted", "continued")}
        assert marks["continued"][0][0][0] == s[14] and marks["restarted"][0][0][0] == s[12]
        div = [ln for ln in ax.lines if ln.get_label() == "diverged"][0]
        np.testing.assert_array_equal(div.get_xdata(), [s[10]])
        # finite samples of the diverged point are still drawn
        dots = ax.lines[0].get_xydata()
        assert np.count_nonzero(dots[:, 0] == s[10]) == 3
        assert np.all(np.isfinite(dots))
    png, svg = save_figure(fig, tmp_path / "div")
    assert "diverged" in svg.read_text()  # legend text (SVG keeps each text as a comment beside its glyph paths)
    assert mpimg.imread(png).shape[0] > 0


def test_bifurcation_rejects_bad_shapes_and_names():
    s, sec, status = synthetic_sweep()
    with pytest.raises(ValueError):
        bifurcation_figure(s, sec[:-1], status, ("x2",), "")
    with pytest.raises(ValueError):
        bifurcation_figure(s, sec, status[:-1], ("x2",), "")
    with pytest.raises(ValueError, match="unknown variable"):
        bifurcation_figure(s, sec, status, ("z9",), "")


def test_bifurcation_grid_figure_one_panel_per_p():
    s, sec, status = synthetic_sweep(n_s=12, n_r=4)
    p_values = (0.5, 1, 2, 3)
    secs = [sec + k for k in range(4)]
    stats = [status.copy() for _ in range(4)]
    stats[2][5] = DIVERGED
    fig = bifurcation_grid_figure(s, secs, stats, p_values, "y2", param_title(zeta0=0.01))
    assert len(fig.axes) == 4
    for k, ax in enumerate(fig.axes):
        assert f"p={figures.fmt_number(p_values[k])}" in ax.get_title(loc="left")
        assert ax.get_ylabel() == r"$y_2(nT)\ [\delta]$"
        np.testing.assert_array_equal(ax.lines[0].get_ydata(), secs[k][:, :, I["y2"]].ravel())
    assert fig.axes[2].get_legend() is not None
    assert fig.axes[0].get_legend() is None
    with pytest.raises(ValueError):
        bifurcation_grid_figure(s, secs[:3], stats, p_values, "y2", "")


# --------------------------------------------------------------------- detail


def test_detail_figure_six_panels_and_poincare(tmp_path):
    n_rev = 6
    traj = synthetic_traj(n_rev)
    fig = detail_figure(traj, SPR, param_title(0.05, 3, 2.35))
    assert len(fig.axes) == 6
    a, b, c, d, e, f = fig.axes
    np.testing.assert_array_equal(a.lines[0].get_xydata(), traj[:, [I["x2"], I["y2"]]])
    np.testing.assert_array_equal(b.lines[0].get_xydata(), traj[:, [I["x2"], I["vx2"]]])
    np.testing.assert_array_equal(c.lines[0].get_xydata(), traj[:, [I["y2"], I["vy2"]]])
    pm = d.lines[0].get_xydata()
    assert pm.shape == (n_rev + 1, 2)
    np.testing.assert_array_equal(pm, traj[::SPR][:, [I["x2"], I["y2"]]])
    # x2 spectrum: lines at 1 (0.8) and 1/2 (0.3), drawn as vertical segments
    segs = e.collections[0].get_segments()
    heights = {round(float(sg[0, 0]), 9): float(sg[1, 1]) for sg in segs}
    assert max(heights) <= 5.0 + 1e-9
    assert heights[1.0] == pytest.approx(0.8, abs=1e-9)
    assert heights[0.5] == pytest.approx(0.3, abs=1e-9)
    assert e.get_xlim() == (0.0, 5.0)
    fig_small = detail_figure(traj, SPR, "", f_max=2.0)
    assert fig_small.axes[5].get_xlim() == (0.0, 2.0)
    png, svg = save_figure(fig, tmp_path / "detail")
    img = mpimg.imread(png)
    w_in, h_in = figures.DETAIL_FIGSIZE
    assert img.shape[:2] == (round(h_in * figures.PNG_DPI), round(w_in * figures.PNG_DPI))


def test_detail_figure_diverged_draws_finite_part():
    traj = synthetic_traj(6)
    cut = 3 * SPR + 10
    traj[cut:] = np.nan
    fig = detail_figure(traj, SPR, "t")
    assert len(fig.axes) == 6
    assert fig.axes[0].lines[0].get_xydata().shape == (cut, 2)
    for ax in fig.axes:
        assert "diverged" in [t.get_text() for t in ax.texts]
    # spectrum uses whole revolutions of the finite part: 3 revolutions -> bins of 1/3
    segs = fig.axes[4].collections[0].get_segments()
    assert segs[1][0, 0] == pytest.approx(1.0 / 3.0)
    assert "diverged after 3.21 revolutions" in fig.get_suptitle()
    fig.canvas.draw()  # renders without error
    # diverged right away: still six panels
    traj[1:] = np.nan
    assert len(detail_figure(traj, SPR, "").axes) == 6


def test_detail_figure_rejects_partial_revolution():
    with pytest.raises(ValueError, match="multiple"):
        detail_figure(synthetic_traj(2)[:-5], SPR, "")


# ---------------------------------------------------------------------- force


def test_force_figure_plots_expected_force(tmp_path):
    rng = np.random.default_rng(7)
    n = 200
    traj = np.zeros((n, 10))
    traj[:, I["x0"]] = rng.normal(scale=0.05, size=n)
    traj[:, I["y0"]] = -0.42 + rng.normal(scale=0.05, size=n)
    traj[:, I["eps"]] = rng.uniform(0.2, 0.8, size=n)
    traj[:, I["phi"]] = rng.uniform(-20, 20, size=n)  # unbounded angle
    traj[:, I["x2"]] = rng.normal(size=n)
    traj[:, I["y2"]] = rng.normal(size=n) - 1.7
    x1 = traj[:, I["x0"]] + traj[:, I["eps"]] * np.sin(traj[:, I["phi"]])
    y1 = traj[:, I["y0"]] - traj[:, I["eps"]] * np.cos(traj[:, I["phi"]])
    fig = force_figure(traj, param_title(0.05, 3, 4.4))
    assert len(fig.axes) == 3
    fa, ja, ra = fig.axes
    expected_f = np.column_stack([(x1 - traj[:, I["x2"]]) / 2, (y1 - traj[:, I["y2"]]) / 2])
    np.testing.assert_allclose(fa.lines[0].get_xydata(), expected_f, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ja.lines[0].get_xydata(), np.column_stack([x1, y1]), atol=1e-14)
    np.testing.assert_array_equal(ra.lines[0].get_xydata(), traj[:, [I["x2"], I["y2"]]])
    assert r"k_2\delta" in fa.get_xlabel() and r"k_2\delta" in fa.get_ylabel()
    png, _ = save_figure(fig, tmp_path / "force")
    assert mpimg.imread(png).shape[1] == round(figures.FORCE_FIGSIZE[0] * figures.PNG_DPI)


def test_force_at_rest_carries_half_the_weight():
    # Static equilibrium geometry (spec §6): x2 = x1, y2 = y1 - Pr  =>  f = (0, Pr/2).
    u = np.zeros((1, 10))
    u[0, I["y0"]] = -0.42
    u[0, I["eps"]] = 0.435707
    u[0, I["phi"]] = 0.9
    x1, y1 = journal_position(u)[0]
    u[0, I["x2"]] = x1
    u[0, I["y2"]] = y1 - 0.3
    np.testing.assert_allclose(bearing_force(u), [[0.0, 0.15]], atol=1e-15)


def test_force_figure_diverged():
    traj = synthetic_traj(2)
    traj[50:] = np.nan
    fig = force_figure(traj, "")
    assert fig.axes[0].lines[0].get_xydata().shape == (50, 2)
    assert all("diverged" in [t.get_text() for t in ax.texts] for ax in fig.axes)
