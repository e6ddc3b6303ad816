"""Attractors identified by their orbits: real points of the paper's model, the Wilson interval, orbit identity."""

from __future__ import annotations

import numpy as np
import pytest

import rotorkernel as rk
from rotorkernel import classify as C
from rotorkernel import identify as I
from rotorkernel import kinds as K
from rotorkernel.attractors import group_attractors
from rotorkernel.params import IPHI
from rotorkernel.shooting import to_solver

from tests.rotorkernel.test_attractors import random_starts

N = 600


def point_records(zeta0: float, p: float, s: float, n: int, transient: int, batches=None):
    """Records of ``n`` seeded starts in lanes (``batches``: integrate them in these slices instead)."""
    starts = np.stack(random_starts(n))
    parts = batches or [slice(0, n)]
    runs = [rk.ensemble(starts[b], s, zeta0, p, steps_per_rev=N, transient_revs=transient, record_revs=100,
                        max_steps_per_rev=N) for b in parts]
    section = np.concatenate([r.section for r in runs])
    final = np.concatenate([r.final_state for r in runs])
    lyap = np.concatenate([r.lyapunov for r in runs])
    labels = [C.classify_section(section[m], lyap[m]) for m in range(n)]
    model = I.PointModel(s, zeta0, p, rk.ModelParams(), N, N, 8000)
    return section, final, labels, model


@pytest.fixture(scope="module")
def pair():
    """zeta0 = 0.02, p = 0.5, s = 5.85: the period-1 orbit restabilised at s = 5.822 beside the run-up's torus."""
    section, final, labels, model = point_records(0.02, 0.5, 5.85, 8, 1000)
    return section, final, labels, model, I.identify_attractors(section, final, labels, ["ensemble"] * 8, model)


def test_a_stable_orbit_beside_a_torus_gives_exactly_two_attractors(pair):
    *_, model, got = pair
    assert sorted(a.kind_text for a in got.attractors) == ["period-1", "torus"]
    real = got.attractors
    orbit = next(a for a in real if a.kind == K.KIND_ORBIT)
    torus = next(a for a in real if a.kind == K.KIND_TORUS)
    assert orbit.starts >= 1 and torus.starts >= 1 and torus.size > 3 * orbit.size
    mu = np.abs(orbit.multipliers)
    assert 0.99 < mu[0] < 1.0 and np.all(np.diff(mu) <= 0) and np.all(np.isnan(torus.multipliers))
    # the leading multiplier, independently: a perturbation of the orbit decays by |mu|^500 per 500 revolutions
    u0 = orbit.orbit + 1e-4 * np.eye(10)[0]
    r = rk.ensemble(u0[None], model.s, model.zeta0, model.p, steps_per_rev=N, transient_revs=0, record_revs=1000,
                    lyapunov=False, max_steps_per_rev=N)
    d = np.max(np.abs(to_solver(r.section[0]) - to_solver(orbit.orbit)), axis=1)
    ratio = d[980:].max() / d[480:500].max()
    assert ratio == pytest.approx(mu[0] ** 500, rel=0.2)


def test_groups_of_one_slowly_converging_orbit_merge_into_one():
    """zeta0 = 0.05, p = 0.5, s = 4.9 (the paper's numerics): every start is still spiralling onto the
    period-1 orbit restabilised at s = 4.879 (|mu| = 0.997); the strict rule calls the records
    quasi-periodic, and the direct grouping keeps all 8 apart."""
    section, final, labels, model = point_records(0.05, 0.5, 4.9, 8, 1000)
    assert group_attractors(section, labels, ["ensemble"] * 8).count == 8
    got = I.identify_attractors(section, final, labels, ["ensemble"] * 8, model)
    assert got.count == 1
    (a,) = got.attractors
    assert a.kind_text == "period-1" and a.members == tuple(range(8)) and a.starts == 8
    assert np.abs(a.multipliers[0]) == pytest.approx(0.9967, abs=1e-3)


def test_identification_does_not_depend_on_the_batch_of_lanes(pair):
    section, final, labels, model, got = pair
    s2, f2, l2, _ = point_records(0.02, 0.5, 5.85, 8, 1000, batches=[slice(0, 3), slice(3, 8)])
    np.testing.assert_array_equal(s2, section)
    again = I.identify_attractors(s2, f2, l2, ["ensemble"] * 8, model)
    assert [(a.kind, a.period, a.members, a.continued_revs) for a in again.attractors] == \
        [(a.kind, a.period, a.members, a.continued_revs) for a in got.attractors]
    for a, b in zip(again.attractors, got.attractors):
        np.testing.assert_array_equal(a.multipliers, b.multipliers)
        np.testing.assert_array_equal(a.orbit, b.orbit)


#: Wilson score intervals (95 %, no continuity correction): Newcombe, Stat. Med. 17 (1998) 857,
#: Table I, method 3; and 16 starts, the census's ensemble, computed by hand from the formula.
WILSON = [((81, 263), (0.2553, 0.3662)), ((15, 148), (0.0624, 0.1605)), ((0, 20), (0.0, 0.1611)),
          ((1, 29), (0.0061, 0.1718)), ((8, 16), (0.2800, 0.7200)), ((0, 16), (0.0, 0.1936)),
          ((16, 16), (0.8064, 1.0))]


@pytest.mark.parametrize("hits_n, expected", WILSON)
def test_wilson_interval_against_known_values(hits_n, expected):
    lo, hi = K.wilson_interval(*hits_n)
    assert (round(lo, 4), round(hi, 4)) == expected


def test_orbit_identity_takes_phi_modulo_two_pi_and_the_cycle_in_any_phase():
    u = np.linspace(0.1, 0.5, 10)
    v = u.copy()
    v[IPHI] += 2 * np.pi
    w = u + 0.05
    a = to_solver(np.stack([u, w]))
    assert I.same_orbit(a, to_solver(np.stack([w, v])))          # other phase, phi + 2 pi
    assert not I.same_orbit(a, a + 3 * I.ORBIT_MATCH)
    assert K.kind_name(K.KIND_ORBIT, 2) == "period-2" and K.kind_name(K.KIND_TRANSIENT, 0) == "transient"


@pytest.mark.parametrize("multipliers, expected", [
    # a complex pair just outside the unit circle: arg / 2 pi, the sign of the argument not counting
    ([1.05 * np.exp(2j * np.pi * 0.3), 1.05 * np.exp(-2j * np.pi * 0.3), 0.2, 0.1], 0.3),
    ([1.2 * np.exp(-2j * np.pi * 0.45), 1.2 * np.exp(2j * np.pi * 0.45), 0.5], 0.45),
    # the largest multiplier outside decides: here the complex pair, not the real one inside
    ([0.9, 1.01 * np.exp(2j * np.pi * 0.1), 1.01 * np.exp(-2j * np.pi * 0.1)], 0.1),
    ([1.3, 0.5 + 0.5j, 0.5 - 0.5j], None),      # unstable through a real multiplier: no such torus
    ([-1.4, 0.2], None),                         # period doubling side
    ([0.9 + 0.3j, 0.9 - 0.3j, 0.1], None),       # stable: no torus around it
    ([np.nan, 0.5], None),                       # unknown multipliers
])
def test_rotation_number_of_a_torus_from_its_orbits_multipliers(multipliers, expected):
    got = K.rotation_number(np.array(multipliers, dtype=np.complex128))
    assert got == (None if expected is None else pytest.approx(expected, abs=1e-12))
