"""The census stage of ``rotorpipe run``: its pending downward chains and ensemble tasks.

It runs after the upward chains are complete and stored. Each downward chain starts from the
stored upward final state at the top s (or resumes from the last stored downward segment); each
ensemble task waits for the downward task that covers its segment, if that one is pending, and
reads every record it needs from the store. Done flags make the stage resumable like the sweep.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr

from ..plan.census import CensusPlan, DownTask, EnsembleTask, census_plan, census_steps
from ..store.census import CENSUS_SEGMENTS, GROUP, census_group
from .base import After, Pending, PlanRows, Task
from .census_tasks import EnsembleResult, census_context, run_down_segment, run_ensemble_segment
from .chain import Continuation, continuation_after
from .sweep import estimated_seconds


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


def census_pending(path: Path, study) -> bool:
    """Whether the store at ``path`` (if any) lacks part of the census of ``study``."""
    if study.census is None or not Path(path).exists():
        return False
    cp = census_plan(study, study.census)
    return bool(pending_down(path, study, cp) or pending_ensembles(path, cp))


class CensusStage:
    """The census: per cell a coast-down chain and one ensemble task per segment (docs/census.md).

    An ensemble task waits for the downward task that covers its segment, if that one is pending,
    and reads every record it needs from the store.
    """

    name = "census"
    needs = ("sweep",)
    uses: tuple[str, ...] = ()
    summary = "census"
    display = "lines"
    segments = CENSUS_SEGMENTS

    def applies(self, study) -> bool:
        return study.census is not None

    def pending(self, study, store: Path) -> Pending:
        cp = census_plan(study, study.census)
        downs, ensembles = pending_down(store, study, cp), pending_ensembles(store, cp)
        return Pending((downs, ensembles), sum(len(t) for t, _ in downs) + len(ensembles), cp.n_tasks)

    def tasks(self, study, store: Path, pending: Pending) -> list[Task]:
        downs, ensembles = pending.work
        ctx = census_context(study)
        out, covering = [], {}
        for tasks, start in downs:
            prev: object = start
            for task in tasks:
                out.append(Task(f"down-{task.name}", run_down_segment, (str(store), ctx, task, prev), _what(task)))
                prev = covering[(task.cell, task.segment.index)] = After(out[-1].key)
        for task in ensembles:
            after = covering.get((task.cell, task.segment.index))
            out.append(Task(f"ensemble-{task.name}", run_ensemble_segment,
                            (str(store), ctx, task) + (() if after is None else (after,)), _what(task)))
        return out

    def seconds(self, study, pending: Pending, ns_per_step: float, workers: int) -> float:
        """The whole census (any of it pending), perfectly scaled on ``workers``."""
        return estimated_seconds(study, census_steps(study, study.census), ns_per_step, workers) if pending else 0.0

    def stats(self, results: list, wall_seconds: float, workers: int, requested: int) -> CensusStats:
        ens = [r for r in results if isinstance(r, EnsembleResult)]
        return CensusStats(len(results) - len(ens), len(ens), wall_seconds,
                           sum(r.kernel_seconds for r in results), max((r.max_attractors for r in ens), default=0))


    def plan_rows(self, study, ns_per_step: float, workers: int) -> PlanRows:
        """Its tasks and RK4 steps, and its wall time perfectly scaled (orbit solves and continuations not counted)."""
        steps = census_steps(study, study.census)
        seconds = estimated_seconds(study, steps, ns_per_step, workers)
        work = (("census tasks", str(census_plan(study, study.census).n_tasks)),
                ("census RK4 steps", f"{steps:.4g} (down sweep and {study.census.ensemble_size} "
                                     "starts per point; orbit solves and continuations not counted)"),
                ("census wall time", f"{seconds:.0f} s on {workers} workers (perfect scaling; orbit solves and "
                                     "continuations not counted)"))
        return PlanRows(work, (), seconds)


def _what(task) -> str:
    return (f"{task.name} (zeta0 = {task.cell.zeta0:g}, p = {task.cell.p:g}, "
            f"s = {min(task.s):g} to {max(task.s):g})")
