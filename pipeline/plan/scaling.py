"""How far a study scales: a list-scheduling simulation of its chains.

Continuation makes each cell a sequential chain of tasks (segment k starts
from segment k-1's final state), so a study never keeps more workers busy than
it has chains: a finer s-grid makes the chains longer, not more numerous.
Independent tasks (ensemble starts, say) are chains of length one.

The simulation schedules the way :func:`pipeline.execute.stages.run_tasks` does:
a task becomes ready when its predecessor finishes, and an idle worker takes
the ready task of highest priority: the one whose chain has the most tasks
left, the earlier chain first among equals (so the longest chains go first, and
chains of equal length take their k-th step before any takes its (k+1)-th). Task costs are estimates in seconds (from the
calibrated kernel speed); transfers, scheduler overhead and worker start-up
are not modelled, so the prediction is a lower bound on a real run's sweep time.

All functions are pure: chains in, numbers out.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .sweep import Plan, SegmentTask

#: Chains of task costs in seconds, in submission order.
Chains = Sequence[Sequence[float]]
#: Relative tolerance for "the wall time has reached the critical path" (float sums of costs).
CRITICAL_PATH_RTOL = 1e-9


@dataclass(frozen=True)
class ScalingPrediction:
    """What a study can do with ``workers`` workers (seconds of estimated kernel time).

    wall_seconds : predicted wall time of the sweep on ``workers`` workers.
    critical_path_seconds : the longest chain's time: no worker count gets below it.
    work_seconds : all tasks' time summed (the wall time on one worker).
    useful_workers : the fewest workers that reach the critical path; more never help.
    chains : chains with at least one task of positive cost.
    """

    workers: int
    wall_seconds: float
    critical_path_seconds: float
    work_seconds: float
    useful_workers: int
    chains: int

    @property
    def speedup(self) -> float:
        """Work / wall time: how many workers' worth of time the run keeps busy."""
        return self.work_seconds / self.wall_seconds if self.wall_seconds > 0 else 1.0


def _busy_chains(chains: Chains) -> list[tuple[float, ...]]:
    out = []
    for k, chain in enumerate(chains):
        costs = tuple(float(c) for c in chain)
        if any(c < 0 for c in costs):
            raise ValueError(f"chain {k} has a negative task cost: {min(costs)}")
        if sum(costs) > 0:
            out.append(costs)
    return out


def critical_path_seconds(chains: Chains) -> float:
    """The longest chain's time (sum of its task costs); 0 for no chains."""
    return max((float(sum(c)) for c in chains), default=0.0)


def work_seconds(chains: Chains) -> float:
    """All task costs summed: the wall time on one worker."""
    return float(sum(sum(c) for c in chains))


def predicted_wall_seconds(chains: Chains, workers: int) -> float:
    """Makespan of list-scheduling ``chains`` on ``workers`` identical workers (see the module docstring)."""
    if workers < 1:
        raise ValueError(f"workers = {workers}: must be >= 1")
    busy = _busy_chains(chains)
    # a ready task's rank: the tasks its chain has left (most first), then its chain's position
    ready = [(-len(busy[k]), k) for k in range(len(busy))]
    heapq.heapify(ready)
    position = [0] * len(busy)
    running: list[tuple[float, int]] = []  # (finish time, chain)
    idle, now = workers, 0.0
    while ready or running:
        while idle and ready:
            _, k = heapq.heappop(ready)
            heapq.heappush(running, (now + busy[k][position[k]], k))
            idle -= 1
        now, k = heapq.heappop(running)
        idle += 1
        position[k] += 1
        if position[k] < len(busy[k]):
            heapq.heappush(ready, (position[k] - len(busy[k]), k))
    return now


def useful_workers(chains: Chains) -> int:
    """The fewest workers whose predicted wall time is the critical path (at most the chain count).

    With as many workers as chains, every chain runs on its own worker from the
    start, so the wall time is the critical path; the count is found by
    bisection below that.
    """
    busy = _busy_chains(chains)
    if not busy:
        return 1
    target = critical_path_seconds(busy) * (1 + CRITICAL_PATH_RTOL)
    lo, hi = 1, len(busy)
    while lo < hi:
        mid = (lo + hi) // 2
        if predicted_wall_seconds(busy, mid) <= target:
            hi = mid
        else:
            lo = mid + 1
    return lo


def scaling_prediction(chains: Chains, workers: int) -> ScalingPrediction:
    """Wall time on ``workers`` workers, critical path, work and the largest useful worker count."""
    busy = _busy_chains(chains)
    return ScalingPrediction(workers, predicted_wall_seconds(busy, workers), critical_path_seconds(busy),
                             work_seconds(busy), useful_workers(busy), len(busy))


def plan_chain_costs(the_plan: Plan, task_seconds: Callable[[SegmentTask], float]) -> tuple[tuple[float, ...], ...]:
    """The plan's chains as task costs, ``task_seconds(task)`` each, in submission order."""
    return tuple(tuple(task_seconds(t) for t in chain) for chain in the_plan.chains)


def with_independent_tasks(chains: Chains, count: int, seconds: float) -> tuple[tuple[float, ...], ...]:
    """``chains`` followed (in submission order) by ``count`` independent tasks of ``seconds`` each."""
    if count < 0:
        raise ValueError(f"count = {count}: must be >= 0")
    return tuple(tuple(c) for c in chains) + ((float(seconds),),) * count
