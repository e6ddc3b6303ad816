"""Figures of the attractor census: up/down bifurcation overlay, multistability map, attractors of a point.

Builders take plain numpy arrays and return a :class:`matplotlib.figure.Figure` on the Agg
canvas (pyplot is never used); :func:`pipeline.report.figures.style.save_figure` writes them.
Attractors are given by their kind (:mod:`pipeline.report.attractor_kinds`), drawn in the kind's
colour and marker, the same in every panel and every figure.
"""

from __future__ import annotations

import functools

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from rotorkernel.params import STATE_VARS

from ..attractor_kinds import (CLASSES, KIND_STYLE, NO_KIND, is_attractor, kind_class, kind_colour, kind_marker,
                              kind_rank)
from .style import (BIFURCATION_FIGSIZE, BIFURCATION_MARKER_PT, DOUBLE_COLUMN_IN, S_LABEL, axis_label, equal_aspect,
                    new_figure, panel_title, param_title, style)

#: Heights (inches) in the multistability map: a cell's share panel and its count panel (3:1, so
#: the shares read to a tenth and the count to one attractor at 8 pt ticks), and what the title
#: above and the axis label and the legend below take.
MAP_SHARE_IN, MAP_COUNT_IN, MAP_EXTRA_IN = 1.05, 0.45, 0.95
#: Size of the figure of a point's attractors without its legend: two panels on the full page
#: width; each legend row (two entries a row) adds :data:`LEGEND_ROW_IN`.
ATTRACTORS_FIGSIZE = (DOUBLE_COLUMN_IN, 3.3)
LEGEND_ROW_IN = 0.16
#: Marker sizes (points) in the section plane: a period-k orbit's k points, and the many points of
#: a torus, a chaotic set or a transient.
ORBIT_MARKER_PT, CLOUD_MARKER_PT = 5.0, 2.5
#: Colour of the line between two stacked attractors of one kind in the map.
SEPARATOR_COLOUR = "white"
#: Its width (points): 0.4 pt, under two pixels at 300 dpi, seen on every colour, never hiding a share.
SEPARATOR_PT = 0.4

#: Artist label of a count panel (it belongs to the lettered share panel above it).
COUNT_AXES = "count"

#: Colours of the two sweep directions.
UP_COLOUR, DOWN_COLOUR = "k", "tab:orange"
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


def _stack(kinds: np.ndarray, shares: np.ndarray) -> list[int]:
    """The slots of one point drawn in the stacked bar, bottom first: by kind (:data:`CLASSES` order,
    periods by k), then the larger share first, then the slot; slots without a share are not drawn."""
    drawn = [k for k in range(kinds.size) if kinds[k] != NO_KIND and np.isfinite(shares[k]) and shares[k] > 0]
    return sorted(drawn, key=lambda k: (kind_rank(kinds[k]), -float(shares[k]), k))


def _draw_shares(ax, s: np.ndarray, width: float, kinds: np.ndarray, shares: np.ndarray) -> set[str]:
    """Stacked bars of one cell (kinds and shares (ns, slots)); a white line parts two attractors of
    one colour. Returns the classes drawn."""
    orders = [_stack(kinds[i], shares[i]) for i in range(s.size)]
    bottom = np.zeros(s.size)
    drawn: set[str] = set()
    for level in range(max((len(o) for o in orders), default=0)):
        at = [i for i in range(s.size) if len(orders[i]) > level]
        slots = [orders[i][level] for i in at]
        h = np.array([shares[i, k] for i, k in zip(at, slots)])
        colours = [kind_colour(kinds[i, k]) for i, k in zip(at, slots)]
        ax.bar(s[at], h, width=width, bottom=bottom[at], color=colours, linewidth=0)
        if level:
            same = [j for j, (i, k) in enumerate(zip(at, slots))
                    if kind_class(kinds[i, k]) == kind_class(kinds[i, orders[i][level - 1]])]
            if same:
                x = s[at][same]
                ax.hlines(bottom[at][same], x - width / 2, x + width / 2, colors=SEPARATOR_COLOUR,
                          linewidth=SEPARATOR_PT)
        drawn.update(kind_class(kinds[i, k]) for i, k in zip(at, slots))
        bottom[at] += h
    return drawn


def attractor_counts(n_attractors: np.ndarray, kinds: np.ndarray) -> np.ndarray:
    """Attractors per point (period-k, torus, chaotic; not transients), NaN where the census has not run
    (``n_attractors`` < 0). ``kinds`` (..., slots) kind strings."""
    counted = np.vectorize(is_attractor, otypes=[bool])(kinds).sum(axis=-1).astype(np.float64)
    return np.where(np.asarray(n_attractors) >= 0, counted, np.nan)


def _map_axes(fig: Figure, nz: int, npp: int):
    """Share and count axes of every cell (rows of one grid, so every count panel has one height):
    all share x; shares share y, counts share y."""
    grid = fig.add_gridspec(2 * nz, npp, height_ratios=(MAP_SHARE_IN, MAP_COUNT_IN) * nz)
    share_axes, count_axes = np.empty((nz, npp), object), np.empty((nz, npp), object)
    for i in range(nz):
        for j in range(npp):
            first = share_axes[0, 0]
            share_axes[i, j] = fig.add_subplot(grid[2 * i, j], sharex=first, sharey=first)
            count_axes[i, j] = fig.add_subplot(grid[2 * i + 1, j], sharex=share_axes[0, 0], sharey=count_axes[0, 0],
                                               label=COUNT_AXES)
    return share_axes, count_axes


