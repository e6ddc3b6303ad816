"""Chains and resume: where each segment of a cell's chain starts, and what is left to compute.

A cell's segments form a chain: segment k starts from the end of segment k-1.
The one rule (:func:`continuation_after`), the same the kernel applies between
the points of one segment: after a point that really diverged (at every step
count of refinement) the chain goes on from that point's start state, the last
good state (``numerics.after_divergence = continue``; the next point is flagged
continued), or from the study's initial state (``initial``; flagged restarted);
otherwise it continues from the point's final state. A task hands its successor a
:class:`SegmentResult` whose ``end`` is that continuation; a resumed run reads
it back from the store (:func:`stored_continuation`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import zarr

from rotorkernel.status import DIVERGED

from ..plan.sweep import Plan, SegmentTask
from ..store.layout import done_mask
from ..study.schema import Numerics


@dataclass(frozen=True)
class Continuation:
    """The state a segment starts from, and whether the point before it diverged.

    follows_divergence : the first point is flagged (continued or restarted,
        after ``numerics.after_divergence``).
    """

    state: tuple[float, ...]
    follows_divergence: bool = False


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


def _state(u) -> tuple[float, ...]:
    return tuple(float(x) for x in u)


def continuation_after(numerics: Numerics, restart_state: tuple[float, ...], status: int, start_state,
                       final_state) -> Continuation:
    """Where a chain continues after a point that ended with ``status`` (its start and final states).

    After a divergence the next point starts, flagged, from the diverged point's
    start state (``after_divergence = "continue"``) or from ``restart_state``
    (``"initial"``); otherwise it continues from the final state.
    """
    if int(status) != DIVERGED:
        return Continuation(_state(final_state), False)
    if numerics.after_divergence == "continue":
        return Continuation(_state(start_state), True)
    return Continuation(restart_state, True)


def stored_continuation(group: zarr.Group, task: SegmentTask) -> Continuation:
    """Where ``task`` starts, from the stored end of the previous segment of its chain."""
    if task.segment.start == 0:
        return Continuation(task.restart_state, False)
    iz, ip, last = task.cell.iz, task.cell.ip, task.segment.start - 1
    return continuation_after(task.numerics, task.restart_state, group["status"][iz, ip, last],
                              np.asarray(group["start_state"][iz, ip, last]),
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
