"""The report stage: classify the store, then write Table 1, labels.csv, the figures, index.html, manifest.

:func:`report_study` is what ``rotorpipe report`` runs: it takes the output
lock and checks the store's identity under it, the way ``run_study`` does, and
calls :func:`write_report`, which ``run`` calls once the sweep and the detail
trajectories are stored. Each artefact has its own module: the classification
stage (:mod:`pipeline.stages.classify`), Table 1 (:mod:`pipeline.report.table`),
labels.csv (:mod:`pipeline.report.labels_csv`), the figure catalogue
(:mod:`pipeline.report.figures.catalogue`), the page (:mod:`pipeline.report.page`) and
the manifest (:mod:`pipeline.report.manifest`). Nothing here integrates, except the
convergence audit (:mod:`pipeline.stages.audit`) when the study sets ``report.audit``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import zarr

from rotorkernel.classify import Label

from .census import census_data, write_layers_and_comparison
from .orbits import stable_orbit_layer, write_orbits_report
from ..stages.audit import audit_paths
from .audit import audit_is_current, audit_store, read_audit
from ..stages.classify import classify_store
from ..stages.detail import check_details
from .figures.catalogue import FIGURES_DIR, write_figures
from .page import Provenance, index_html
from .labels_csv import labels_csv
from ..store.lock import output_lock
from .manifest import write_manifest, write_text
from ..store.repair import require_verified
from ..store.layout import ATTR, open_store, record_study, require_identity, store_path, stored_study
from ..study.study import Study, study_from_canonical
from .numerics_note import numerics_note
from ..store.meta import creation_time
from ..versions import versions
from .table import table1, write_table1


def write_report(group: zarr.Group, study: Study, out: Path) -> Path:
    """Classify, then write every artefact into ``out``; returns the manifest's path."""
    out = Path(out)
    check_details(group, study)  # refuse before anything is rewritten
    published = study.report.published
    labels = classify_store(group, study)
    status = np.asarray(group["status"][...])
    lyap = np.asarray(group["lyapunov"][...])
    tab = table1(np.array(study.s), np.array(study.zeta0), np.array(study.p),
                 labels.code == Label.PERIODIC, study.s_window)
    steps, err, refined = (np.asarray(group[k][...]) for k in ("steps_per_rev", "error_estimate", "refined"))
    note = numerics_note(study, status, steps, err)
    paths = write_table1(out, tab, note)
    paths.append(write_text(out / "labels.csv", labels_csv(study, status, lyap, labels, steps, err, refined)))
    section = ""
    extra = (stable_orbit_layer(group, study),) if study.orbits is not None else ()
    if study.census is not None or published is not None or extra:
        data = census_data(group, labels, study.classify.settings)
        written, section = write_layers_and_comparison(out, study, data, published, extra)
        paths += written
    if study.orbits is not None:
        written, orbits_html = write_orbits_report(group, study, out)
        paths += written
        section += orbits_html
    entries = write_figures(group, study, labels, out)
    for e in entries:
        paths += [out / FIGURES_DIR / f"{e.stem}.png", out / FIGURES_DIR / f"{e.stem}.svg"]
    audit, current = None, True
    if study.report.audit:
        audit, audit_files = audit_store(group, study, out, workers=study.execution.workers)
        paths += audit_files
    else:  # an audit that `rotorpipe audit` wrote earlier: shown, and said whether it is still current
        audit = read_audit(out)
        if audit is not None:
            current = audit_is_current(audit, study, labels)
            paths += list(audit_paths(out))
    page = index_html(study, note, tab, entries, provenance(group), audit, section, current)
    paths.append(write_text(out / "index.html", page))
    return write_manifest(out, study, paths)


def provenance(group: zarr.Group) -> Provenance:
    """The store's creation time and rotorpipe version, and this rotorpipe's version."""
    attrs = group.attrs.asdict()
    return Provenance(creation_time(attrs), str(attrs[ATTR]["versions"]["rotorpipe"]), versions()["rotorpipe"])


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
    with output_lock(output):
        group = open_store(path, mode="r+")
        require_verified(path, f"rotorpipe run STUDY.yaml --out {output}")  # nothing from a damaged store
        study = study or study_from_canonical(stored_study(group), output)
        require_identity(group, study, where=path,
                         remedy="pass a study file that describes the store's computation")
        manifest = write_report(group, study, output)
        record_study(group, study)  # only once the report is complete
    return manifest
