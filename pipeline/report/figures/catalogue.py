"""The figure catalogue: which figures a report has, in which order, with their numbers and captions.

Numbering follows the published study: Fig. 3 the bifurcation diagrams of one
cell, then one six-panel detail figure per detail point (Figs. 4-8), one grid
of y2 bifurcation diagrams per zeta0 (Figs. 9-13) and one force figure per p
(Figs. 14-17), then the census figures. Everything is drawn from the store; nothing is integrated.
Each figure is a :class:`pipeline.report.figures.jobs.FigureJob` that any process can draw
(:mod:`pipeline.report.figures.pool`); the report writes the files in catalogue order.
"""

from __future__ import annotations

from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..census import CensusData, census_cells, census_data, multistability_entry, updown_entry
from ..chart import chart_data, has_chart
from ...stages.classify import Labels
from ...stages.detail import DetailPoint, detail_points
from ...study.study import Study
from .bifurcation import bifurcation_figure, bifurcation_grid_figure
from .chart import chart_figure
from .detail import detail_figure
from .forces import force_figure
from .jobs import FigureData, FigureJob
from .style import param_title, write_figure_files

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


def _point_label(study: Study, labels: Labels, pt: DetailPoint) -> str:
    return labels.text(study.zeta0.index(pt.zeta0), study.p.index(pt.p), study.s.index(pt.s))


def _bifurcation(data: FigureData, study: Study, labels: Labels):
    bz, bp = study.figures.bifurcation.zeta0, study.figures.bifurcation.p
    iz, ip = study.zeta0.index(bz), study.p.index(bp)
    orbits = data.orbits(iz, ip)
    fig = bifurcation_figure(np.array(study.s), data.array("section")[iz, ip], data.array("status")[iz, ip],
                             ("x0", "y0", "x2", "y2"), f"Bifurcation diagrams, {param_title(zeta0=bz, p=bp)}",
                             orbits=orbits)
    return fig, (f"Bifurcation diagrams x0(nT), y0(nT), x2(nT), y2(nT) against s; zeta0 = {bz:g}, p = {bp:g}. "
                 "Positions in units of the bearings' radial clearance delta, on the section tau = 2 pi n."
                 + (ORBITS_NOTE if orbits is not None else ""))


def _orbit_figure(data: FigureData, study: Study, labels: Labels, pt: DetailPoint, row: int):
    label = _point_label(study, labels, pt)
    fig = detail_figure(data.detail(row), study.numerics.steps_per_rev,
                        f"{param_title(zeta0=pt.zeta0, p=pt.p, s=pt.s)}: {label}",
                        noise=study.numerics.tolerance)
    return fig, (f"Rotor orbit, phase portraits, Poincaré map and spectra; zeta0 = {pt.zeta0:g}, p = {pt.p:g}, "
                 f"s = {pt.s:g} ({label}). {UNITS_NOTE} Poincaré points spread less than the error tolerance "
                 f"{study.numerics.tolerance:g} are drawn as one point.")


def _grid(data: FigureData, study: Study, labels: Labels, iz: int):
    z, n_p = study.zeta0[iz], len(study.p)
    section, status = data.array("section"), data.array("status")
    by_p = [data.orbits(iz, ip) for ip in range(n_p)]
    fig = bifurcation_grid_figure(np.array(study.s), [section[iz, ip] for ip in range(n_p)],
                                  [status[iz, ip] for ip in range(n_p)], study.p, "y2",
                                  f"Bifurcation diagrams of $y_2$, {param_title(zeta0=z)}", orbits_by_p=by_p)
    return fig, (f"Bifurcation diagrams of y2(nT) against s for each p; zeta0 = {z:g}. y2 in units of the "
                 "bearings' radial clearance delta." + (ORBITS_NOTE if any(o is not None for o in by_p) else ""))


