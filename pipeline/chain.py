"""Chains and resume: where each segment of a cell's chain starts, and what is left to compute.

A cell's segments form a chain: segment k starts from the end of segment k-1.
The one rule (:func:`continuation_after`): after a point that diverged the
chain restarts from the study's initial state, flagged as restarted; otherwise
it continues from the point's final state. A task hands its successor a
:class:`SegmentResult` whose ``end`` is that continuation; a resumed run reads
it back from the store (:func:`stored_continuation`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import zarr

from rotorkernel.status import DIVERGED

from .plan import Plan, SegmentTask
from .store import done_mask


@dataclass(frozen=True)
class Continuation:
    """The state a segment starts from, and whether continuation was broken before it."""

    state: tuple[float, ...]
    restarted: bool = False


@dataclass(frozen=True)
class SegmentResult:
    """What a finished segment task reports back (its arrays are in the store).

    end : where the next segment of the chain starts.
    kernel_seconds : time spent inside the kernel.
    steps : RK4 steps integrated (requested; diverged points stop early).
    n_points : s-points of this segment.
    n_diverged : points of this segment that diverged.
    """

    name: str
    end: Continuation
    kernel_seconds: float
    steps: int
    n_points: int
    n_diverged: int


def continuation_after(restart_state: tuple[float, ...], status: int, final_state) -> Continuation:
    """Where a chain continues after a point that ended with ``status`` and ``final_state``.

    After a divergence the next point restarts from the study's initial state
    (flagged), otherwise it continues from the final state.
    """
    if int(status) == DIVERGED:
        return Continuation(restart_state, True)
    return Continuation(tuple(float(x) for x in final_state), False)


def stored_continuation(group: zarr.Group, task: SegmentTask) -> Continuation:
    """Where ``task`` starts, from the stored end of the previous segment of its chain."""
    if task.segment.start == 0:
        return Continuation(task.restart_state, False)
    iz, ip, last = task.cell.iz, task.cell.ip, task.segment.start - 1
    return continuation_after(task.restart_state, group["status"][iz, ip, last],
                              np.asarray(group["final_state"][iz, ip, last]))


def pending_chains(group: zarr.Group, the_plan: Plan) -> list[tuple[tuple[SegmentTask, ...], Continuation]]:
    """Each run of consecutive segments not done, with where its first segment starts.

    A resumed chain has one run (its segments from the first not done); a store
    repaired in the middle of a chain has a run for each withdrawn stretch, each
    starting from the stored end of the segment before it.
    """
    done = done_mask(group)
    out = []
    for chain in the_plan.chains:
        cell = chain[0].cell
        todo = [not done[cell.iz, cell.ip, t.segment.index] for t in chain]
        k = 0
        while k < len(chain):
            if not todo[k]:
                k += 1
                continue
            end = next((j for j in range(k, len(chain)) if not todo[j]), len(chain))
            out.append((chain[k:end], stored_continuation(group, chain[k])))
            k = end
    return out
