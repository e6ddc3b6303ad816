"""The refinement rule's transient checkpoints: an attempt must meet the tolerance there too.

The decision is recomputed from pieces: the checkpoint estimates are the end estimates of runs
chained by hand up to each checkpoint (a run's final state is the next one's start), so a rule that
skipped, misplaced or ignored a checkpoint would keep another level or report another error.
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorkernel import OK, ModelParams, ensemble, static_state, sweep
from rotorkernel.lane_sweep import sweep_lanes
from rotorkernel.refine import CHECK_EVERY, CHECK_FIRST

PARAMS = ModelParams()
#: From the static state at (zeta0 0.05, p 0.5, s 0.25) the transient leaves the wall: at 600 steps the
#: estimate is about 2e-5 at revolution 100 but 4e-6 at the end of a 300-revolution point (measured),
#: at 1200 steps 2.4e-6 and 1.1e-6. A tolerance of 1e-5 separates the two levels only by a checkpoint.
POINT = dict(s=0.25, zeta0=0.05, p=0.5)
TOL = 1e-5
RUN = dict(transient_revs=600, record_revs=5)  # 580 revolutions before the companion: two checkpoints
CHECKPOINTS = [CHECK_FIRST, CHECK_FIRST + CHECK_EVERY]


def _checkpoint_errors(n: int) -> list[float]:
    """The estimates at the checkpoints at ``n`` steps, from runs chained by hand."""
    u, out, done = static_state(), [], 0
    for rev in CHECKPOINTS:
        r = sweep(u, [POINT["s"]], POINT["zeta0"], POINT["p"], PARAMS, steps_per_rev=n, max_steps_per_rev=n,
                  transient_revs=rev - done - 1, record_revs=1, lyapunov=False, tolerance=1.0)
        done = rev
        out.append(float(r.error_estimate[0]))
        u = r.final_state[0]
    return out


def _point(**kw):
    return sweep(static_state(), [POINT["s"]], POINT["zeta0"], POINT["p"], PARAMS, **RUN, **kw)


def test_a_point_that_passes_at_its_end_but_misses_a_checkpoint_is_refined():
    checks = _checkpoint_errors(600)
    end_only = _point(steps_per_rev=600, max_steps_per_rev=600, tolerance=1.0)
    assert end_only.error_estimate[0] <= TOL < max(checks)  # the case: only a checkpoint fails
    assert max(_checkpoint_errors(1200)) <= TOL
    res = _point(max_steps_per_rev=4800, tolerance=TOL)
    assert res.status[0] == OK and res.steps_per_rev[0] == 1200 and res.converged[0]
    at_1200 = _point(steps_per_rev=1200, max_steps_per_rev=1200, tolerance=1.0)
    np.testing.assert_array_equal(res.section, at_1200.section)
    assert res.error_estimate.tobytes() == at_1200.error_estimate.tobytes()  # the end's: its checks passed


def test_the_last_level_runs_to_the_end_and_reports_its_worst_checkpoint():
    checks = _checkpoint_errors(600)
    res = _point(max_steps_per_rev=600, tolerance=TOL)
    assert res.status[0] == OK and not res.converged[0] and res.steps_per_rev[0] == 600
    assert res.error_estimate[0] == max(checks)  # bitwise the hand-chained estimate
    assert np.all(np.isfinite(res.section))  # the kept attempt was recorded in full
    # a loose tolerance: no checkpoint stops it and the end's estimate is reported
    loose = _point(max_steps_per_rev=600, tolerance=1.0)
    np.testing.assert_array_equal(res.section, loose.section)
    assert loose.error_estimate[0] < TOL


@pytest.mark.parametrize("max_steps", [600, 4800])
def test_lanes_apply_the_checkpoints_bit_for_bit_as_the_scalar_kernel(max_steps):
    # the failing cell beside two that pass at 600 (zeta0 0.2 and 0.01 at s 0.25 from the same start)
    zetas = [0.2, POINT["zeta0"], 0.01]
    starts = np.array([static_state()] * 3)
    kw = dict(RUN, max_steps_per_rev=max_steps, tolerance=TOL)
    lanes = sweep_lanes(starts, [POINT["s"]], zetas, POINT["p"], PARAMS, **kw)
    for z, lane in zip(zetas, lanes):
        alone = sweep(static_state(), [POINT["s"]], z, POINT["p"], PARAMS, **kw)
        for field in ("section", "final_state", "lyapunov", "steps_per_rev", "error_estimate", "status"):
            assert getattr(lane, field).tobytes() == getattr(alone, field).tobytes(), (z, field)
    assert lanes[1].steps_per_rev[0] == (1200 if max_steps > 600 else 600)


def test_an_ensemble_lane_stopped_at_a_checkpoint_counts_only_the_steps_it_ran():
    u0s = np.array([static_state()] * 2)
    res = ensemble(u0s, POINT["s"], POINT["zeta0"], POINT["p"], PARAMS, **RUN, max_steps_per_rev=4800,
                   tolerance=TOL)
    assert list(res.steps_per_rev) == [1200, 1200] and np.all(res.converged)
    one = sweep(static_state(), [POINT["s"]], POINT["zeta0"], POINT["p"], PARAMS, **RUN, max_steps_per_rev=4800,
                tolerance=TOL)
    np.testing.assert_array_equal(res.section[0], one.section[0])
    # level 600 stopped at its first checkpoint (one check of 3n steps); level 1200 ran its 600 + 5
    # revolutions, the companion's 20 + 5, two checkpoints and the end's check
    full = 600 + 5 + (20 + 5) + 3 * 3
    assert res.steps == 2 * (600 * (CHECK_FIRST + 3) + 1200 * full)


#: Far too few steps per revolution for zeta0 0.01 .. 0.3 from the static state (measured, one lane at a
#: time, runs chained by hand): at the first level three lanes diverge before revolution 100 and three
#: stop there; one diverges and five stop; all six stop. So every first level ends early, on both of
#: the lane kernel's early exits; at the next levels lanes pass beside lanes that stop.
TOO_FEW_STEPS = [(10, 0.5, 1e-3), (20, 0.25, 1e-4), (24, 0.25, 1e-4)]


@pytest.mark.parametrize("n0, s, tolerance", TOO_FEW_STEPS)
def test_lanes_that_stop_beside_lanes_that_diverge_equal_the_scalar_kernel(n0, s, tolerance):
    zetas = [0.01, 0.02, 0.05, 0.1, 0.2, 0.3]
    starts = np.array([static_state()] * len(zetas))
    kw = dict(steps_per_rev=n0, transient_revs=1200, record_revs=5, max_steps_per_rev=8 * n0, tolerance=tolerance)
    lanes = sweep_lanes(starts, [s], zetas, POINT["p"], PARAMS, **kw)
    for z, lane in zip(zetas, lanes):
        alone = sweep(static_state(), [s], z, POINT["p"], PARAMS, **kw)
        for field in ("section", "final_state", "lyapunov", "steps_per_rev", "error_estimate", "status"):
            assert getattr(lane, field).tobytes() == getattr(alone, field).tobytes(), (z, field)
    assert len({int(lane.steps_per_rev[0]) for lane in lanes}) > 1  # the lanes took different levels
