"""The audit's files: ``audit.json`` and ``audit.md``, and the ``rotorpipe audit`` command's stage.

``audit.json`` is ``{"points": [{"zeta0", "p", "s", "label", "label_fine_step",
"label_long_transient", "agree"}], "agreement": fraction}`` (sorted keys, no
timestamps; agreement is null when no point was audited). ``audit.md`` names
every point whose label moved, i.e. every Table 1 boundary that is not
converged in the step or the transient.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..execute.stages import run_stage
from ..stages.audit import AuditPoint, AuditResult, AuditStage, audit_paths
from rotorkernel.classify import label_text

from ..execute.cluster import connect
from ..errors import StoreError
from ..store.lock import output_lock
from .manifest import write_text
from ..store.layout import open_store, require_identity, store_path, stored_study
from ..study.study import Study, study_from_canonical


def audit_json(result: AuditResult) -> str:
    data = {"points": [pt.as_json() for pt in result.points], "agreement": result.agreement}
    return json.dumps(data, indent=2, sort_keys=True) + "\n"


def audit_markdown(study: Study, result: AuditResult) -> str:
    """The audit's page: what was done, the agreement, and every point that moved."""
    n = study.numerics
    lines = [f"# Convergence audit of study {study.name}", "",
             "Every point next to a label change within its cell was recomputed from its stored start state "
             f"at twice the steps per revolution it used, and separately with {2 * n.transient_revs} instead of "
             f"{n.transient_revs} transient revolutions, and classified with the study's settings.", "",
             result.summary() + ".", ""]
    if result.moved:
        lines += ["Boundaries that moved (the stored label is not converged):", "",
                  "| zeta0 | p | s | label | fine step | long transient |", "|---|---|---|---|---|---|"]
        lines += [f"| {pt.zeta0:g} | {pt.p:g} | {pt.s:g} | {pt.label} | {pt.label_fine_step} | "
                  f"{pt.label_long_transient} |" for pt in result.moved]
        lines.append("")
    return "\n".join(lines)


def read_audit(out: Path | str) -> AuditResult | None:
    """The audit a ``rotorpipe audit`` left in ``out`` (its audit.json), None when there is none."""
    js, md = audit_paths(out)
    if not (js.is_file() and md.is_file()):
        return None
    raw = json.loads(js.read_text(encoding="utf-8"))
    return AuditResult(tuple(AuditPoint(float(pt["zeta0"]), float(pt["p"]), float(pt["s"]), pt["label"],
                                        pt["label_fine_step"], pt["label_long_transient"])
                             for pt in raw["points"]))


def audit_is_current(result: AuditResult, study: Study, labels) -> bool:
    """Whether every audited point still has the label the audit recorded (``labels``: this report's)."""
    for pt in result.points:
        try:
            idx = study.zeta0.index(pt.zeta0), study.p.index(pt.p), study.s.index(pt.s)
        except ValueError:
            return False
        if label_text(int(labels.code[idx]), int(labels.period[idx])) != pt.label:
            return False
    return True


def audit_group_store(group, study: Study, conn) -> AuditResult:
    """Audit the boundary points of ``group`` on the connected cluster, through the executor's stage loop."""
    path = Path(group.store.root)
    stage = AuditStage()
    return run_stage(conn.client, path, study, stage, stage.pending(study, path), lambda _: None, conn.requested)


def write_audit(out: Path, study: Study, result: AuditResult) -> list[Path]:
    """Write audit.json and audit.md into ``out``; returns their paths."""
    js, md = audit_paths(out)
    return [write_text(js, audit_json(result)), write_text(md, audit_markdown(study, result))]


def audit_store(group, study: Study, out: Path, *, workers: int | None = None, scheduler: str | None = None,
                scheduler_file: str | None = None) -> tuple[AuditResult, list[Path]]:
    """Connect to the cluster the options ask for, audit ``group`` and write the files into ``out``."""
    with connect(study, workers=workers, scheduler=scheduler, scheduler_file=scheduler_file) as conn:
        result = audit_group_store(group, study, conn)
    return result, write_audit(out, study, result)


def audit_study(study: Study | None, output: Path | str, *, workers: int | None = None,
                scheduler: str | None = None, scheduler_file: str | None = None) -> AuditResult:
    """``rotorpipe audit``: the labelled store of ``output`` (made for ``study``, if given) is audited.

    The labels are the ones the last report wrote; the output lock is held
    throughout. The audit files are written, not added to the manifest (the
    next ``report`` shows them on its page and lists them).
    """
    output = Path(output)
    path = store_path(output)
    open_store(path, mode="r")
    with output_lock(output):
        group = open_store(path, mode="r")
        study = study or study_from_canonical(stored_study(group), output)
        require_identity(group, study, where=path, remedy="pass the study file the store was made with")
        if "label" not in group:
            raise StoreError(f"{path} has no labels yet; run `rotorpipe report {output}` first")
        result, _ = audit_store(group, study, output, workers=workers, scheduler=scheduler,
                                scheduler_file=scheduler_file)
    return result
