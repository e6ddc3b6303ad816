"""The study's figure settings: defaults picked from the study's own grid, and explicit ones checked on it.

Rule of the defaults. A study that leaves out ``figures.bifurcation``, ``figures.detail`` or
``figures.forces`` gets, for each one left out, the grid values nearest to the published study's
choices (:data:`PUBLISHED`): the cell nearest (zeta0, p) = (0.05, 3), the detail s-points nearest
0.5, 0.55, 1.2, 2.35 and 4.6 (each grid s once, in that order), the force figures' s nearest 4.4.
On the published grid these are the published choices themselves. The settings picked are
recorded in ``figures.picked`` and named on the report page.
"""

from __future__ import annotations

from .grid import grid_index, off_grid
from .schema import CellRef, DetailSpec, Figures, ForcesSpec, Grid

#: The published study's figure choices (Figs. 3-8 and 14-17), the targets of the defaults.
PUBLISHED = Figures(bifurcation=CellRef(zeta0=0.05, p=3.0),
                    detail=DetailSpec(zeta0=0.05, p=3.0, s=(0.5, 0.55, 1.2, 2.35, 4.6)),
                    forces=ForcesSpec(zeta0=0.05, s=4.4))


def nearest(grid: tuple[float, ...], value: float) -> float:
    """The grid value nearest to ``value`` (the lower one on a tie)."""
    return min(sorted(grid), key=lambda g: abs(g - value))


def default_figures(f: Figures, grid: Grid) -> Figures:
    """``f`` with every setting it leaves out picked from ``grid`` (the rule above), and recorded."""
    pub = PUBLISHED
    picks = {}
    if f.bifurcation is None:
        picks["bifurcation"] = CellRef(zeta0=nearest(grid.zeta0, pub.bifurcation.zeta0),
                                       p=nearest(grid.p, pub.bifurcation.p))
    if f.detail is None:
        s = tuple(dict.fromkeys(nearest(grid.s, v) for v in pub.detail.s))
        picks["detail"] = DetailSpec(zeta0=nearest(grid.zeta0, pub.detail.zeta0),
                                     p=nearest(grid.p, pub.detail.p), s=s)
    if f.forces is None:
        picks["forces"] = ForcesSpec(zeta0=nearest(grid.zeta0, pub.forces.zeta0), s=nearest(grid.s, pub.forces.s))
    if not picks:
        return f
    return f.model_copy(update={**picks, "picked": tuple(sorted({*f.picked, *picks}))})


def _points(f: Figures):
    """(field path, value, grid axis) of every point the figures name."""
    yield "figures.bifurcation.zeta0", f.bifurcation.zeta0, "zeta0"
    yield "figures.bifurcation.p", f.bifurcation.p, "p"
    yield "figures.detail.zeta0", f.detail.zeta0, "zeta0"
    yield "figures.detail.p", f.detail.p, "p"
    for i, v in enumerate(f.detail.s):
        yield f"figures.detail.s[{i}]", v, "s"
    yield "figures.forces.zeta0", f.forces.zeta0, "zeta0"
    yield "figures.forces.s", f.forces.s, "s"


def off_grid_problems(f: Figures, grid: Grid) -> list[str]:
    """One refusal per figure point (of a complete ``f``) that is not a grid value."""
    problems = (off_grid(path, value, getattr(grid, axis), axis) for path, value, axis in _points(f))
    return [p for p in problems if p is not None]


def snapped(f: Figures, grid: Grid) -> Figures:
    """``f`` with each point that is a grid value to round-off replaced by that grid value (a point off
    the grid stays as it is, for :func:`off_grid_problems` to refuse)."""
    def at(value: float, axis: str) -> float:
        values = getattr(grid, axis)
        i = grid_index(values, value)
        return value if i is None else values[i]

    return f.model_copy(update={
        "bifurcation": CellRef(zeta0=at(f.bifurcation.zeta0, "zeta0"), p=at(f.bifurcation.p, "p")),
        "detail": DetailSpec(zeta0=at(f.detail.zeta0, "zeta0"), p=at(f.detail.p, "p"),
                             s=tuple(at(v, "s") for v in f.detail.s)),
        "forces": ForcesSpec(zeta0=at(f.forces.zeta0, "zeta0"), s=at(f.forces.s, "s")),
    })
