"""Figures of the study: bifurcation diagrams, detail panels and bearing forces.

Every builder takes plain numpy arrays (states in :data:`rotorkernel.params.STATE_VARS`
order), returns a :class:`matplotlib.figure.Figure` drawn with the Agg canvas and never
touches pyplot's global state. :func:`save_figure` writes a figure as PNG and SVG with
byte-deterministic output, so re-running a report on the same data gives identical files.

Conventions (see ``docs/model.md``):

- positions are in units of the bearing radial clearance, velocities are d/dtau with
  tau the rotor angle (one revolution is 2 pi);
- the journal centre is ``x1 = x0 + eps sin(phi)``, ``y1 = y0 - eps cos(phi)``;
- the oil-film force on one journal, in units of ``k2 delta``, is
  ``f = ((x1 - x2) / 2, (y1 - y2) / 2)``;
- sweep point status codes (rotorkernel.status): 0 OK, 1 DIVERGED, 2 RESTARTED,
  3 CONTINUED, -1 NOT_RUN.
"""

from .bifurcation import BIFURCATION_VARS, bifurcation_figure, bifurcation_grid_figure
from .detail import detail_figure
from .forces import force_figure
from .style import (BIFURCATION_FIGSIZE, DETAIL_FIGSIZE, FORCE_FIGSIZE, PNG_DPI, fmt_number, param_title,
                    save_figure)

__all__ = [
    "BIFURCATION_FIGSIZE", "BIFURCATION_VARS", "DETAIL_FIGSIZE", "FORCE_FIGSIZE", "PNG_DPI",
    "bifurcation_figure", "bifurcation_grid_figure", "detail_figure", "fmt_number", "force_figure",
    "param_title", "save_figure",
]
