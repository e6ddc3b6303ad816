"""The report's sections, in page order: each writes its artefacts and returns its part of index.html.

A stage's section lives here, in the report layer, because a stage may not import the report
(the layers of docs/architecture.md): a section names the stage it reports (``stage``, a
:class:`pipeline.stages.base.Stage` name) or None for a part of every report (the model, the
audit, the figures). :func:`pipeline.report.write.write_report` writes, in the order of
:data:`SECTIONS`, every section whose stage the study runs and whose ``applies`` holds, and
names none of them. Adding a stage's section: write a class with the members of
:class:`Section` (in its own module, e.g. ``pipeline/report/orbits.py``) and insert an
instance into :data:`SECTIONS` where its part of the page goes.
"""

from __future__ import annotations

from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import zarr

from rotorkernel.classify import Label

from ..stages.audit import AuditStage, audit_paths
from ..store.reads import StoreReads
from ..study.study import Study
from .audit import audit_is_current, audit_store, read_audit
from .census import census_data, write_layers_and_comparison
from .chart import write_chart_report
from .figures.catalogue import FIGURES_DIR, write_figures
from .labels_csv import labels_csv
from .manifest import write_text
from .numerics_note import numerics_note
from .orbit_data import cell_orbits
from .orbit_evidence import EvidenceSettings, OrbitInputs
from .orbits import stable_orbit_layer, write_orbits_report
from .page import figures_section, table1_section, audit_section, model_section, picked_figures_note
from .table import table1, write_table1


@dataclass
class ReportInput:
    """What every section may read: the store, the study, the output directory, the labels.

    ``reads`` is the store's read-once view (:class:`pipeline.store.reads.StoreReads`): sections
    read its arrays through it, so each is read from disk once. ``figures``: the figures being
    drawn (futures, in catalogue order; :mod:`pipeline.report.figures.pool`). ``shared`` carries
    what one section computed for a later one (Table 1, the figure entries).
    """

    group: zarr.Group
    study: Study
    out: Path
    labels: Any
    reads: StoreReads
    figures: list[Future] = field(default_factory=list)
    shared: dict = field(default_factory=dict)


@dataclass(frozen=True)
class SectionOutput:
    """A section's artefacts (listed in the manifest) and its HTML part of index.html ("" for none)."""

    paths: list[Path]
    html: str


class Section(Protocol):
    """One section of the report.

    stage : the name of the stage it reports (written only when the study runs that stage), or
        None for a part of every report.
    """

    stage: str | None

    def applies(self, study: Study) -> bool:
        """Whether the study's report has this section."""

    def write(self, inp: ReportInput) -> SectionOutput:
        """Write its artefacts into ``inp.out``; its HTML."""


class Table1Section:
    """Table 1 (md, csv, tex, json), labels.csv and the page's Table 1 with its numerics note."""

    stage = "sweep"

    def applies(self, study: Study) -> bool:
        return True

    def write(self, inp: ReportInput) -> SectionOutput:
        g, study = inp.reads, inp.study
        status = g["status"]
        tab = table1(np.array(study.s), np.array(study.zeta0), np.array(study.p),
                     inp.labels.code == Label.PERIODIC, study.s_window)
        steps, err, refined = (g[k] for k in ("steps_per_rev", "error_estimate", "refined"))
        note = numerics_note(study, status, steps, err)
        inp.shared["table1"] = tab
        paths = write_table1(inp.out, tab, note)
        text = labels_csv(study, status, g["lyapunov"], inp.labels, steps, err, refined)
        paths.append(write_text(inp.out / "labels.csv", text))
        return SectionOutput(paths, table1_section(study, note, tab))


class ModelSection:
    """The model parameters, grid and numerics (no artefact of its own)."""

    stage = None

    def applies(self, study: Study) -> bool:
        return True

    def write(self, inp: ReportInput) -> SectionOutput:
        return SectionOutput([], model_section(inp.study))


