"""Ensemble starts: inside the box, reproducible per point, independent of other points."""

from __future__ import annotations

import numpy as np
import pytest

from rotorkernel import starts as St
from rotorkernel.params import IEPS, IPHI, static_state


def test_starts_lie_in_the_box():
    box = St.StartBox(perturbed=0)
    u = St.ensemble_starts(4000, 1, (0, 1, 2), box=box)
    assert u.shape == (4000, 10)
    half = [box.housing_position, box.housing_velocity] * 2 + [box.disk_position, box.disk_velocity] * 2
    assert np.all(np.abs(u[:, :8]) <= half) and np.all(np.abs(u[:, :8]).max(axis=0) > 0.95 * np.array(half))
    assert np.all((u[:, IEPS] >= 0.05) & (u[:, IEPS] <= 0.9))
    assert np.all((u[:, IPHI] >= 0) & (u[:, IPHI] < 2 * np.pi))


def test_a_point_draws_the_same_starts_whatever_else_is_drawn():
    a = St.ensemble_starts(16, 7, (2, 3, 40))
    for other in [(0, 0, 0), (2, 3, 41), (2, 3, 39)]:
        St.ensemble_starts(16, 7, other)
    np.testing.assert_array_equal(a, St.ensemble_starts(16, 7, (2, 3, 40)))
    assert not np.array_equal(a, St.ensemble_starts(16, 7, (2, 3, 41)))
    assert not np.array_equal(a, St.ensemble_starts(16, 8, (2, 3, 40)))


def test_perturbations_of_the_continuation_state():
    c = static_state()
    u = St.ensemble_starts(16, 1, (0, 0, 0), continuation=c)
    box = St.DEFAULT_BOX
    d = np.abs(u[: box.perturbed] - c)
    assert np.all(d[:, :8] <= box.perturbation) and np.all(d[:, :8] > 0)
    assert np.all(u[: box.perturbed, IEPS] <= c[IEPS])          # never nearer the wall than c
    assert np.all(np.abs(u[box.perturbed:, 4:8]).max(axis=1) > 2 * box.perturbation)  # the rest from the box
    # a continuation state that diverged (NaN) gives box starts only
    v = St.ensemble_starts(16, 1, (0, 0, 0), continuation=np.full(10, np.nan))
    assert np.all(np.isfinite(v)) and np.all(v[:, IEPS] <= 0.9)


@pytest.mark.parametrize("kw, match", [
    (dict(size=0, seed=1), "size"), (dict(size=4, seed=-1), "seed"), (dict(size=4, seed=True), "seed"),
])
def test_bad_arguments(kw, match):
    with pytest.raises(ValueError, match=match):
        St.ensemble_starts(point=(0, 0, 0), **kw)


def test_bad_box():
    with pytest.raises(ValueError, match="eps_range"):
        St.StartBox(eps_range=(0.5, 1.0))
    with pytest.raises(ValueError, match="disk_velocity"):
        St.StartBox(disk_velocity=-1.0)