def _map_legend(fig: Figure, drawn: set[str]) -> None:
    classes = [c for c in CLASSES if c in drawn]
    handles = [Patch(facecolor=KIND_STYLE[c][0], edgecolor="none", label=c) for c in classes]
    fig.legend(handles=handles, loc="outside lower center", ncols=max(1, len(handles)), frameon=False,
               handlelength=1.2, columnspacing=1.2)


@_styled
def multistability_figure(s, zeta0, p, n_attractors, shares, kinds, title: str = "") -> Figure:
    """Per cell (rows zeta0, columns p): each attractor's share of the random starts (stacked bars,
    coloured by kind) above the number of attractors (line, one scale for every cell).

    ``n_attractors`` (nz, np, ns), negative where the census has not run; ``shares`` (nz, np, ns,
    slots); ``kinds`` (nz, np, ns, slots) kind strings (:mod:`pipeline.report.attractor_kinds`,
    ``""`` for an unused slot). The count is :func:`attractor_counts`; the legend lists the kinds drawn.
    """
    s = np.asarray(s, dtype=np.float64)
    kinds, shares = np.asarray(kinds, dtype=object), np.asarray(shares, dtype=np.float64)
    nz, npp = len(zeta0), len(p)
    width = float(np.min(np.diff(s))) if s.size > 1 else 0.05
    counts = attractor_counts(n_attractors, kinds)
    fig = _figure((DOUBLE_COLUMN_IN, (MAP_SHARE_IN + MAP_COUNT_IN) * nz + MAP_EXTRA_IN))
    share_axes, count_axes = _map_axes(fig, nz, npp)
    drawn: set[str] = set()
    for i in range(nz):
        for j in range(npp):
            ax, cax = share_axes[i, j], count_axes[i, j]
            drawn |= _draw_shares(ax, s, width, kinds[i, j], shares[i, j])
            cax.step(s, counts[i, j], where="mid", color="k", linewidth=0.8)
            panel_title(ax, i * npp + j, param_title(zeta0=zeta0[i], p=p[j]))
            ax.tick_params(labelbottom=False, labelleft=j == 0)  # tick labels on the outer edges only
            cax.tick_params(labelbottom=i == nz - 1, labelleft=j == 0)
            if j == 0:
                ax.set_ylabel("share")
                cax.set_ylabel("count")
            if i == nz - 1:
                cax.set_xlabel(S_LABEL)
    top = np.nanmax(counts, initial=1.0)
    share_axes[0, 0].set(xlim=(s[0] - width / 2, s[-1] + width / 2), ylim=(0, 1))
    count_axes[0, 0].set_ylim(0, top + 0.6)
    count_axes[0, 0].yaxis.set_major_locator(MaxNLocator(nbins=3, steps=[1, 2, 5, 10], integer=True, min_n_ticks=2))
    _map_legend(fig, drawn)
    fig.suptitle(title or "Share of the random starts per attractor (bars) and number of attractors (line)")
    return fig


def _legend_text(kind: str, share, interval, reached: str) -> str:
    text = f"{kind}, share " + ("-" if share is None or not np.isfinite(share) else f"{share:.2f}")
    if interval is not None:
        text += f" [{interval[0]:.2f}, {interval[1]:.2f}]"
    return f"{text}, reached by {reached}"


@_styled
def attractors_figure(sections, kinds, shares, reached, intervals=None, title: str = "") -> Figure:
    """Every attractor of one point: its section points in the (x0, y0) and (x2, y2) planes, in its
    kind's colour and marker; a second attractor of one kind is drawn open, a third filled, ...

    ``sections`` (A, R, 10); ``kinds`` (A,) kind strings; ``shares`` (A,) (NaN: none); ``reached``
    texts such as ``"up, ensemble"``; ``intervals`` (A, 2) the shares' intervals, or None. The legend
    below the panels gives kind, share (interval) and what reached each attractor, in this order.
    """
    n = len(kinds)
    rows = -(-n // 2)
    fig = _figure((ATTRACTORS_FIGSIZE[0], ATTRACTORS_FIGSIZE[1] + LEGEND_ROW_IN * rows))
    planes = (("x0", "y0"), ("x2", "y2"))
    axes = [fig.add_subplot(1, 2, k + 1) for k in range(2)]
    seen: dict[str, int] = {}
    for a in range(n):
        kind = kinds[a]
        copy = seen[kind_class(kind)] = seen.get(kind_class(kind), -1) + 1
        colour, marker = kind_colour(kind), kind_marker(kind)
        size = ORBIT_MARKER_PT if kind.startswith("period") else CLOUD_MARKER_PT
        text = _legend_text(kind, shares[a], None if intervals is None else intervals[a], reached[a])
        for ax, (xv, yv) in zip(axes, planes):
            ax.plot(sections[a][:, _IDX[xv]], sections[a][:, _IDX[yv]], linestyle="none", marker=marker,
                    markersize=size, color=colour, markerfacecolor="white" if copy % 2 else colour,
                    markeredgewidth=0.8, label=text)
    for k, (ax, (xv, yv)) in enumerate(zip(axes, planes)):
        ax.set_xlabel(axis_label(xv, at_section=True))
        ax.set_ylabel(axis_label(yv, at_section=True))
        equal_aspect(ax)
        panel_title(ax, k, "bearing housing" if xv == "x0" else "disk")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2, frameon=False, markerscale=1.0)
    if title:
        fig.suptitle(title)
    return fig