def _force_figure(data: FigureData, study: Study, labels: Labels, pt: DetailPoint, row: int):
    label = _point_label(study, labels, pt)
    fig = force_figure(data.detail(row), f"{param_title(zeta0=pt.zeta0, p=pt.p, s=pt.s)}: {label}")
    return fig, (f"Bearing transmitted force, journal orbit and rotor orbit; zeta0 = {pt.zeta0:g}, "
                 f"p = {pt.p:g}, s = {pt.s:g} ({label}). Forces in units of k2 delta, positions in units of "
                 "the bearings' radial clearance delta.")


def _census(data: FigureData, study: Study, labels: Labels) -> CensusData:
    return data.memo("census", lambda: census_data(data.reads, labels, study.classify.settings))


def _updown(data: FigureData, study: Study, labels: Labels, iz: int, ip: int):
    return updown_entry(study, _census(data, study, labels), iz, ip)


def _multistability(data: FigureData, study: Study, labels: Labels):
    return multistability_entry(study, _census(data, study, labels))


def figure_jobs(study: Study, rows: dict[tuple, int]) -> list[FigureJob]:
    """The catalogue: a job per figure, in order; ``rows``: each detail point's row in the store
    (:func:`pipeline.stages.detail.check_details`). A figure is one entry here (draw function, arguments)."""
    pts = detail_points(study)
    jobs = [FigureJob(_bifurcation)]
    jobs += [FigureJob(_orbit_figure, (pt, rows[pt.key])) for pt in pts if pt.kind == "orbit"]
    jobs += [FigureJob(_grid, (iz,)) for iz in range(len(study.zeta0))]
    jobs += [FigureJob(_force_figure, (pt, rows[pt.key])) for pt in pts if pt.kind == "forces"]
    if study.census is not None:  # drawn where the store holds the census's sweeps and attractors
        jobs += [FigureJob(_updown, cell) for cell in census_cells(study)] + [FigureJob(_multistability)]
    if study.orbits is not None and study.orbits.chart is not None:  # drawn once every p's chart is stored
        jobs += [FigureJob(_chart_figure)]
    return jobs


def _chart_figure(data: FigureData, study: Study, labels: Labels):
    group = data.reads.group
    if not has_chart(group, study):
        return None
    chart = study.orbits.chart
    s_range = study.orbits.cell_range(study.s)
    fig = chart_figure(chart_data(group, study), study.p, study.zeta0, chart.zeta0_range, s_range)
    return fig, ("Stability chart: where a stable period-1 or period-2 orbit exists in (zeta0, s), per p. The "
                 "period-doubling and Neimark-Sacker curves are the orbits' located bifurcations that bound "
                 f"their stable stretches, continued in zeta0 from {chart.zeta0_range[0]:g} to "
                 f"{chart.zeta0_range[1]:g}; the shading lies between them and the ends of the continued s range "
                 "(stability_chart.json); a stretch known only at its cell (an end not continued, e.g. a fold) is "
                 "a bar with a diamond there. Dotted: the study's zeta0 values.")


def write_figures(drawn: list[Future], out: Path) -> list[FigureEntry]:
    """Write every drawn figure (futures of :class:`Drawn` or None, in catalogue order) into
    ``out/figures``, numbered in order; returns them in order.

    Figure files of an earlier report that the catalogue no longer has are removed
    once the new set is written.
    """
    fdir = out / FIGURES_DIR
    entries: list[FigureEntry] = []
    for made in (future.result() for future in drawn):
        if made is None:
            continue
        number = FIRST_FIGURE + len(entries)
        stem = f"fig{number:02d}"
        write_figure_files(fdir / stem, made.png, made.svg)
        entries.append(FigureEntry(number, stem, made.caption))
    keep = {f"{e.stem}{ext}" for e in entries for ext in (".png", ".svg")}
    for stale in sorted(fdir.glob("fig*.*")):
        if stale.suffix in (".png", ".svg") and stale.name not in keep:
            stale.unlink()
    return entries
