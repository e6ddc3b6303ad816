"""The list-scheduling model of pipeline.plan.scaling: hand-computed schedules and the bounds any schedule obeys."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import SMOKE
from pipeline.plan.sweep import plan
from pipeline.plan.scaling import (critical_path_seconds, plan_chain_costs, predicted_wall_seconds, scaling_prediction,
                              useful_workers, with_independent_tasks, work_seconds)
from pipeline.study.study import load_study

#: (chains, workers, wall, critical path, useful workers), each schedule worked out by hand.
CASES = [
    ([[1.0, 2.0, 3.0]], 1, 6.0, 6.0, 1),                       # one chain: never faster than its sum
    ([[1.0, 2.0, 3.0]], 4, 6.0, 6.0, 1),
    ([[1.0, 1.0], [1.0, 1.0]], 1, 4.0, 2.0, 2),
    ([[1.0, 1.0], [1.0, 1.0]], 2, 2.0, 2.0, 2),
    ([[1.0], [1.0], [1.0]], 2, 2.0, 1.0, 3),                   # independent tasks: ceil(3 / 2) rounds
    ([[3.0], [1.0], [1.0], [1.0]], 2, 3.0, 3.0, 2),            # the long chain first: the short ones fill in
    ([[1.0], [1.0], [1.0], [3.0]], 2, 4.0, 3.0, 4),            # plan order, not longest first
    ([[1.0], [1.0, 1.0, 1.0]], 2, 3.0, 3.0, 2),                # the chain with the most tasks left first
    ([[1.0], [1.0], [1.0, 1.0, 1.0]], 2, 3.0, 3.0, 2),        # ... so the single tasks fill in beside it
    ([[1.0], [1.0], [1.0], [3.0]], 3, 4.0, 3.0, 4),
    ([[2.0, 2.0], [1.0]], 2, 4.0, 4.0, 2),                     # a worker idles while the chain's next task waits
    ([[2.0, 2.0], [1.0]], 1, 5.0, 4.0, 2),
    ([[0.0, 0.0], [1.0]], 3, 1.0, 1.0, 1),                     # zero-cost chains need no worker
    ([], 2, 0.0, 0.0, 1),
]


@pytest.mark.parametrize(("chains", "workers", "wall", "critical", "useful"), CASES)
def test_hand_computed_schedules(chains, workers, wall, critical, useful):
    assert predicted_wall_seconds(chains, workers) == pytest.approx(wall)
    assert critical_path_seconds(chains) == pytest.approx(critical)
    assert useful_workers(chains) == useful
    pred = scaling_prediction(chains, workers)
    assert (pred.wall_seconds, pred.critical_path_seconds, pred.useful_workers) == pytest.approx((wall, critical, useful))
    assert pred.work_seconds == pytest.approx(work_seconds(chains))


def test_paper_shape_scales_to_its_chain_count_and_no_further():
    """20 equal chains of 12 tasks: 20 workers reach the critical path; on 19 every chain takes its
    k-th step before any takes its (k+1)-th (the most tasks left first), so the 240 tasks take
    ceil(240 / 19) = 13 rounds (a chain run ahead would leave the last one a second round of 12)."""
    chains = [[1.0] * 12 for _ in range(20)]
    assert useful_workers(chains) == 20
    assert predicted_wall_seconds(chains, 20) == pytest.approx(12.0)
    assert predicted_wall_seconds(chains, 1024) == pytest.approx(12.0)
    assert predicted_wall_seconds(chains, 19) == pytest.approx(13.0)
    assert predicted_wall_seconds(chains, 10) == pytest.approx(24.0)
    assert predicted_wall_seconds(chains, 1) == pytest.approx(240.0)


def test_independent_tasks_extend_the_useful_worker_count():
    """Two chains of 4 plus 8 independent unit tasks: work 16, critical path 4, so 4 workers suffice."""
    chains = with_independent_tasks([[1.0] * 4, [1.0] * 4], 8, 1.0)
    assert len(chains) == 10 and work_seconds(chains) == pytest.approx(16.0)
    assert predicted_wall_seconds(chains, 4) == pytest.approx(4.0)
    assert predicted_wall_seconds(chains, 3) == pytest.approx(6.0)
    assert useful_workers(chains) == 4


@pytest.mark.parametrize("seed", range(6))
def test_random_studies_obey_the_list_scheduling_bounds(seed):
    """max(critical path, work / w) <= wall <= work / w + (1 - 1/w) critical path (Graham's bound)."""
    rng = np.random.default_rng(seed)
    chains = [list(rng.uniform(0.1, 2.0, size=rng.integers(1, 15))) for _ in range(rng.integers(1, 40))]
    cp, work = critical_path_seconds(chains), work_seconds(chains)
    for w in (1, 2, 3, 5, 8, 13, 40, 100):
        wall = predicted_wall_seconds(chains, w)
        assert wall >= max(cp, work / w) * (1 - 1e-12), (w, wall)
        assert wall <= (work / w + (1 - 1 / w) * cp) * (1 + 1e-12), (w, wall)
    assert predicted_wall_seconds(chains, 1) == pytest.approx(work)
    assert predicted_wall_seconds(chains, useful_workers(chains)) == pytest.approx(cp)
    if useful_workers(chains) > 1:
        assert predicted_wall_seconds(chains, useful_workers(chains) - 1) > cp * (1 + 1e-9)


def test_plan_chain_costs_follow_the_plan():
    """The smoke study: 2 chains of 4 segments (4, 4, 4, 3 s-points); cost proportional to steps."""
    the_plan = plan(load_study(SMOKE))
    costs = plan_chain_costs(the_plan, lambda task: task.steps * 1e-6)
    per_point = the_plan.chains[0][0].numerics.steps_per_point * 1e-6
    assert costs == ((4 * per_point, 4 * per_point, 4 * per_point, 3 * per_point),) * 2


@pytest.mark.parametrize(("chains", "workers", "message"), [
    ([[1.0]], 0, "workers = 0: must be >= 1"),
    ([[1.0, -1.0]], 1, "chain 0 has a negative task cost: -1.0"),
])
def test_bad_input_is_refused_with_the_value(chains, workers, message):
    with pytest.raises(ValueError, match=message):
        predicted_wall_seconds(chains, workers)
