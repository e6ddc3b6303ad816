"""``rotorpipe audit``: are the labels of a store converged in the step and the transient?

The audit recomputes a set of stored points, each from its stored
``start_state``, twice:

- *fine step*: at twice the steps per revolution the point used (refinement
  still applies above that, up to ``max(max_steps_per_rev, 2n)``);
- *long transient*: the study's numerics with ``transient_revs`` doubled;

classifies both with the study's ``classify`` settings and compares labels and
periods with the stored ones. A point agrees when all three labels (with their
periods) are equal. The default set (:func:`boundary_points`) is every point
next to a label change within its cell: the boundaries Table 1 is made of.

Work goes through dask like ``run``: :class:`AuditStage` is a stage of the protocol
(:mod:`pipeline.stages.base`) with one task (:func:`audit_group`, a plain function) per cell,
run by the same executor loop (:func:`pipeline.execute.stages.run_stage`). No study schedules it
in ``run``'s stages (it is not in ``STAGES``): ``rotorpipe audit``, and a report whose study sets
``report.audit``, run it, after the store has been labelled.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr

from rotorkernel import DIVERGED, NOT_RUN, ModelParams
from rotorkernel.classify import ClassifySettings, classify_section, label_text
from rotorkernel.status import CONTINUED, RESTARTED

from ..store.layout import open_store
from .base import Pending, PlanRows, Task
from .chain import Continuation
from ..study.schema import Numerics
from ..study.study import Study
from .sweep import sweep_points


@dataclass(frozen=True)
class AuditTask:
    """The points of one cell to audit: their s, stored start states, flags and stored numerics."""

    zeta0: float
    p: float
    s: tuple[float, ...]
    starts: tuple[tuple[float, ...], ...]
    follows_divergence: tuple[bool, ...]
    steps_used: tuple[int, ...]
    labels: tuple[str, ...]
    model: ModelParams
    numerics: Numerics
    classify: ClassifySettings
    restart_state: tuple[float, ...]


@dataclass(frozen=True)
class AuditPoint:
    """One audited point: the stored label and the labels of the two recomputations."""

    zeta0: float
    p: float
    s: float
    label: str
    label_fine_step: str
    label_long_transient: str

    @property
    def agree(self) -> bool:
        """The three labels (periods included) are equal."""
        return self.label == self.label_fine_step == self.label_long_transient

    def as_json(self) -> dict:
        return {"zeta0": self.zeta0, "p": self.p, "s": self.s, "label": self.label,
                "label_fine_step": self.label_fine_step, "label_long_transient": self.label_long_transient,
                "agree": self.agree}


@dataclass(frozen=True)
class AuditResult:
    """The audited points and their agreement (None when there were none)."""

    points: tuple[AuditPoint, ...]

    @property
    def agreement(self) -> float | None:
        """Fraction of audited points whose three labels agree."""
        if not self.points:
            return None
        return sum(pt.agree for pt in self.points) / len(self.points)

    @property
    def moved(self) -> tuple[AuditPoint, ...]:
        """The points whose label changed under a finer step or a longer transient."""
        return tuple(pt for pt in self.points if not pt.agree)

    def summary(self) -> str:
        """One line: how many points were audited and how many agree."""
        if not self.points:
            return "audit: no label changes in any cell, nothing to audit"
        return (f"audit: {len(self.points)} points next to label changes, {len(self.points) - len(self.moved)} "
                f"agree (agreement {self.agreement:.3f}); {len(self.moved)} moved")


def boundary_points(code: np.ndarray, period: np.ndarray, status: np.ndarray) -> list[int]:
    """Indices (along s) of every point next to a label change within one cell (both sides).

    A label change is a change of (label, period) between neighbouring computed points.
    """
    out: set[int] = set()
    for i in range(len(code) - 1):
        if NOT_RUN in (status[i], status[i + 1]):
            continue
        if (code[i], period[i]) != (code[i + 1], period[i + 1]):
            out.update((i, i + 1))
    return sorted(out)


def _label(numerics: Numerics, task: AuditTask, k: int) -> str:
    start = Continuation(task.starts[k], task.follows_divergence[k])
    r = sweep_points(task.model, numerics, start, [task.s[k]], task.zeta0, task.p, task.restart_state)
    c = classify_section(r.section[0], float(r.lyapunov[0]), task.classify, diverged=r.status[0] == DIVERGED)
    return label_text(c.code, c.period)


def audit_group(task: AuditTask) -> list[AuditPoint]:
    """Recompute every point of ``task`` at a doubled step and with a doubled transient (a dask task)."""
    n = task.numerics
    longer = n.model_copy(update={"transient_revs": 2 * n.transient_revs})
    out = []
    for k, s in enumerate(task.s):
        fine_n = 2 * task.steps_used[k]
        fine = n.model_copy(update={"steps_per_rev": fine_n, "max_steps_per_rev": max(n.max_steps_per_rev, fine_n)})
        out.append(AuditPoint(task.zeta0, task.p, s, task.labels[k], _label(fine, task, k),
                              _label(longer, task, k)))
    return out


def audit_tasks(group: zarr.Group, study: Study) -> list[AuditTask]:
    """One :class:`AuditTask` per cell with label changes, from the store's labels and start states."""
    status = np.asarray(group["status"][...])
    code, period = np.asarray(group["label"][...]), np.asarray(group["period"][...])
    steps = np.asarray(group["steps_per_rev"][...])
    tasks = []
    for iz, z in enumerate(study.zeta0):
        for ip, p in enumerate(study.p):
            idx = boundary_points(code[iz, ip], period[iz, ip], status[iz, ip])
            if not idx:
                continue
            starts = np.asarray(group["start_state"][iz, ip])
            tasks.append(AuditTask(
                z, p, tuple(study.s[i] for i in idx),
                tuple(tuple(float(x) for x in starts[i]) for i in idx),
                tuple(int(status[iz, ip, i]) in (RESTARTED, CONTINUED) for i in idx),
                tuple(int(steps[iz, ip, i]) for i in idx),
                tuple(label_text(int(code[iz, ip, i]), int(period[iz, ip, i])) for i in idx),
                study.model.params, study.numerics, study.classify.settings, study.initial_state))
    return tasks


