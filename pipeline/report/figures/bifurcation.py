"""Bifurcation diagrams: section samples against s for one cell (Fig. 3) or one panel per p (Figs. 9-13)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from rotorkernel import journal_position
from rotorkernel.params import STATE_VARS
from rotorkernel.status import CONTINUED, DIVERGED, NOT_RUN, RESTARTED, STATUS_NAMES

from ..orbit_data import CellOrbits
from .orbit_overlay import draw_orbits, orbit_legend
from .style import (BIFURCATION_FIGSIZE, BIFURCATION_MARKER_PT, BIFURCATION_VARS, S_LABEL, STATE_INDEX,
                    axis_label, new_figure, panel_title, param_title, style)


def _var_values(section: np.ndarray, var: str) -> np.ndarray:
    """Values of ``var`` in a (..., 10) array of states."""
    if var in STATE_INDEX:
        v = section[..., STATE_INDEX[var]]
        if var == "phi":
            v = np.mod(v, 2.0 * np.pi)
        return v
    if var in ("x1", "y1"):
        return journal_position(section)[..., 0 if var == "x1" else 1]
    raise ValueError(f"unknown variable {var!r}; expected one of {BIFURCATION_VARS}")


def _section_label(var: str) -> str:
    r"""The variable on the section with its unit, e.g. ``$x_2(nT)\ [\delta]$``."""
    if var == "phi":
        return r"$\varphi(nT)\ \mathrm{mod}\ 2\pi\ [\mathrm{rad}]$"
    return axis_label(var, at_section=True)


def _check_bifurcation_inputs(s, section, status):
    s = np.asarray(s, dtype=np.float64)
    if s.ndim != 1:
        raise ValueError(f"s must be one-dimensional, got shape {s.shape}")
    sec = np.asarray(section, dtype=np.float64)
    if sec.ndim != 3 or sec.shape[0] != s.shape[0] or sec.shape[2] != len(STATE_VARS):
        raise ValueError(
            f"section must have shape (n_s={s.shape[0]}, R, {len(STATE_VARS)}), got {sec.shape}"
        )
    st = np.asarray(status)
    if st.shape != s.shape:
        raise ValueError(f"status must have shape {s.shape}, got {st.shape}")
    return s, sec, st.astype(np.int64)


def _dotted(ax, xs, colour: str, code) -> None:
    """Dotted vertical lines at ``xs`` labelled with the status ``code``'s name."""
    if xs.size:
        ax.vlines(xs, 0.0, 1.0, transform=ax.get_xaxis_transform(), colors=colour, linestyles="dotted",
                  linewidth=0.7, label=STATUS_NAMES[code])


def _mark_points(ax, s, status) -> None:
    """Mark restarted and continued (dotted lines), diverged (red crosses) and not-run (grey ticks) points."""
    restarted = s[status == RESTARTED]
    continued = s[status == CONTINUED]
    _dotted(ax, restarted, "tab:blue", RESTARTED)
    _dotted(ax, continued, "tab:green", CONTINUED)
    diverged = s[status == DIVERGED]
    if diverged.size:
        ax.plot(
            diverged,
            np.full(diverged.shape, 0.03),
            transform=ax.get_xaxis_transform(),
            linestyle="none",
            marker="x",
            markersize=5,
            markeredgewidth=1.2,
            color="tab:red",
            clip_on=False,
            label=STATUS_NAMES[DIVERGED],
        )
    missing = s[status == NOT_RUN]
    if missing.size:
        ax.plot(
            missing,
            np.full(missing.shape, 0.03),
            transform=ax.get_xaxis_transform(),
            linestyle="none",
            marker="|",
            markersize=5,
            color="0.6",
            clip_on=False,
            label=STATUS_NAMES[NOT_RUN],
        )
    if restarted.size or continued.size or diverged.size or missing.size:
        # Above the panel, outside the data (titles of grid panels sit on the left).
        ax.legend(
            loc="lower right",
            bbox_to_anchor=(1.0, 1.0),
            ncols=3,
            frameon=False,
            handlelength=1.2,
            borderaxespad=0.2,
            columnspacing=1.0,
        )


def _draw_bifurcation(ax, s, sec, status, var, orbits: CellOrbits | None = None) -> set[tuple]:
    """Draw one panel; with ``orbits`` the stored branches over the samples. Returns the overlay's legend keys."""
    values = _var_values(sec, var)  # (n_s, R)
    xs = np.broadcast_to(s[:, None], values.shape).ravel()
    ys = values.ravel()
    ok = np.isfinite(ys)
    ax.plot(
        xs[ok],
        ys[ok],
        linestyle="none",
        marker="o",
        markersize=BIFURCATION_MARKER_PT,
        markeredgewidth=0.0,
        color="k",
        rasterized=True,
    )
    _mark_points(ax, s, status)
    drawn = set() if orbits is None else draw_orbits(ax, orbits, lambda states: _var_values(states, var))
    if s.size:
        lo, hi = float(np.min(s)), float(np.max(s))
        pad = 0.01 * (hi - lo) if hi > lo else 0.05
        ax.set_xlim(lo - pad, hi + pad)
    if not ok.any():
        ax.text(
            0.5, 0.5, "no finite samples", transform=ax.transAxes, ha="center", va="center",
            color="0.4",
        )
    ax.set_xlabel(S_LABEL)
    ax.set_ylabel(_section_label(var))
    return drawn


