"""The census stage of ``rotorpipe run``: pending downward chains and ensemble tasks on dask.

It runs after the upward chains are complete and stored. Each downward chain starts from the
stored upward final state at the top s (or resumes from the last stored downward segment); each
ensemble task waits for the downward task that covers its segment, if that one is pending, and
reads every record it needs from the store. Done flags make the stage resumable like the sweep.
"""

from __future__ import annotations

import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr
from rich.console import Console

from ..plan.census import CensusPlan, DownTask, EnsembleTask, census_plan
from ..store.census import GROUP, census_group
from .census_tasks import CensusContext, EnsembleResult, census_context, run_down_segment, run_ensemble_segment
from .chain import Continuation, continuation_after

#: dask retries of a census task (as for the sweep's segment tasks).
TASK_RETRIES = 3


@dataclass(frozen=True)
class CensusStats:
    """What the census stage did: tasks run, wall and kernel seconds."""

    down_tasks: int
    ensemble_tasks: int
    wall_seconds: float
    kernel_seconds: float
    max_attractors: int


def _down_start(root, g, study, task: DownTask, first: bool) -> Continuation:
    iz, ip = task.cell.iz, task.cell.ip
    if first:
        top = len(study.s) - 1
        return continuation_after(study.numerics, study.initial_state, root["status"][iz, ip, top],
                                  np.asarray(root["start_state"][iz, ip, top]),
                                  np.asarray(root["final_state"][iz, ip, top]))
    above = task.segment.stop  # lowest point of the segment above, the last one the chain computed
    return continuation_after(study.numerics, study.initial_state, g["down_status"][iz, ip, above],
                              np.asarray(g["down_start_state"][iz, ip, above]),
                              np.asarray(g["down_final_state"][iz, ip, above]))


def pending_down(path: Path, study, cp: CensusPlan) -> list[tuple[tuple[DownTask, ...], Continuation]]:
    """Per cell, its downward tasks from the first one not done, with where that one starts."""
    root = zarr.open_group(str(path), mode="r", zarr_format=3)
    g = root[GROUP]
    done = np.asarray(g["down_done"][...]).astype(bool)
    out = []
    for chain in cp.down_chains:
        todo = [k for k, t in enumerate(chain) if not done[t.cell.iz, t.cell.ip, t.segment.index]]
        if todo:
            out.append((chain[todo[0]:], _down_start(root, g, study, chain[todo[0]], todo[0] == 0)))
    return out


def pending_ensembles(path: Path, cp: CensusPlan) -> list[EnsembleTask]:
    done = np.asarray(census_group(path)["ensemble_done"][...]).astype(bool)
    return [t for tasks in cp.ensembles for t in tasks if not done[t.cell.iz, t.cell.ip, t.segment.index]]


def submit_census(client, path: Path, ctx: CensusContext, downs, ensembles) -> tuple[list, list]:
    """Submit the pending downward chains and ensemble tasks; returns (down futures, ensemble futures)."""
    token = uuid.uuid4().hex[:8]
    covering = {}
    down_futures = []
    for tasks, start in downs:
        prev: object = start
        for task in tasks:
            prev = client.submit(run_down_segment, str(path), ctx, task, prev, key=f"down-{task.name}-{token}",
                                 retries=TASK_RETRIES, pure=False)
            covering[(task.cell, task.segment.index)] = prev
            down_futures.append(prev)
    ens_futures = []
    for task in ensembles:
        after = covering.get((task.cell, task.segment.index))
        deps = () if after is None else (after,)
        ens_futures.append(client.submit(run_ensemble_segment, str(path), ctx, task, *deps,
                                         key=f"ensemble-{task.name}-{token}", retries=TASK_RETRIES, pure=False))
    return down_futures, ens_futures


def census_pending(path: Path, study) -> bool:
    """Whether the store at ``path`` (if any) lacks part of the census of ``study``."""
    if study.census is None or not Path(path).exists():
        return False
    cp = census_plan(study, study.census)
    return bool(pending_down(path, study, cp) or pending_ensembles(path, cp))


def run_census(client, path: Path, study, console=None) -> CensusStats:
    """Run whatever the census of ``study`` (which has one) still lacks in the store at ``path``."""
    census = study.census
    from distributed import as_completed

    cp = census_plan(study, census)
    ctx = census_context(study)
    downs, ensembles = pending_down(path, study, cp), pending_ensembles(path, cp)
    t0 = time.perf_counter()
    down_f, ens_f = submit_census(client, path, ctx, downs, ensembles)
    futures = down_f + ens_f
    results = []
    total = cp.n_tasks
    done = total - len(futures)
    console = console or Console(stderr=True)
    if futures:
        console.print(f"census: {len(futures)} of {total} tasks to compute ({done} already stored)")
    try:
        for fut in as_completed(futures):
            results.append(fut.result())
            console.print(f"census: {done + len(results)}/{total} tasks ({results[-1].name}, "
                          f"{results[-1].kernel_seconds:.1f} s)")
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    ens = [r for r in results if isinstance(r, EnsembleResult)]
    return CensusStats(len(down_f), len(ens_f), time.perf_counter() - t0,
                       sum(r.kernel_seconds for r in results), max((r.max_attractors for r in ens), default=0))
