"""Bearing force figures (Figs. 14-17): transmitted oil-film force, journal orbit, rotor orbit."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from rotorkernel import bearing_force, journal_position

from .style import (FORCE_FIGSIZE, FORCE_UNIT, STATE_INDEX, annotate_diverged, as_states, axis_label,
                    equal_aspect, finite_prefix, new_figure, plot_curve, style)


def force_figure(traj, title: str = "") -> Figure:
    """Bearing force and orbits (Figs. 14-17).

    Panels: (a) oil-film force transmitted by one bearing, (f_x, f_y) in units of k2 delta,
    (b) journal orbit (x1, y1), (c) rotor orbit (x2, y2). ``traj`` (n, 10) are states at
    consecutive steps; non-finite rows (diverged) end the drawn part and are annotated.
    """
    u = as_states(traj)
    n_ok = finite_prefix(u)
    diverged = n_ok < u.shape[0]
    good = u[:n_ok]
    f = bearing_force(good) if n_ok else np.empty((0, 2))
    j = journal_position(good) if n_ok else np.empty((0, 2))
    with style():
        fig = new_figure(FORCE_FIGSIZE)
        axs = [fig.add_subplot(1, 3, i + 1) for i in range(3)]

        ax = axs[0]
        plot_curve(ax, f[:, 0], f[:, 1])
        ax.set_xlabel(r"$f_x$ " + FORCE_UNIT)
        ax.set_ylabel(r"$f_y$ " + FORCE_UNIT)
        ax.set_title("(a) bearing transmitted force")
        equal_aspect(ax)

        ax = axs[1]
        plot_curve(ax, j[:, 0], j[:, 1])
        ax.set_xlabel(axis_label("x1"))
        ax.set_ylabel(axis_label("y1"))
        ax.set_title("(b) journal orbit")
        equal_aspect(ax)

        ax = axs[2]
        plot_curve(ax, good[:, STATE_INDEX["x2"]], good[:, STATE_INDEX["y2"]])
        ax.set_xlabel(axis_label("x2"))
        ax.set_ylabel(axis_label("y2"))
        ax.set_title("(c) rotor orbit")
        equal_aspect(ax)

        if diverged:
            for ax in axs:
                annotate_diverged(ax)
        if title:
            fig.suptitle(title)
    return fig
