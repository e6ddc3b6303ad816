"""The report stage: classify the store, then write Table 1, labels.csv, the figures, index.html, manifest.

:func:`report_study` is what ``rotorpipe report`` runs: it takes the output
lock and checks the store's identity under it, the way ``run_study`` does, and
calls :func:`write_report`, which ``run`` calls once the study's stages are stored.
The sections (:mod:`pipeline.report.sections`: Table 1 and labels.csv, the model,
the layers and comparison, the audit, the figures) each write their artefacts and
their part of the page (:mod:`pipeline.report.page`); then the manifest
(:mod:`pipeline.report.manifest`). Nothing here names a section or integrates; the
audit section runs the convergence audit's stage when the study sets ``report.audit``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import zarr

from ..stages.classify import classify_points, write_point_labels
from ..stages.detail import check_details
from ..stages.registry import segment_flags, study_stages
from ..store.layout import ATTR, open_store, record_study, require_identity, store_path, stored_study
from ..store.lock import output_lock
from ..store.meta import creation_time
from ..store.reads import StoreReads
from ..store.repair import require_verified
from ..study.study import Study, study_from_canonical
from ..versions import versions
from .figures.catalogue import figure_jobs
from .figures.pool import FigurePool, figure_workers
from .manifest import write_manifest, write_text
from .page import Provenance, page_html
from .sections import ReportInput, study_sections


def write_report(group: zarr.Group, study: Study, out: Path, pool: FigurePool | None = None,
                 before_writing: Callable[[], object] = lambda: None) -> Path:
    """Classify, then write every section of the study's report (:mod:`pipeline.report.sections`),
    index.html and the manifest into ``out``; returns the manifest's path.

    The figures are drawn by ``pool`` (one sized to the cores when None) while the other sections
    are written. ``before_writing`` is called once the labels are computed and the figures
    submitted, before anything is written: ``report_study`` waits there for the store's verification.
    """
    out = Path(out)
    if pool is None:
        with FigurePool(store_path(out), figure_workers()) as own:
            return write_report(group, study, out, own, before_writing)
    rows = check_details(group, study)  # refuse before anything is rewritten
    reads = StoreReads(group)
    labels = classify_points(reads, study)
    figures = pool.draw(figure_jobs(study, rows), study, labels)
    before_writing()
    write_point_labels(group, study, labels)
    inp = ReportInput(group, study, out, labels, reads, figures)
    paths, body = [], ""
    for section in study_sections(study, {stage.name for stage in study_stages(study)}):
        written = section.write(inp)
        paths += written.paths
        body += written.html
    page = page_html(study, provenance(group), body, inp.shared.get("figures", []))
    paths.append(write_text(out / "index.html", page))
    return write_manifest(out, study, paths)


def provenance(group: zarr.Group) -> Provenance:
    """The store's creation time and rotorpipe version, and this rotorpipe's version."""
    attrs = group.attrs.asdict()
    return Provenance(creation_time(attrs), str(attrs[ATTR]["versions"]["rotorpipe"]), versions()["rotorpipe"])


def verify(path: Path, repair_command: str) -> None:
    """:func:`pipeline.store.repair.require_verified` against every stage's done flags (a picklable job)."""
    require_verified(path, repair_command, segment_flags())


def report_study(output: Path | str, study: Study | None = None) -> Path:
    """Redo the report of the run in ``output`` from its store; returns the manifest's path.

    ``study`` may change classify, report and figures settings but must describe
    the store's computation; None reuses the settings the store records. The
    output lock is held throughout and the identity is checked under it, so a
    concurrent ``run --overwrite`` can never receive this report's labels.
    """
    output = Path(output)
    path = store_path(output)
    open_store(path, mode="r")  # "not a store" before a lock file is made in a directory without one
    with output_lock(output), FigurePool(path, figure_workers()) as pool:
        # verified in a worker while this process classifies and the others draw; nothing is
        # written before it passes, and a damaged store is refused in its own words first
        verified = pool.submit(verify, path, f"rotorpipe run STUDY.yaml --out {output}")
        try:
            group = open_store(path, mode="r+")
            study = study or study_from_canonical(stored_study(group), output)
            require_identity(group, study, where=path,
                             remedy="pass a study file that describes the store's computation")
            manifest = write_report(group, study, output, pool, verified.result)
        except Exception:
            verified.result()  # raises the store's refusal where it is damaged
            raise
        record_study(group, study)  # only once the report is complete
    return manifest
