"""The stored branches of periodic orbits drawn over a bifurcation diagram (Fig. 3, Figs. 9-13).

Each branch's points on the section (one curve per revolution of its period) against s: stable
stretches solid, unstable dashed, the change drawn at the located bifurcation between two
points (else at their midpoint); each bifurcation marked with its type's symbol on every curve
of its branch. One legend per figure names the line styles and the bifurcation types drawn.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from matplotlib.lines import Line2D

from ..orbit_data import CellOrbits, StoredBranch

#: Symbol and legend text of each bifurcation type (pipeline.store.orbits.BIFURCATION_TYPES).
BIFURCATION_MARKERS = {"period-doubling": ("D", "period doubling"), "neimark-sacker": ("o", "Neimark–Sacker"),
                       "fold": ("^", "fold")}
#: Colour of a branch by its period; line styles of its stable and unstable stretches.
BRANCH_COLOURS = {1: "tab:blue", 2: "tab:orange"}
STABLE_STYLE, UNSTABLE_STYLE = "-", "--"
#: Line width (points) of a branch, and the size (points) and colour of a bifurcation symbol.
BRANCH_LINE_PT = 0.8
MARKER_PT = 4.0
MARKER_COLOUR = "tab:red"
#: Label prefix of the branch lines (a leading "_" keeps matplotlib's automatic legends out).
LINE_LABEL = "_orbit period-{period} {kind}"


def _bracket(s: np.ndarray, at: float) -> int | None:
    """The index j of the tightest pair (j, j + 1) of consecutive points whose s brackets ``at``."""
    lo, hi = np.minimum(s[:-1], s[1:]), np.maximum(s[:-1], s[1:])
    hits = np.flatnonzero((lo <= at) & (at <= hi))
    return None if hits.size == 0 else int(hits[np.argmin((hi - lo)[hits])])


def _value_at(s: np.ndarray, y: np.ndarray, at: float) -> float:
    """``y`` interpolated linearly at ``s = at`` on the tightest bracketing pair; without one (a fold,
    located by interpolation just beyond the branch's turning point) the nearest point's value."""
    j = _bracket(s, at)
    if j is None:
        return float(y[int(np.argmin(np.abs(s - at)))])
    ds = s[j + 1] - s[j]
    w = 0.0 if ds == 0 else (at - s[j]) / ds
    return float(y[j] + w * (y[j + 1] - y[j]))


def _junction(br: StoredBranch, y: np.ndarray, j: int, bif_s: list[float]) -> tuple[float, float]:
    """Where stability changes between points j and j + 1: at a bifurcation between them, else midway."""
    lo, hi = sorted((br.s[j], br.s[j + 1]))
    at = next((b for b in bif_s if lo <= b <= hi), 0.5 * (br.s[j] + br.s[j + 1]))
    ds = br.s[j + 1] - br.s[j]
    w = 0.5 if ds == 0 else (at - br.s[j]) / ds
    return float(at), float(y[j] + w * (y[j + 1] - y[j]))


def _stretches(br: StoredBranch, y: np.ndarray, bif_s: list[float]):
    """(stable, xs, ys) of each stretch of constant stability, joined at their junctions."""
    out, start, head = [], 0, []
    n = br.s.size
    for j in range(n):
        if j == n - 1 or br.stable[j + 1] != br.stable[j]:
            xs, ys = list(br.s[start:j + 1]), list(y[start:j + 1])
            tail = [_junction(br, y, j, bif_s)] if j < n - 1 else []
            pts = head + list(zip(xs, ys)) + tail
            out.append((bool(br.stable[j]), [p[0] for p in pts], [p[1] for p in pts]))
            head, start = tail, j + 1
    return out


def draw_orbits(ax, orbits: CellOrbits, values: Callable[[np.ndarray], np.ndarray]) -> set[tuple]:
    """Draw every branch of ``orbits`` on ``ax``; ``values`` maps (n, 10) states to the plotted variable.

    Returns the legend keys drawn: ("line", period, stable) and ("bifurcation", type).
    """
    drawn: set[tuple] = set()
    for br in orbits.branches:
        colour = BRANCH_COLOURS.get(br.period, "tab:purple")
        bifs = orbits.on_branch(br.slot)
        bif_s = [b.s for b in bifs]
        for r in range(br.period):
            y = np.asarray(values(br.section[:, r]), dtype=np.float64)
            for stable, xs, ys in _stretches(br, y, bif_s):
                ax.plot(xs, ys, linestyle=STABLE_STYLE if stable else UNSTABLE_STYLE, color=colour,
                        linewidth=BRANCH_LINE_PT, zorder=2.5,
                        label=LINE_LABEL.format(period=br.period, kind="stable" if stable else "unstable"))
                drawn.add(("line", br.period, stable))
            for b in bifs:
                marker, _ = BIFURCATION_MARKERS[b.type]
                ax.plot([b.s], [_value_at(br.s, y, b.s)], linestyle="none", marker=marker, markersize=MARKER_PT,
                        markerfacecolor="none", markeredgecolor=MARKER_COLOUR, markeredgewidth=0.8, zorder=3,
                        label=f"_bifurcation {b.type}")
                drawn.add(("bifurcation", b.type))
    return drawn


def orbit_legend(fig, drawn: set[tuple]) -> None:
    """One legend below the panels naming the branch styles and bifurcation types of ``drawn``."""
    handles = []
    for period in sorted({k[1] for k in drawn if k[0] == "line"}):
        for stable in (True, False):
            if ("line", period, stable) in drawn:
                handles.append(Line2D([], [], color=BRANCH_COLOURS.get(period, "tab:purple"),
                                      linestyle=STABLE_STYLE if stable else UNSTABLE_STYLE, linewidth=BRANCH_LINE_PT,
                                      label=f"period-{period} orbit, {'stable' if stable else 'unstable'}"))
    for kind, (marker, text) in BIFURCATION_MARKERS.items():
        if ("bifurcation", kind) in drawn:
            handles.append(Line2D([], [], linestyle="none", marker=marker, markersize=MARKER_PT,
                                  markerfacecolor="none", markeredgecolor=MARKER_COLOUR, label=text))
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 4), frameon=False)
