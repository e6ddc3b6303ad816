"""Grouping of records into distinct attractors: real sections from several starts, constructed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rotorkernel as rk
from rotorkernel import attractors as A
from rotorkernel import classify as C
from rotorkernel.params import IEPS, IPHI, IX0, IX2, IY0, IY2

R = 100
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
#: The published study's numerics (jobs/paper.yaml).
NUMERICS = dict(steps_per_rev=600, transient_revs=1000, record_revs=100)


def random_starts(n: int, seed: int = 1) -> list[np.ndarray]:
    """Starts drawn as in the exploration that found the coexisting attractors below."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        u = np.empty(10)
        u[:8] = rng.uniform(-3.0, 3.0, 8)
        u[IEPS] = rng.uniform(0.05, 0.9)
        u[IPHI] = rng.uniform(0.0, 2.0 * np.pi)
        out.append(u)
    return out


def real_point(zeta0: float, p: float, s: float, which: list[int]):
    starts = random_starts(max(which) + 1)
    runs = [rk.sweep(starts[i], [s], zeta0, p, **NUMERICS) for i in which]
    sections = np.stack([r.section[0] for r in runs])
    finals = np.stack([r.final_state[0] for r in runs])
    labels = [C.classify_section(r.section[0], r.lyapunov[0]) for r in runs]
    return sections, finals, labels


@pytest.fixture(scope="module")
def p2_point():
    """zeta0 = 0.05, p = 2, s = 3.0: starts 2, 3 reach a large torus, 0, 1, 10 a slow 2-band torus."""
    return real_point(0.05, 2.0, 3.0, [2, 0, 3, 1, 10])


def test_real_torus_and_period_two_records_are_told_apart(p2_point):
    sections, _, labels = p2_point
    assert [c.period for c in labels] == [0, 2, 0, 2, 2]
    assert labels[0].spread == pytest.approx(12.66, abs=0.05)
    got = A.group_attractors(sections, labels, ["up"] + ["ensemble"] * 4)
    torus = got.attractors[0]
    assert torus.members == (0, 2) and torus.period == 0 and torus.reached_by == ("up", "ensemble")
    assert torus.share(got.n_ensemble) == pytest.approx(0.25)
    # without an extension, the arcs of the slow 2-band torus differ by up to ~80 % of their size
    assert all(a.period == 2 for a in got.attractors[1:]) and got.count >= 3


def test_real_period_two_arcs_merge_once_the_orbit_is_followed(p2_point):
    sections, finals, labels = p2_point
    ext = A.ensemble_extension(finals, 3.0, 0.05, 2.0, steps_per_rev=600)
    got = A.group_attractors(sections, labels, ["up"] + ["ensemble"] * 4, extension=ext)
    assert got.count == 2
    assert [a.members for a in got.attractors] == [(0, 2), (1, 3, 4)]
    assert got.attractors[1].share(4) == pytest.approx(0.75)
    assert got.attractors[1].size < 2.1 and got.attractors[0].size > 12.0


def test_real_p3_torus_and_period_two_reached_from_different_starts():
    sections, finals, labels = real_point(0.05, 3.0, 2.2, [2, 0, 3, 1])
    assert [c.period for c in labels] == [0, 2, 0, 2]
    ext = A.ensemble_extension(finals, 2.2, 0.05, 3.0, steps_per_rev=600)
    got = A.group_attractors(sections, labels, ["ensemble"] * 4, extension=ext)
    assert [a.members for a in got.attractors] == [(0, 2), (1, 3)]
    assert got.attractors[0].size == pytest.approx(16.02, abs=0.05)


# --------------------------------------------------------------------- constructed
def record(points: np.ndarray, phi_offset: float = 0.0) -> np.ndarray:
    """(n, 10) section rows whose x0, y0 follow ``points`` (n, 2); eps and phi fixed."""
    u = np.zeros((points.shape[0], 10))
    u[:, IX0], u[:, IY0] = points[:, 0], points[:, 1]
    u[:, IX2], u[:, IY2] = 0.5 * points[:, 0], -1.0
    u[:, IEPS], u[:, IPHI] = 0.5, 1.0 + phi_offset
    return u


def cycle2(radius: float, shift: int = 0) -> np.ndarray:
    pts = np.array([[radius, 0.0], [-radius, 0.0]])
    return record(pts[(np.arange(R) + shift) % 2])


def circle(radius: float, start: float = 0.0, rho: float = GOLDEN, centre=(0.0, 0.0)) -> np.ndarray:
    theta = 2.0 * np.pi * (start + rho * np.arange(R))
    return record(np.column_stack((centre[0] + radius * np.cos(theta), centre[1] + radius * np.sin(theta))))


def labelled(*sections):
    return np.stack(sections), [C.classify_section(x, 0.0) for x in sections]