class LayersSection:
    """Table 1 in layers (run-up, coast-down, ensembles), the comparison with a published table,
    the multistability tables: with a census or ``report.published``."""

    stage = "sweep"

    def applies(self, study: Study) -> bool:
        return study.census is not None or study.report.published is not None or study.orbits is not None

    def write(self, inp: ReportInput) -> SectionOutput:
        data = census_data(inp.reads, inp.labels, inp.study.classify.settings)
        study = inp.study
        extra = (stable_orbit_layer(inp.reads, study),) if study.orbits is not None else ()
        paths, html = write_layers_and_comparison(inp.out, study, data, study.report.published, extra,
                                                  orbit_inputs(inp.reads, study))
        return SectionOutput(paths, html)


def orbit_inputs(group: zarr.Group | StoreReads, study: Study) -> OrbitInputs | None:
    """The stored orbits of every cell and the evidence's settings; None without an orbits section."""
    if study.orbits is None:
        return None
    cells = {(iz, ip): cell_orbits(group, iz, ip) for iz in range(len(study.zeta0)) for ip in range(len(study.p))}
    c = study.classify.settings
    tolerance = max(c.rtol * c.size_floor, c.atol)  # the recurrence tolerance of a small attractor
    settings = EvidenceSettings(study.numerics.transient_revs, tolerance, max(study.orbits.periods))
    return OrbitInputs(cells, settings)


class OrbitsSection:
    """The orbits stage: bifurcations.json and bifurcations.md, and the page's bifurcation table."""

    stage = "orbits"

    def applies(self, study: Study) -> bool:
        return study.orbits is not None

    def write(self, inp: ReportInput) -> SectionOutput:
        paths, html = write_orbits_report(inp.reads, inp.study, inp.out)
        return SectionOutput(paths, html)


class ChartSection:
    """The chart stage: stability_chart.json (curves and stable regions per p) and its link."""

    stage = "chart"

    def applies(self, study: Study) -> bool:
        return study.orbits is not None and study.orbits.chart is not None

    def write(self, inp: ReportInput) -> SectionOutput:
        paths, html = write_chart_report(inp.group, inp.study, inp.out)
        return SectionOutput(paths, html)


class AuditSection:
    """The convergence audit: run through its stage when the study sets ``report.audit``, else the
    one ``rotorpipe audit`` left in the output directory (marked stale if labels changed since)."""

    stage = None

    def applies(self, study: Study) -> bool:
        return True

    def write(self, inp: ReportInput) -> SectionOutput:
        study, out = inp.study, inp.out
        if AuditStage().applies(study):
            audit, paths = audit_store(inp.group, study, out, workers=study.execution.workers)
            return SectionOutput(paths, audit_section(audit))
        audit = read_audit(out)
        if audit is None:
            return SectionOutput([], "")
        return SectionOutput(list(audit_paths(out)), audit_section(audit, audit_is_current(audit, study, inp.labels)))


class FiguresSection:
    """Every figure of the catalogue (each stage's figures, numbered in order) with its caption: the
    figures drawn meanwhile (``inp.figures``) are written here."""

    stage = None

    def applies(self, study: Study) -> bool:
        return True

    def write(self, inp: ReportInput) -> SectionOutput:
        entries = write_figures(inp.figures, inp.out)
        inp.shared["figures"] = entries
        paths = [inp.out / FIGURES_DIR / f"{e.stem}.{ext}" for e in entries for ext in ("png", "svg")]
        return SectionOutput(paths, figures_section(entries, picked_figures_note(inp.study)))


#: The report's sections, in the order of index.html.
SECTIONS: tuple[Section, ...] = (Table1Section(), ModelSection(), LayersSection(), OrbitsSection(), ChartSection(),
                                 AuditSection(), FiguresSection())


def study_sections(study: Study, stage_names: set[str], sections: tuple[Section, ...] = SECTIONS):
    """The sections of ``study``'s report: those of the stages it runs (``stage_names``) and of every report."""
    return tuple(s for s in sections if (s.stage is None or s.stage in stage_names) and s.applies(study))
