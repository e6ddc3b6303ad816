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
from concurrent.futures import Future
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
from .figures.pool import FigurePool
from .manifest import write_manifest, write_text
from .page import Provenance, page_html
from .sections import ReportInput, study_sections
from .workers import figure_workers


def write_report(group: zarr.Group, study: Study, out: Path, pool: FigurePool | None = None,
                 verification: Callable[[], Future] | None = None) -> Path:
    """Classify, then write every section of the study's report (:mod:`pipeline.report.sections`),
    index.html and the manifest into ``out``; returns the manifest's path.

    The figures are drawn by ``pool`` (one sized to the cores when None) while the other sections
    are written. ``verification`` is called once the labels are computed, before the figures are
    submitted: it submits a job to ``pool`` (``report_study``: the store's verification) whose result
    is awaited before anything is written. The pool's first job waits for its fork server's imports;
    submitting none before the labels lets them run while this process classifies.
    """
    out = Path(out)
    if pool is None:
        with FigurePool(store_path(out), figure_workers(study)) as own:
            return write_report(group, study, out, own, verification)
    rows = check_details(group, study)  # refuse before anything is rewritten
    reads = StoreReads(group)
    labels = classify_points(reads, study)
    verified = verification() if verification is not None else None
    figures = pool.draw(figure_jobs(study, rows), study, labels)
    if verified is not None:
        verified.result()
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


class Verification:
    """The store at ``path`` verified in ``pool`` (:func:`verify`), submitted by :meth:`submit`
    when ``write_report`` is ready for it, or here by :meth:`refuse` where the report failed first."""

    def __init__(self, pool: FigurePool, path: Path, repair_command: str):
        self.pool, self.path, self.repair_command = pool, path, repair_command
        self.future: Future | None = None

    def submit(self) -> Future:
        self.future = self.pool.submit(verify, self.path, self.repair_command)
        return self.future

    def refuse(self) -> None:
        """Raise the verification's error where the store is damaged (its result, or run now)."""
        if self.future is None:
            verify(self.path, self.repair_command)
        else:
            self.future.result()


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
    repair_command = f"rotorpipe run STUDY.yaml --out {output}"
    with output_lock(output):
        try:
            group = open_store(path, mode="r+")
            study = study or study_from_canonical(stored_study(group), output)
            require_identity(group, study, where=path,
                             remedy="pass a study file that describes the store's computation")
        except Exception:
            verify(path, repair_command)  # a damaged store is refused in its own words first
            raise
        with FigurePool(path, figure_workers(study)) as pool:
            # verified in a worker while the others draw (once this process has classified); nothing
            # is written before it passes, and a damaged store is refused in its own words first
            verification = Verification(pool, path, repair_command)
            try:
                manifest = write_report(group, study, output, pool, verification.submit)
            except Exception:
                verification.refuse()  # raises the store's refusal where it is damaged
                raise
        record_study(group, study)  # only once the report is complete
    return manifest
