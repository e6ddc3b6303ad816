"""``rotorpipe run``: prepare the store, run the study's stages (:mod:`pipeline.stages.registry`), then the report."""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rotorkernel import DIVERGED, sweep
from rotorkernel.warmup import compile_kernels

from ..errors import UserError
from ..execute.cluster import Connection, connect
from ..execute.interrupts import DeferredInterrupts
from ..execute.progress import stage_display
from ..execute.stages import run_stage
from ..plan.sweep import plan
from ..report.write import write_report
from ..stages.registry import segment_flags, study_stages
from ..store.layout import create_store, open_store, record_study, require_study_store, store_path
from ..store.lock import output_lock
from ..store.repair import repaired_store
from ..study.study import Study
from .estimate import stages_estimate
from .summary import RunSummary

__all__ = ["RunOptions", "RunSummary", "run_study"]

#: Revolutions of the calibration run that times the kernel for the plan's estimate.
CALIBRATION_REVS = 20


@dataclass(frozen=True)
class RunOptions:
    """Command-line choices of ``run`` (none of them changes a computed number)."""

    out: Path
    workers: int | None = None
    scheduler: str | None = None
    scheduler_file: str | None = None
    overwrite: bool = False


def check_output(out: Path, flag: str = "--out") -> list[Path]:
    """Refuse an output directory that cannot be written, before any work is done.

    Returns the directories it had to create (innermost first), so a run refused
    later can remove them again.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"output {str(out)!r} is a file: it must be a directory (choose another {flag})")
    created = [d for d in (out, *out.parents) if not d.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-test-"):
            pass
    except OSError as exc:
        remove_empty(created)
        raise UserError(f"output {str(out)!r} cannot be written ({exc.strerror or exc}); "
                        f"choose another {flag}") from None
    return created


def remove_empty(dirs: list[Path]) -> None:
    """Remove each directory of ``dirs`` (innermost first) that is empty; leave the rest."""
    for d in dirs:
        with contextlib.suppress(OSError):
            d.rmdir()


def calibrate_ns_per_step(study: Study) -> float:
    """Time the scalar kernel on a short run; ns per RK4 step.

    First every kernel of the study's exponents that numba's cache lacks is compiled into it, in
    parallel processes on this machine's cores (:func:`rotorkernel.warmup.compile_kernels`), so
    that no worker compiles one; then this process loads the sweep's.
    """
    compile_kernels(study.p, processes=len(os.sched_getaffinity(0)), params=study.model.params)
    n = study.numerics.steps_per_rev
    u0 = np.array(study.initial_state)
    s = study.s[len(study.s) // 2]
    times = []
    for p in study.p:
        sweep(u0, [s], study.zeta0[0], p, study.model.params, steps_per_rev=n, transient_revs=1, record_revs=1)
        t0 = time.perf_counter()
        sweep(u0, [s], study.zeta0[0], p, study.model.params, steps_per_rev=n, transient_revs=CALIBRATION_REVS,
              record_revs=1, lyapunov=False)
        times.append((time.perf_counter() - t0) / ((CALIBRATION_REVS + 1) * n) * 1e9)
    return float(np.median(times))


def run_study(study: Study, opts: RunOptions, console=None) -> RunSummary:
    """Compute whatever the store lacks (every stage of the study), then write the report.

    A new store is created only once the cluster answers, so a refused run (a
    scheduler that does not answer, say) leaves nothing behind.
    """
    t_start = time.perf_counter()
    # absolute: the store path is sent to workers, whose working directory may differ from ours
    out = Path(opts.out).absolute()
    created = check_output(out)
    try:
        with output_lock(out):
            return _run_locked(study, opts, out, console, t_start)
    except (UserError, KeyboardInterrupt):
        remove_empty(created)  # only what a refused or interrupted run left empty
        raise


def _run_locked(study: Study, opts: RunOptions, out: Path, console, t_start: float) -> RunSummary:
    the_plan = plan(study)
    stages = study_stages(study)
    path = store_path(out)
    fresh = opts.overwrite or not path.exists()
    first = None
    if not fresh:
        require_study_store(path, study)  # refuses a store made for another study
        repair = repaired_store(path, study, the_plan, segment_flags(stages))
        if repair is not None and console is not None:
            console.print(repair.describe(), soft_wrap=True, highlight=False, markup=False)
        first = stages[0].pending(study, path)
    stats: dict[str, object] = {}
    if fresh or first or any(stage.pending(study, path) for stage in stages[1:]):
        with connect(study, workers=opts.workers, scheduler=opts.scheduler,
                     scheduler_file=opts.scheduler_file) as conn:
            # compiles the kernels here (filling numba's cache) before any task reaches a worker,
            # and only once the cluster answers, so a refusal never waits for a compilation
            ns = calibrate_ns_per_step(study)
            if fresh:
                with DeferredInterrupts() as creating:  # never leave a half-replaced store
                    create_store(path, study, the_plan)
                creating.raise_if_received()
            first, stats = run_stages(study, stages, conn, path, ns, console)
    group = open_store(path, mode="r+")
    manifest = write_report(group, study, out)
    record_study(group, study)  # the settings of the report just written, for `rotorpipe report`
    diverged = int(np.sum(np.asarray(group["status"][...]) == DIVERGED))
    return RunSummary(path, manifest, first.n_pending, first.n_total - first.n_pending,
                      total_seconds=time.perf_counter() - t_start, diverged=diverged, **({"stats": None} | stats))


def remaining_estimate(study: Study, stages, pendings, ns_per_step: float, workers: int) -> str:
    """What is left of a run once the cluster answers and the kernels are compiled: the workers'
    first task, each stage's pending tasks (the detail trajectories among them) and the report."""
    seconds = {stage.name: stage.seconds(study, p, ns_per_step, workers) for stage, p in zip(stages, pendings)}
    return stages_estimate(study, seconds, ns_per_step=ns_per_step, cached=True).text(first=2)


def run_stages(study: Study, stages, conn: Connection, path: Path, ns_per_step: float, console):
    """Run each stage's pending tasks, in order, each once those before it are stored.

    Returns the first stage's pending work as found (what the summary counts) and the statistics
    of every stage, by the summary field each fills.
    """
    pendings = [stage.pending(study, path) for stage in stages]
    estimate = remaining_estimate(study, stages, pendings, ns_per_step, conn.workers)
    stats = {}
    for k, stage in enumerate(stages):
        pending = pendings[k] if k == 0 else stage.pending(study, path)  # what it needs is stored now
        stage = stage.for_workers(conn.workers) if hasattr(stage, "for_workers") else stage  # the sweep's batch
        with stage_display(stage, console, pending, conn, estimate) as display:
            stats[stage.summary] = run_stage(conn.client, path, study, stage, pending, display.advance,
                                             conn.requested)
    return pendings[0], stats