def audit_paths(out: Path | str) -> tuple[Path, Path]:
    """``audit.json`` and ``audit.md`` of an output directory."""
    return Path(out) / "audit.json", Path(out) / "audit.md"


class AuditStage:
    """The convergence audit as a stage: one :func:`audit_group` task per cell with label changes.

    It reads the store's labels and start states and writes nothing into the store (so it has no
    done flags and is computed whole each time); its statistics are the :class:`AuditResult`,
    which :mod:`pipeline.report.audit` writes as audit.json and audit.md.
    """

    name = "audit"
    needs = ("sweep",)
    uses: tuple[str, ...] = ()
    summary = "audit"
    display = "lines"
    segments = ()

    def applies(self, study) -> bool:
        """Whether the study's report runs it (``report.audit``); ``rotorpipe audit`` runs it always."""
        return bool(study.report.audit)

    def pending(self, study, store: Path) -> Pending:
        tasks = audit_tasks(open_store(store, mode="r"), study)
        return Pending(tasks, len(tasks), len(tasks))

    def tasks(self, study, store: Path, pending: Pending) -> list[Task]:
        return [Task(f"audit-{i}", audit_group, (t,), f"audit of zeta0 = {t.zeta0:g}, p = {t.p:g}")
                for i, t in enumerate(pending.work)]

    def seconds(self, study, pending: Pending, ns_per_step: float, workers: int) -> float:
        return 0.0  # not part of a run's estimate: no study schedules it in `run`

    def stats(self, results: list, wall_seconds: float, workers: int, requested: int) -> AuditResult:
        """The audit's points, in task order (cell by cell)."""
        return AuditResult(tuple(pt for points in results for pt in points))

    def plan_rows(self, study, ns_per_step: float, workers: int) -> PlanRows:
        return PlanRows((), (), 0.0)