def _grid_shape(n: int) -> tuple[int, int]:
    if n <= 1:
        return 1, 1
    ncols = 2 if n <= 4 else 3
    return math.ceil(n / ncols), ncols


def bifurcation_figure(
    s,
    section,
    status,
    vars: Sequence[str] = ("x0", "y0", "x2", "y2"),
    title: str = "",
    orbits: CellOrbits | None = None,
) -> Figure:
    """Bifurcation diagrams (Fig. 3): every section sample of each variable against ``s``.

    ``s`` (n_s,), ``section`` (n_s, R, 10) raw stroboscopic samples, ``status`` (n_s,) sweep
    status codes. One panel per name in ``vars`` (state names, or ``x1``/``y1`` for the journal).
    Diverged points are marked by red crosses on the bottom axis, restarted points by dotted
    vertical lines, points not run by grey ticks; whatever finite samples a point has
    are drawn, as dots of :data:`BIFURCATION_MARKER_PT` points. Panels are lettered (a), (b), ...
    With ``orbits`` (the cell's stored branches) every branch is drawn over the samples
    (:mod:`pipeline.report.figures.orbit_overlay`); without, the figure is the samples alone.
    """
    vars = tuple(vars)
    if not vars:
        raise ValueError("vars is empty")
    for v in vars:
        if v not in BIFURCATION_VARS:
            raise ValueError(f"unknown variable {v!r}; expected one of {BIFURCATION_VARS}")
    s, sec, st = _check_bifurcation_inputs(s, section, status)
    with style():
        fig = new_figure(BIFURCATION_FIGSIZE)
        nrows, ncols = _grid_shape(len(vars))
        drawn: set[tuple] = set()
        for i, var in enumerate(vars):
            ax = fig.add_subplot(nrows, ncols, i + 1)
            drawn |= _draw_bifurcation(ax, s, sec, st, var, orbits)
            if len(vars) > 1:
                panel_title(ax, i)
        orbit_legend(fig, drawn)
        if title:
            fig.suptitle(title)
    return fig


def bifurcation_grid_figure(
    s,
    sections_by_p: Sequence[np.ndarray],
    statuses_by_p: Sequence[np.ndarray],
    p_values: Sequence[float],
    var: str = "y2",
    title: str = "",
    orbits_by_p: Sequence[CellOrbits | None] | None = None,
) -> Figure:
    """Bifurcation diagrams of ``var`` against ``s``, one panel per damping exponent (Figs. 9-13).

    ``s`` (n_s,) is shared; ``sections_by_p[i]`` (n_s, R, 10) and ``statuses_by_p[i]`` (n_s,)
    belong to ``p_values[i]``. Four values give the paper's 2x2 layout. ``orbits_by_p[i]``, where
    given and not None, is drawn over panel i as in :func:`bifurcation_figure`.
    """
    if var not in BIFURCATION_VARS:
        raise ValueError(f"unknown variable {var!r}; expected one of {BIFURCATION_VARS}")
    p_values = [float(p) for p in p_values]
    if not p_values:
        raise ValueError("p_values is empty")
    if len(sections_by_p) != len(p_values) or len(statuses_by_p) != len(p_values):
        raise ValueError(
            f"got {len(sections_by_p)} sections and {len(statuses_by_p)} statuses "
            f"for {len(p_values)} p values"
        )
    checked = [_check_bifurcation_inputs(s, sec, st) for sec, st in zip(sections_by_p, statuses_by_p)]
    orbits_by_p = [None] * len(p_values) if orbits_by_p is None else list(orbits_by_p)
    if len(orbits_by_p) != len(p_values):
        raise ValueError(f"got {len(orbits_by_p)} cells' orbits for {len(p_values)} p values")
    with style():
        fig = new_figure(BIFURCATION_FIGSIZE)
        nrows, ncols = _grid_shape(len(p_values))
        first, drawn = None, set()
        for i, (p, (s_i, sec, st), orbits) in enumerate(zip(p_values, checked, orbits_by_p)):
            ax = fig.add_subplot(nrows, ncols, i + 1, sharex=first)
            first = first or ax
            drawn |= _draw_bifurcation(ax, s_i, sec, st, var, orbits)
            panel_title(ax, i, param_title(p=p))
        orbit_legend(fig, drawn)
        if title:
            fig.suptitle(title)
    return fig