@pytest.mark.parametrize("a, b, same", [
    (cycle2(1.0), cycle2(1.0, shift=1), True),            # same orbit, other phase of the cycle
    (cycle2(1.0), cycle2(1.5), False),                    # two period-2 orbits of different size
    (cycle2(1.0), cycle2(1.03), True),                    # within 10 % (2 x creep_rtol)
    (circle(1.0), circle(1.0, start=0.37), True),         # two samplings of one torus
    (circle(1.0), circle(1.3), False),                    # two tori
    (circle(1.0), circle(1.0, centre=(0.6, 0.0)), False),
    (circle(1.0), circle(1.0, rho=0.25 + 1e-9), False),   # a torus and a 4-cycle on it
    (cycle2(1.0), cycle2(1.0) + np.eye(10)[IPHI] * 2 * np.pi, True),  # phi only through cos/sin
])
def test_constructed_pairs(a, b, same):
    sections, labels = labelled(a, b)
    got = A.group_attractors(sections, labels, ["up", "down"])
    assert got.count == (1 if same else 2)


def test_grouping_does_not_depend_on_the_order_of_starts():
    recs = [circle(1.0), cycle2(1.0), circle(1.0, start=0.5), cycle2(1.5), cycle2(1.0, shift=1), circle(2.0)]
    sections, labels = labelled(*recs)
    base = {frozenset(a.members) for a in A.group_attractors(sections, labels, ["ensemble"] * 6).attractors}
    assert base == {frozenset({0, 2}), frozenset({1, 4}), frozenset({3}), frozenset({5})}
    order = np.random.default_rng(3).permutation(6)
    got = A.group_attractors(sections[order], [labels[i] for i in order], ["ensemble"] * 6)
    assert {frozenset(int(order[m]) for m in a.members) for a in got.attractors} == base


def test_diverged_records_are_counted_apart_and_shares_use_the_ensemble_only():
    bad = cycle2(1.0)
    bad[5:] = np.nan
    sections, labels = labelled(cycle2(1.0), bad, cycle2(1.0, shift=1), circle(1.0))
    got = A.group_attractors(sections, labels, ["up", "ensemble", "ensemble", "down"])
    assert got.diverged == (1,) and got.n_ensemble == 2
    assert [a.reached_by for a in got.attractors] == [("up", "ensemble"), ("down",)]
    assert [a.share(2) for a in got.attractors] == [0.5, 0.0]
    np.testing.assert_array_equal(got.attractors[0].section, sections[0])


def test_extension_merges_only_continuations_that_meet():
    sections, labels = labelled(cycle2(1.0), cycle2(1.5))
    apart = {0: np.concatenate([cycle2(1.0)] * 3), 1: np.concatenate([cycle2(1.5)] * 3)}
    got = A.group_attractors(sections, labels, ["up", "ensemble"], extension=lambda idx: np.stack([apart[i] for i in idx]))
    assert got.count == 2
    drift = np.concatenate([cycle2(1.0 + 0.5 * t / 40) for t in range(41)])   # a slow band from 1 to 1.5
    meet = {0: drift, 1: np.concatenate([cycle2(1.5)] * 41)}
    got = A.group_attractors(sections, labels, ["up", "ensemble"], extension=lambda idx: np.stack([meet[i] for i in idx]))
    assert got.count == 1 and got.attractors[0].members == (0, 1)


def test_extension_merges_slowly_sampled_tori():
    """Two arcs of one circle, each a short stretch of a slow rotation: apart directly, one once continued."""
    slow = 0.001 + 1e-7 * GOLDEN
    a, b = circle(1.0, rho=slow), circle(1.0, start=0.5, rho=slow)
    sections, labels = labelled(a, b)
    assert A.group_attractors(sections, labels, ["up", "ensemble"]).count == 2
    theta = 2.0 * np.pi * 0.37 * GOLDEN * np.arange(4 * R)
    whole = record(np.column_stack((np.cos(theta), np.sin(theta))))
    got = A.group_attractors(sections, labels, ["up", "ensemble"], extension=lambda idx: np.stack([whole for _ in idx]))
    assert got.count == 1
    ring = record(np.column_stack((1.3 * np.cos(theta), 1.3 * np.sin(theta))))
    got = A.group_attractors(sections, labels, ["up", "ensemble"], extension=lambda idx: np.stack([(whole, ring)[i] for i in idx]))
    assert got.count == 2


def test_bad_input_is_refused():
    sections, labels = labelled(cycle2(1.0))
    with pytest.raises(ValueError, match="sources"):
        A.group_attractors(sections, labels, ["sideways"])
    with pytest.raises(ValueError, match="one classification"):
        A.group_attractors(sections, labels, ["up", "down"])
    with pytest.raises(ValueError, match="gap_factor"):
        A.GroupingSettings(gap_factor=0.0)
