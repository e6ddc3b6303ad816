"""Figures of the attractor census: up/down bifurcation overlay, multistability map, attractors of a point.

Builders take plain numpy arrays and return a :class:`matplotlib.figure.Figure` on the Agg
canvas (pyplot is never used); :func:`pipeline.report.figures.style.save_figure` writes them.
"""

from __future__ import annotations

import functools

import numpy as np
from matplotlib.figure import Figure

from rotorkernel.classify import Label
from rotorkernel.params import STATE_VARS

from .style import (BIFURCATION_FIGSIZE, BIFURCATION_MARKER_PT, DOUBLE_COLUMN_IN, S_LABEL, axis_label, new_figure,
                    panel_title, param_title, style)

#: Height (inches) of one row of cells in the multistability map, and what title and axis take.
MAP_ROW_IN, MAP_EXTRA_IN = 1.35, 0.8
#: Size of the figure of a point's attractors: two panels side by side on the full page width.
ATTRACTORS_FIGSIZE = (DOUBLE_COLUMN_IN, 3.5)

#: Colours of the two sweep directions.
UP_COLOUR, DOWN_COLOUR = "k", "tab:orange"
#: Periodic attractors are drawn in blues, others in reds (by slot), in the multistability map.
PERIODIC_COLOURS = ("tab:blue", "tab:cyan", "navy", "tab:purple")
OTHER_COLOURS = ("tab:red", "tab:orange", "tab:brown", "tab:pink")
_IDX = {name: i for i, name in enumerate(STATE_VARS)}


def _figure(size: tuple[float, float]) -> Figure:
    return new_figure(size)


def _styled(build):
    """Draw ``build`` under the project's figure style."""
    @functools.wraps(build)
    def styled(*args, **kwargs) -> Figure:
        with style():
            return build(*args, **kwargs)
    return styled


def _scatter(ax, s: np.ndarray, values: np.ndarray, colour: str, label: str, offset: float) -> None:
    xs = np.broadcast_to(s[:, None] + offset, values.shape).ravel()
    ys = values.ravel()
    ok = np.isfinite(ys)
    ax.plot(xs[ok], ys[ok], linestyle="none", marker="o", markersize=BIFURCATION_MARKER_PT, markeredgewidth=0.0,
            color=colour, rasterized=True, label=label)


@_styled
def updown_figure(s, up_section, down_section, vars=("x0", "y0", "x2", "y2"), title: str = "") -> Figure:
    """Bifurcation diagrams of the upward (black) and downward (orange) sweeps of one cell.

    ``s`` (n_s,), sections (n_s, R, 10) indexed by grid point. The downward samples are shifted
    right by a fifth of the grid step so that coinciding attractors stay visible.
    """
    s = np.asarray(s, dtype=np.float64)
    shift = 0.2 * float(np.min(np.diff(s))) if s.size > 1 else 0.0
    fig = _figure(BIFURCATION_FIGSIZE)
    for i, var in enumerate(vars):
        ax = fig.add_subplot(2, 2, i + 1)
        _scatter(ax, s, np.asarray(up_section)[..., _IDX[var]], UP_COLOUR, "run-up", 0.0)
        _scatter(ax, s, np.asarray(down_section)[..., _IDX[var]], DOWN_COLOUR, "coast-down", shift)
        ax.set_xlabel(S_LABEL)
        ax.set_ylabel(axis_label(var, at_section=True))
        panel_title(ax, i)
        if i == 0:
            ax.legend(loc="upper left", markerscale=4, frameon=False)
    if title:
        fig.suptitle(title)
    return fig


def _colour(label: int, slot: int) -> str:
    pool = PERIODIC_COLOURS if label == Label.PERIODIC else OTHER_COLOURS
    return pool[slot % len(pool)]


@_styled
def multistability_figure(s, zeta0, p, n_attractors, shares, labels, title: str = "") -> Figure:
    """Per cell (rows zeta0, columns p): shares of each attractor (stacked bars) and their number.

    ``n_attractors`` (nz, np, ns); ``shares`` and ``labels`` (nz, np, ns, slots).
    Periodic attractors in blues, the others in reds; the black line is the number of attractors.
    """
    s = np.asarray(s, dtype=np.float64)
    nz, npp = len(zeta0), len(p)
    width = float(np.min(np.diff(s))) if s.size > 1 else 0.05
    fig = _figure((DOUBLE_COLUMN_IN, MAP_ROW_IN * nz + MAP_EXTRA_IN))
    for i in range(nz):
        for j in range(npp):
            ax = fig.add_subplot(nz, npp, i * npp + j + 1)
            bottom = np.zeros(s.size)
            for k in range(shares.shape[-1]):
                h = np.nan_to_num(shares[i, j, :, k])
                if not h.any():
                    continue
                colours = [_colour(int(lab), k) for lab in labels[i, j, :, k]]
                ax.bar(s, h, width=width, bottom=bottom, color=colours, linewidth=0)
                bottom += h
            twin = ax.twinx()
            n = np.where(n_attractors[i, j] >= 0, n_attractors[i, j], np.nan)
            twin.step(s, n, where="mid", color="k", linewidth=0.8)
            twin.set_ylim(0, max(4, np.nanmax(n, initial=1) + 1))
            ax.set_ylim(0, 1)
            panel_title(ax, i * npp + j, param_title(zeta0=zeta0[i], p=p[j]))
            ax.tick_params(labelleft=j == 0)  # tick labels on the outer edges only: panels sit close
            twin.tick_params(labelright=j == npp - 1)
            if j == 0:
                ax.set_ylabel("share")
            if j == npp - 1:
                twin.set_ylabel("attractors")
            if i == nz - 1:
                ax.set_xlabel(r"$s$")
    fig.suptitle(title or "share of the random starts per attractor (bars) and number of attractors (line)")
    return fig


@_styled
def attractors_figure(sections, codes, names, shares, reached, title: str = "") -> Figure:
    """Every attractor of one point: its section points in the (x0, y0) and (x2, y2) planes.

    ``sections`` (A, R, 10); ``codes`` label codes (colours), ``names`` label texts such as
    ``"period-2"``, ``shares`` (A,), ``reached`` texts such as ``"up, ensemble"``.
    """
    fig = _figure(ATTRACTORS_FIGSIZE)
    planes = (("x0", "y0"), ("x2", "y2"))
    axes = [fig.add_subplot(1, 2, k + 1) for k in range(2)]
    for a in range(len(codes)):
        text = f"{names[a]}, share {shares[a]:.2f} ({reached[a]})"
        colour = _colour(int(codes[a]), a)
        for ax, (xv, yv) in zip(axes, planes):
            ax.plot(sections[a][:, _IDX[xv]], sections[a][:, _IDX[yv]], linestyle="none", marker="o",
                    markersize=2.5, color=colour, label=text)
    for k, (ax, (xv, yv)) in enumerate(zip(axes, planes)):
        ax.set_xlabel(axis_label(xv, at_section=True))
        ax.set_ylabel(axis_label(yv, at_section=True))
        panel_title(ax, k, "bearing housing" if xv == "x0" else "disk")
    axes[0].legend(loc="best", frameon=False)
    if title:
        fig.suptitle(title)
    return fig
