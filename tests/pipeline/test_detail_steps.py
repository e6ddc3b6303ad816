"""Detail trajectories follow the step the sweep used at their point (refinement)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.stages.detail import DetailPoint, detail_states
from pipeline.study.study import load_study
from rotorkernel import static_state, sweep, trajectory

from conftest import SMOKE


def _start(study):
    res = sweep(static_state(), [0.5], 0.05, 3.0, study.model.params, steps_per_rev=600, transient_revs=20,
                record_revs=1, lyapunov=False)
    return res.final_state[0]


def test_a_refined_point_is_integrated_at_its_own_step_and_stored_at_the_studys():
    study = load_study(SMOKE)
    u0 = _start(study)
    pt = DetailPoint("orbit", 0.05, 3.0, 0.5)
    n = study.numerics.steps_per_rev
    revs = study.figures.detail_revs
    states = detail_states(u0, pt, study, 4 * n)
    fine = trajectory(u0, 0.5, 0.05, 3.0, study.model.params, steps_per_rev=4 * n, revs=revs).states
    coarse = trajectory(u0, 0.5, 0.05, 3.0, study.model.params, steps_per_rev=n, revs=revs).states
    assert states.shape == (revs * n + 1, 10)
    np.testing.assert_array_equal(states, fine[::4])  # every row one study step apart, from the fine path
    assert not np.array_equal(states[1:], coarse[1:])  # and not the coarse step's path
    np.testing.assert_array_equal(detail_states(u0, pt, study, n), coarse)


def test_a_step_that_is_not_a_multiple_of_the_studys_is_refused():
    study = load_study(SMOKE)
    with pytest.raises(ValueError, match="not a multiple"):
        detail_states(_start(study), DetailPoint("orbit", 0.05, 3.0, 0.5), study, 1000)
