"""The study's figure settings: which cells and points the figures show, checked against the grid."""

from __future__ import annotations

from dataclasses import dataclass

from .errors import StudyError
from .grid import on_grid
from .schema import FiguresIn


@dataclass(frozen=True)
class CellRef:
    """One cell of the grid: (zeta0, p)."""

    zeta0: float
    p: float


@dataclass(frozen=True)
class DetailSpec:
    """The cell (zeta0, p) and its s-points of the six-panel detail figures."""

    zeta0: float
    p: float
    s: tuple[float, ...]


@dataclass(frozen=True)
class ForcesSpec:
    """zeta0 and s of the force figures (one per p)."""

    zeta0: float
    s: float


@dataclass(frozen=True)
class Figures:
    """Which cells and points the figures show (numbering follows the published study).

    bifurcation : the cell of the four-panel bifurcation figure (Fig. 3).
    detail : the cell and s-points of the six-panel detail figures (Figs. 4-8).
    forces : zeta0 and s of the force figures, one per p (Figs. 14-17).
    detail_revs : revolutions integrated for each detail trajectory.
    """

    bifurcation: CellRef = CellRef(0.05, 3.0)
    detail: DetailSpec = DetailSpec(0.05, 3.0, (0.5, 0.55, 1.2, 2.35, 4.6))
    forces: ForcesSpec = ForcesSpec(0.05, 4.4)
    detail_revs: int = 100


def figures_on_grid(f: FiguresIn, zeta0, p, s) -> Figures:
    """The study's figure settings with every point checked to lie on the grid (defaults say so)."""
    def point(section: str, key: str, value: float, grid: tuple[float, ...], axis: str) -> float:
        try:
            return on_grid(f"figures.{section}.{key}", value, grid, axis)
        except StudyError as exc:
            if section in f.model_fields_set:
                raise
            # the study did not write this section: say so, or the user hunts for a key they never wrote
            raise StudyError(f"{exc} (this is the default; set figures.{section} to points of your grid)") from None

    bz = point("bifurcation", "zeta0", f.bifurcation.zeta0, zeta0, "zeta0")
    bp = point("bifurcation", "p", f.bifurcation.p, p, "p")
    dz = point("detail", "zeta0", f.detail.zeta0, zeta0, "zeta0")
    dp = point("detail", "p", f.detail.p, p, "p")
    ds = tuple(point("detail", f"s[{i}]", v, s, "s") for i, v in enumerate(f.detail.s))
    fz = point("forces", "zeta0", f.forces.zeta0, zeta0, "zeta0")
    fs = point("forces", "s", f.forces.s, s, "s")
    return Figures(CellRef(bz, bp), DetailSpec(dz, dp, ds), ForcesSpec(fz, fs), f.detail_revs)
