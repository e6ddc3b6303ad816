"""The figure catalogue: which figures a report has, in which order, with their numbers and captions.

Numbering follows the published study: Fig. 3 the bifurcation diagrams of one
cell, then one six-panel detail figure per detail point (Figs. 4-8), one grid
of y2 bifurcation diagrams per zeta0 (Figs. 9-13) and one force figure per p
(Figs. 14-17). Everything is drawn from the store; nothing is integrated.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr

from ..census import census_data, census_figures
from ..chart import chart_data, has_chart
from ...stages.classify import Labels
from ...stages.detail import DetailPoint, detail_points, stored_detail
from ...study.study import Study
from ..orbit_data import cell_orbits
from .bifurcation import bifurcation_figure, bifurcation_grid_figure
from .chart import chart_figure
from .detail import detail_figure
from .forces import force_figure
from .style import param_title, save_figure

#: Folder of the figure files inside a report's output directory.
FIGURES_DIR = "figures"
#: Number of the first figure (the published study's Figs. 1-2 are sketches of the model).
FIRST_FIGURE = 3
#: What the axes' units mean, said in the captions (docs/model.md).
UNITS_NOTE = ("Positions in units of the bearings' radial clearance delta; x2' = dx2/dtau, the velocity per "
              "radian of the rotor angle tau.")

#: Caption sentence of a bifurcation diagram drawn with the stored orbits.
ORBITS_NOTE = (" Lines: the continued periodic orbits (their points on the section; period 1 blue, period 2 "
               "orange), stable solid, unstable dashed; symbols: their bifurcations (period doubling, "
               "Neimark-Sacker, fold).")


@dataclass(frozen=True)
class FigureEntry:
    """One figure of the report: file stem and caption."""

    number: int
    stem: str
    caption: str


def _orbit_figure(group: zarr.Group, study: Study, labels: Labels, pt: DetailPoint):
    iz, ip, i_s = study.zeta0.index(pt.zeta0), study.p.index(pt.p), study.s.index(pt.s)
    label = labels.text(iz, ip, i_s)
    fig = detail_figure(stored_detail(group, study, pt), study.numerics.steps_per_rev,
                        f"{param_title(zeta0=pt.zeta0, p=pt.p, s=pt.s)}: {label}",
                        noise=study.numerics.tolerance)
    return fig, (f"Rotor orbit, phase portraits, Poincaré map and spectra; zeta0 = {pt.zeta0:g}, p = {pt.p:g}, "
                 f"s = {pt.s:g} ({label}). {UNITS_NOTE} Poincaré points spread less than the error tolerance "
                 f"{study.numerics.tolerance:g} are drawn as one point.")


def _force_figure(group: zarr.Group, study: Study, labels: Labels, pt: DetailPoint):
    iz, ip, i_s = study.zeta0.index(pt.zeta0), study.p.index(pt.p), study.s.index(pt.s)
    label = labels.text(iz, ip, i_s)
    fig = force_figure(stored_detail(group, study, pt), f"{param_title(zeta0=pt.zeta0, p=pt.p, s=pt.s)}: {label}")
    return fig, (f"Bearing transmitted force, journal orbit and rotor orbit; zeta0 = {pt.zeta0:g}, "
                 f"p = {pt.p:g}, s = {pt.s:g} ({label}). Forces in units of k2 delta, positions in units of "
                 "the bearings' radial clearance delta.")


def _figures(group: zarr.Group, study: Study, labels: Labels):
    """(figure, caption) of every figure in catalogue order, drawn one at a time."""
    s = np.array(study.s)
    section = np.asarray(group["section"][...])
    status = np.asarray(group["status"][...])
    bz, bp = study.figures.bifurcation.zeta0, study.figures.bifurcation.p
    iz, ip = study.zeta0.index(bz), study.p.index(bp)
    orbits = cell_orbits(group, iz, ip)
    yield (bifurcation_figure(s, section[iz, ip], status[iz, ip], ("x0", "y0", "x2", "y2"),
                              f"Bifurcation diagrams, {param_title(zeta0=bz, p=bp)}", orbits=orbits),
           f"Bifurcation diagrams x0(nT), y0(nT), x2(nT), y2(nT) against s; zeta0 = {bz:g}, p = {bp:g}. "
           "Positions in units of the bearings' radial clearance delta, on the section tau = 2 pi n."
           + (ORBITS_NOTE if orbits is not None else ""))
    pts = detail_points(study)
    for pt in (p for p in pts if p.kind == "orbit"):
        yield _orbit_figure(group, study, labels, pt)
    for iz, z in enumerate(study.zeta0):
        by_p = [cell_orbits(group, iz, ip) for ip in range(len(study.p))]
        yield (bifurcation_grid_figure(s, [section[iz, ip] for ip in range(len(study.p))],
                                       [status[iz, ip] for ip in range(len(study.p))], study.p, "y2",
                                       f"Bifurcation diagrams of $y_2$, {param_title(zeta0=z)}", orbits_by_p=by_p),
               f"Bifurcation diagrams of y2(nT) against s for each p; zeta0 = {z:g}. y2 in units of the "
               "bearings' radial clearance delta." + (ORBITS_NOTE if any(o is not None for o in by_p) else ""))
    for pt in (p for p in pts if p.kind == "forces"):
        yield _force_figure(group, study, labels, pt)
    if study.census is not None:
        yield from census_figures(study, census_data(group, labels, study.classify.settings))
    if has_chart(group, study):
        yield _chart_figure(group, study)


def _chart_figure(group: zarr.Group, study: Study):
    chart = study.orbits.chart
    s_range = study.orbits.cell_range(study.s)
    fig = chart_figure(chart_data(group, study), study.p, study.zeta0, chart.zeta0_range, s_range)
    return fig, ("Stability chart: where a stable period-1 or period-2 orbit exists in (zeta0, s), per p. The "
                 "period-doubling and Neimark-Sacker curves are the orbits' located bifurcations that bound "
                 f"their stable stretches, continued in zeta0 from {chart.zeta0_range[0]:g} to "
                 f"{chart.zeta0_range[1]:g}; the shading lies between them and the ends of the continued s range "
                 "(stability_chart.json); a stretch known only at its cell (an end not continued, e.g. a fold) is "
                 "a bar with a diamond there. Dotted: the study's zeta0 values.")


def figure_count(study: Study) -> int:
    """How many figures a report of ``study`` draws (census figures where the census has them)."""
    pts = detail_points(study)
    n = 1 + sum(p.kind == "orbit" for p in pts) + len(study.zeta0) + sum(p.kind == "forces" for p in pts)
    if study.census is not None:
        n += (len(study.zeta0) * len(study.p) if study.census.down else 0) + 1
    if study.orbits is not None and study.orbits.chart is not None:
        n += 1
    return n


def write_figures(group: zarr.Group, study: Study, labels: Labels, out: Path) -> list[FigureEntry]:
    """Draw and save every figure of the catalogue into ``out/figures``; returns them in order.

    Figure files of an earlier report that the catalogue no longer has are removed
    once the new set is written.
    """
    fdir = out / FIGURES_DIR
    entries: list[FigureEntry] = []
    for number, (fig, caption) in enumerate(_figures(group, study, labels), start=FIRST_FIGURE):
        stem = f"fig{number:02d}"
        save_figure(fig, fdir / stem)
        entries.append(FigureEntry(number, stem, caption))
    keep = {f"{e.stem}{ext}" for e in entries for ext in (".png", ".svg")}
    for stale in sorted(fdir.glob("fig*.*")):
        if stale.suffix in (".png", ".svg") and stale.name not in keep:
            stale.unlink()
    return entries
