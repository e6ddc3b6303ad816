"""rotorkernel.orbit_shape: section points and sizes against an independent DOP853 integration."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from rotorkernel import ModelParams, static_state
from rotorkernel.orbit_shape import OrbitShapes, orbit_shapes
from rotorkernel.params import IX2, IY2

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference import integrate_reference  # noqa: E402

PARAMS = ModelParams()
#: RK4 at 1200 steps per revolution against DOP853 at rtol 1e-11 over two revolutions (clearance units).
RK4_AGREEMENT = 1e-6
#: Samples of the reference's dense output per revolution for its peak-to-peak (the extremum is
#: missed by at most (2 pi / 4000)^2 / 8 times the curvature, below 1e-6 here).
DENSE_SAMPLES = 4000


def test_section_points_and_size_match_an_independent_integration():
    """Any start state (not an orbit): row r is the state after r revolutions, size the x2/y2 peak-to-peak."""
    u = static_state()
    u2 = u.copy()
    u2[IX2], u2[IY2] = 0.3, -0.2
    got = orbit_shapes(np.array([u, u2]), [0.5, 1.7], 0.05, 3.0, PARAMS, period=2, steps_per_rev=1200)
    assert isinstance(got, OrbitShapes) and got.section.shape == (2, 2, 10) and got.size.shape == (2, 2)
    for i, (start, s) in enumerate(((u, 0.5), (u2, 1.7))):
        ref = integrate_reference(start, s, 0.05, 3.0, PARAMS, revs=2)
        np.testing.assert_allclose(got.section[i], ref[:2], atol=RK4_AGREEMENT, rtol=0)
        dense = integrate_reference(start, s, 0.05, 3.0, PARAMS, revs=2, dense=True)
        path = dense(np.linspace(0.0, 4.0 * np.pi, 2 * DENSE_SAMPLES + 1)).T
        want = np.ptp(path[:, [IX2, IY2]], axis=0)
        np.testing.assert_allclose(got.size[i], want, atol=1e-5, rtol=0)
        assert np.all(got.size[i] > 0.01)


def test_period_one_keeps_one_section_point():
    got = orbit_shapes(static_state()[None, :], [0.5], 0.05, 3.0, PARAMS, period=1, steps_per_rev=600)
    assert got.section.shape == (1, 1, 10)
    np.testing.assert_array_equal(got.section[0, 0], static_state())


@pytest.mark.parametrize("kwargs, expect", [
    ({"states": np.zeros((2, 10)), "s_values": [0.5], "period": 1}, "one s per state"),
    ({"states": [static_state()], "s_values": [0.5], "period": 0}, "period = 0"),
])
def test_bad_input_is_refused_with_its_value(kwargs, expect):
    with pytest.raises(ValueError, match=expect):
        orbit_shapes(kwargs["states"], kwargs["s_values"], 0.05, 3.0, PARAMS, period=kwargs["period"],
                     steps_per_rev=600)
