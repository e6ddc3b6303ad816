"""Branches from the sweep's periodic attractors (rotorkernel.seeds) at (zeta0 0.05, p 3), s 0.25 to 0.35.

The sweep's attractor at s = 0.3 (static state, 0.05 to 0.3 upward, 1000 revolutions each) is the
stable period-1 orbit. Off every followed branch it starts a branch in each direction through
the orbit Newton finds; on a followed branch (or on one it started itself, or as a period-2 seed
of that period-1 orbit) it starts none.
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorkernel import ModelParams, static_state, sweep
from rotorkernel.branch_data import ContinuationSettings
from rotorkernel.orbits import periodic_orbit
from rotorkernel.seeds import SEED_DISTANCE, Seed, near_track, seed_branches

PARAMS = ModelParams()
ZETA0, P, S = 0.05, 3.0, 0.3
SETTINGS = ContinuationSettings(s_min=0.25, s_max=0.35)


@pytest.fixture(scope="module")
def section():
    res = sweep(static_state(), np.round(np.arange(0.05, S + 1e-9, 0.05), 2), ZETA0, P, PARAMS, transient_revs=1000,
                record_revs=4, lyapunov=False)
    sec = res.section[-1]
    assert np.max(np.abs(np.diff(sec[:, :9], axis=0))) < 1e-6  # a converged period-1 attractor
    return sec


def run(seeds, followed=()):
    return seed_branches(seeds, list(followed), ZETA0, P, PARAMS, settings=SETTINGS, steps_per_rev=600,
                         max_steps_per_rev=600)


@pytest.fixture(scope="module")
def seeded(section):
    return run([Seed(S, 1, section[-1:])])


def test_a_seed_off_every_branch_starts_a_branch_each_way(seeded, section):
    out = seeded
    assert (len(out.branches), out.on_branch, out.not_solved) == (2, 0, 0)
    up, down = out.branches
    assert up.branch.points[0].s == S == down.branch.points[0].s
    assert up.branch.points[-1].s == pytest.approx(0.35) and down.branch.points[-1].s == pytest.approx(0.25)
    orbit = periodic_orbit(section[-1], S, ZETA0, P, PARAMS, max_steps_per_rev=600)
    assert np.max(np.abs(up.branch.points[0].state[:9] - orbit.state[:9])) < 1e-8
    assert all(pt.stable for ob in out.branches for pt in ob.branch.points)


def test_a_seed_on_a_branch_starts_none(seeded, section):
    again = run([Seed(S, 1, section[-1:]), Seed(S, 1, section[-2:-1])])
    assert (len(again.branches), again.on_branch) == (2, 1)  # the second lies on the first's branches
    on = run([Seed(S, 1, section[-1:])], seeded.branches)
    assert (len(on.branches), on.on_branch) == (0, 1)
    two = run([Seed(S, 2, section[-2:])], seeded.branches)  # a period-2 label of the period-1 orbit
    assert (len(two.branches), two.on_branch) == (0, 1)


def test_a_seed_farther_than_the_distance_is_off_the_branch(seeded, section):
    """Moved by twice SEED_DISTANCE the point is not on the branch by comparison; Newton brings it
    back to the same orbit, which is then recognised as on the branch."""
    moved = section[-1:].copy()
    moved[0, 0] += 2 * SEED_DISTANCE
    out = run([Seed(S, 1, moved)], seeded.branches)
    assert (len(out.branches), out.on_branch, out.not_solved) == (0, 1, 0)


def _helix(theta):
    """A curve in (z, s) with z0 = cos, z1 = sin of theta and s = 0.1 theta (others 0), its unit tangents."""
    z = np.zeros((theta.size, 10))
    z[:, 0], z[:, 1] = np.cos(theta), np.sin(theta)
    t = np.zeros((theta.size, 11))
    t[:, 0], t[:, 1], t[:, 10] = -np.sin(theta), np.cos(theta), 0.1
    return 0.1 * theta, z, t / np.linalg.norm(t, axis=1, keepdims=True)


def test_a_branch_is_tracked_between_its_points_by_their_tangents():
    """Points half a radian apart on a helix: the chord between two passes 0.031 from the curve,
    beyond SEED_DISTANCE, so a straight interpolation would miss a seed lying on it. The curve with
    the points' tangents finds it at every s between them, and still refuses one moved off by
    twice the distance; a reversed tangent (the branch's orientation) changes nothing."""
    tracked = _helix(np.arange(0.0, 3.01, 0.5))
    between = np.linspace(0.0, 3.0, 61)
    s_mid, z_mid, _ = _helix(between)
    chord = 0.5 * (tracked[1][0] + tracked[1][1])
    assert np.max(np.abs(chord - _helix(np.array([0.25]))[1][0])) > SEED_DISTANCE
    for s, z in zip(s_mid, z_mid):
        assert near_track(z[None, :], s, tracked)
        off = z.copy()
        off[:2] *= 1.0 + 2 * SEED_DISTANCE  # outward in the helix's own plane, where the chord lies inside
        assert not near_track(off[None, :], s, tracked)
        assert not near_track(z[None, :], s + 0.2, tracked)  # the same state 0.2 further in s is elsewhere
    flipped = (tracked[0], tracked[1], tracked[2] * np.where(np.arange(7) % 2, -1.0, 1.0)[:, None])
    assert all(near_track(z[None, :], s, flipped) for s, z in zip(s_mid, z_mid))


def test_a_track_of_points_at_one_speed_and_a_seed_at_a_branch_point():
    """Two points at the same s (a step along a fold's tangent) and a seed exactly at a branch point:
    both are found, though the cubic's s is constant or has its root at an end."""
    z = np.zeros((2, 10))
    z[1, 0] = 0.5
    t = np.zeros((2, 11))
    t[:, 0] = 1.0
    assert near_track(z[1:], 0.3, (np.array([0.3, 0.3]), z, t))
    s_pts, z_pts, t_pts = _helix(np.arange(0.0, 3.01, 0.5))
    assert near_track(z_pts[3:4], float(s_pts[3]), (s_pts, z_pts, t_pts))
