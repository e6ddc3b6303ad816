"""The stability chart figure: one panel per p in (zeta0, s), stable regions shaded, bifurcation curves drawn.

Everything comes from :func:`pipeline.report.chart.chart_data` (the stored curves and the
orbits' stable stretches); the paper's zeta0 values (the study's grid) are marked.
"""

from __future__ import annotations

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from .style import DOUBLE_COLUMN_IN, S_LABEL, new_figure, panel_title, param_title

#: Figure size: one row of panels across a double column.
CHART_FIGSIZE = (DOUBLE_COLUMN_IN, 3.0)
#: Shading of the stable regions by period, and the curves' styles by type.
REGION_STYLE = {1: {"color": "tab:blue", "alpha": 0.25, "label": "stable period-1 orbit"},
                2: {"color": "tab:orange", "alpha": 0.45, "label": "stable period-2 orbit"}}
#: Marker of a region known only at its cells (drawn at the middle of its s-interval).
CELL_MARKER = "D"
#: Legend entries per row below the panels (five do not fit across a double column).
LEGEND_COLUMNS = 3
CURVE_STYLE = {"period-doubling": {"color": "tab:red", "linestyle": "-", "label": "period doubling"},
               "neimark-sacker": {"color": "tab:green", "linestyle": "--", "label": "Neimark-Sacker"}}


def _shade(ax, region: dict) -> None:
    """A region over its zeta0; one known only at a cell (an end not continued, e.g. a fold) as a bar there,
    with a marker so that a short one stays visible."""
    st = REGION_STYLE[region["period"]]
    z, lo, hi = (np.asarray(region[k]) for k in ("zeta0", "s_lo", "s_hi"))
    if z.size > 1:
        ax.fill_between(z, lo, hi, color=st["color"], alpha=st["alpha"], linewidth=0)
    elif z.size == 1:
        ax.vlines(z, lo, hi, color=st["color"], linewidth=3)
        ax.plot(z, 0.5 * (lo + hi), marker=CELL_MARKER, markersize=4, color=st["color"], linestyle="none")


def chart_figure(data: dict, p_values, zeta0_marks, zeta0_range, s_range, title: str = ""):
    """The figure of ``data`` (chart_data's dict): panels per p, shared axes, a legend of what is drawn."""
    fig = new_figure(CHART_FIGSIZE)
    axes = fig.subplots(1, len(p_values), sharex=True, sharey=True, squeeze=False)[0]
    for i, (ax, p) in enumerate(zip(axes, p_values)):
        for region in (r for r in data["regions"] if r["p"] == p):
            _shade(ax, region)
        for c in (c for c in data["curves"] if c["p"] == p):
            pts = np.asarray(c["points"]).reshape(-1, 2)
            st = CURVE_STYLE[c["type"]]
            ax.plot(pts[:, 0], pts[:, 1], color=st["color"], linestyle=st["linestyle"], linewidth=1.0)
        for z in zeta0_marks:
            ax.axvline(z, color="0.6", linewidth=0.5, linestyle=":")
        ax.set_xscale("log")
        ax.set_xlim(*zeta0_range)
        ax.set_ylim(*s_range)
        ax.set_xlabel(r"$\zeta_0$")
        panel_title(ax, i, param_title(p=p))
    axes[0].set_ylabel(S_LABEL)
    handles = [Patch(color=st["color"], alpha=st["alpha"], label=st["label"])
               for per, st in REGION_STYLE.items() if any(r["period"] == per for r in data["regions"])]
    handles += [Line2D([], [], color=st["color"], linestyle=st["linestyle"], label=st["label"])
                for kind, st in CURVE_STYLE.items() if any(c["type"] == kind for c in data["curves"])]
    handles.append(Line2D([], [], color="0.6", linestyle=":", linewidth=0.5, label="the study's zeta0"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), LEGEND_COLUMNS), frameon=False)
    if title:
        fig.suptitle(title)
    return fig
