"""``rotorpipe run``: prepare the store, execute the pending chains, then detail and report stages."""

from __future__ import annotations

import contextlib
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rotorkernel import DIVERGED, sweep
from rotorkernel.integrate import LYAPUNOV_WARMUP_REVS

from ..plan.census import census_steps
from ..stages.census import CensusStats, census_pending, run_census
from ..stages.chain import pending_chains
from ..execute.cluster import Connection, connect
from ..stages.detail import compute_details
from ..errors import UserError
from .estimate import study_estimate
from ..execute.chains import RunStats, execute
from ..execute.interrupts import DeferredInterrupts
from ..store.lock import output_lock
from ..plan.sweep import plan
from ..execute.progress import SweepProgress
from ..store.repair import repaired_store
from ..report.write import write_report
from ..store.layout import create_store, open_store, record_study, require_study_store, store_path
from ..study.study import Study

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


@dataclass(frozen=True)
class RunSummary:
    """What a run did: segments computed and skipped, execution statistics, where things are."""

    store: Path
    manifest: Path
    computed: int
    skipped: int
    stats: RunStats | None
    total_seconds: float
    diverged: int
    census: CensusStats | None = None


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
    """Time the kernel (compiling it first, in this process) on a short run; ns per RK4 step."""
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


def estimated_seconds(study: Study, steps: int, ns_per_step: float, workers: int) -> float:
    """Wall-time estimate of ``steps`` sweep steps: the Lyapunov companion included, perfect scaling."""
    n = study.numerics
    companion = (n.record_revs + min(LYAPUNOV_WARMUP_REVS, n.transient_revs)) if n.lyapunov else 0
    factor = 1.0 + companion / (n.transient_revs + n.record_revs)
    return steps * factor * ns_per_step * 1e-9 / max(workers, 1)


def run_study(study: Study, opts: RunOptions, console=None) -> RunSummary:
    """Compute whatever the store lacks, then write the detail trajectories and the report.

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
    path = store_path(out)
    fresh = opts.overwrite or not path.exists()
    chains = None
    if not fresh:
        require_study_store(path, study)  # refuses a store made for another study
        repair = repaired_store(path, study, the_plan)
        if repair is not None and console is not None:
            console.print(repair.describe(), soft_wrap=True, highlight=False, markup=False)
        chains = pending_chains(open_store(path, mode="r"), the_plan)
    n_total = len(the_plan.tasks)
    n_pending = 0
    stats = census = None
    if chains is None or chains or census_pending(path, study):
        with connect(study, workers=opts.workers, scheduler=opts.scheduler,
                     scheduler_file=opts.scheduler_file) as conn:
            # compiles the kernels here (filling numba's cache) before any task reaches a worker,
            # and only once the cluster answers, so a refusal never waits for a compilation
            ns = calibrate_ns_per_step(study)
            if fresh:
                with DeferredInterrupts() as creating:  # never leave a half-replaced store
                    create_store(path, study, the_plan)
                creating.raise_if_received()
                chains = pending_chains(open_store(path, mode="r"), the_plan)
            n_pending = sum(len(tasks) for tasks, _ in chains)
            if chains:
                stats = _execute_with_progress(study, conn, path, chains, n_pending, n_total, ns, console)
            if study.census is not None:
                census = run_census(conn.client, path, study, console)
    group = open_store(path, mode="r+")
    compute_details(group, study)
    manifest = write_report(group, study, out)
    record_study(group, study)  # the settings of the report just written, for `rotorpipe report`
    diverged = int(np.sum(np.asarray(group["status"][...]) == DIVERGED))
    return RunSummary(path, manifest, n_pending, n_total - n_pending, stats,
                      time.perf_counter() - t_start, diverged, census)


def remaining_estimate(study: Study, chains, ns_per_step: float, workers: int, census: bool) -> str:
    """What is left of a run once the cluster answers and the kernels are compiled: the workers'
    first task, the pending ``chains`` (no chain shorter than its own time), the census (if
    ``census``), the detail trajectories and the report."""
    steps = sum(t.steps for tasks, _ in chains for t in tasks)
    longest = max((estimated_seconds(study, sum(t.steps for t in tasks), ns_per_step, 1) for tasks, _ in chains),
                  default=0.0)
    sweep_s = max(estimated_seconds(study, steps, ns_per_step, workers), longest)
    census_s = estimated_seconds(study, census_steps(study, study.census), ns_per_step, workers) if census else 0.0
    whole = study_estimate(study, sweep=sweep_s, census=census_s, ns_per_step=ns_per_step, cached=True)
    return whole.text(first=2)


def _execute_with_progress(study: Study, conn: Connection, path: Path, chains, n_pending: int,
                           n_total: int, ns_per_step: float, console) -> RunStats:
    estimate = remaining_estimate(study, chains, ns_per_step, conn.workers, census_pending(path, study))
    with SweepProgress(console, n_pending, n_total, conn, estimate) as progress:
        return execute(conn, path, chains, progress.advance)

