"""rotorkernel.orbits: Newton shooting and Floquet multipliers against independent checks."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from rotorkernel import ModelParams, static_state, sweep, trajectory
from rotorkernel.orbits import MULTIPLIER_TOLERANCE, WALL_EPS, multiplier_distance, periodic_orbit
from rotorkernel.params import IEPS, IPHI, IX0, IX2, IY0, IY2

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference import integrate_reference, make_rhs  # noqa: E402

PARAMS = ModelParams()
ZETA0 = 0.05
#: Agreement of Newton's orbit with the converged section of the sweep (issue 22).
SWEEP_AGREEMENT = 1e-8


def _sweep_to(s_end: float, p: float, record: int = 3):
    """The study's sweep from the static state up to ``s_end`` (grid 0.05), refined like the study."""
    s_values = np.round(np.arange(0.05, s_end + 1e-9, 0.05), 2)
    return sweep(static_state(), s_values, ZETA0, p, PARAMS, transient_revs=1000, record_revs=record,
                 lyapunov=False, max_steps_per_rev=76800, after_divergence="continue")


@pytest.fixture(scope="module")
def orbit_p3():
    """The period-1 orbit at (0.05, 3, 0.3) and the sweep's section there."""
    res = _sweep_to(0.3, 3.0)
    return periodic_orbit(res.final_state[-1], 0.3, ZETA0, 3.0, PARAMS), res


def _phase_difference(a, b):
    d = np.array(a, dtype=float) - np.array(b, dtype=float)
    d[IPHI] = (d[IPHI] + math.pi) % (2.0 * math.pi) - math.pi
    return d


def test_orbit_equals_converged_sweep_section(orbit_p3):
    orbit, res = orbit_p3
    assert orbit.converged and orbit.status == "converged" and orbit.period == 1
    sec = res.section[-1]
    assert np.max(np.abs(sec[-1, :IEPS] - sec[-2, :IEPS])) < 1e-12  # the sweep sits on its orbit
    assert np.max(np.abs(_phase_difference(orbit.state, sec[-1]))) <= SWEEP_AGREEMENT
    assert orbit.steps_per_rev == res.steps_per_rev[-1] == 600
    assert orbit.multiplier_error <= MULTIPLIER_TOLERANCE and orbit.stable


def _fd_multipliers(u, s, p, n, delta):
    """Forward differences of the scalar kernel's P (libm, model coordinates) at the orbit point ``u``."""
    base = trajectory(u, s, ZETA0, p, PARAMS, steps_per_rev=n, revs=1).states[-1]
    jac = np.empty((10, 10))
    for j in range(10):
        v = np.array(u, dtype=float)
        v[j] += delta
        jac[:, j] = (trajectory(v, s, ZETA0, p, PARAMS, steps_per_rev=n, revs=1).states[-1] - base) / delta
    mu = np.linalg.eigvals(jac)
    return mu[np.argsort(-np.abs(mu))]


@pytest.mark.parametrize("p, s, rel_tol", [(3.0, 0.3, 1e-5), (0.5, 0.5, 1e-3)])
def test_multipliers_match_finite_differences_of_the_full_map(p, s, rel_tol):
    """Central lane differences in solver coordinates against forward scalar differences in (eps, phi)."""
    res = _sweep_to(s, p)
    orbit = periodic_orbit(res.final_state[-1], s, ZETA0, p, PARAMS)
    assert orbit.converged
    fd = _fd_multipliers(orbit.state, s, p, orbit.steps_per_rev, 1e-7)
    assert multiplier_distance(orbit.multipliers, fd) <= rel_tol
    if p == 0.5:
        assert orbit.max_abs_multiplier == pytest.approx(0.65, abs=0.01)  # issue 22's prototype at s = 0.5


def _divergence(f, tau, u, h=1e-6):
    total = 0.0
    for i in range(10):
        up, dn = np.array(u, dtype=float), np.array(u, dtype=float)
        up[i] += h
        dn[i] -= h
        total += (f(tau, up)[i] - f(tau, dn)[i]) / (2.0 * h)
    return total


@pytest.mark.parametrize("p", [1.0, 3.0])
def test_liouville_determinant(p):
    """det DP = exp(integral of div f over the period), f smooth for p >= 1 (reference RHS, DOP853)."""
    s = 0.3
    res = _sweep_to(s, p)
    orbit = periodic_orbit(res.final_state[-1], s, ZETA0, p, PARAMS)
    assert orbit.converged
    sol = integrate_reference(orbit.state, s, ZETA0, p, PARAMS, 1, dense=True)
    f = make_rhs(s, ZETA0, p, PARAMS)
    taus = np.linspace(0.0, 2.0 * math.pi, 2001)
    div = np.array([_divergence(f, t, sol(t)) for t in taus])
    integral = float(np.sum(0.5 * (div[1:] + div[:-1]) * np.diff(taus)))
    log_det = float(np.sum(np.log(orbit.multipliers)).real)
    assert log_det == pytest.approx(integral, abs=1e-4 * abs(integral))


def test_section_distances_decay_at_the_leading_multiplier(orbit_p3):
    """From a perturbed start the sweep's section approaches the orbit at rate max|mu| per revolution."""
    orbit, _ = orbit_p3
    start = orbit.state.copy()
    start[[IX0, IY0, IX2, IY2]] += 1e-3 * np.array([1.0, -0.7, 0.5, 0.3])
    res = sweep(start, [0.3], ZETA0, 3.0, PARAMS, transient_revs=0, record_revs=40, lyapunov=False)
    dist = np.max(np.abs(res.section[0][:, [IX0, IY0, IX2, IY2]] - orbit.state[[IX0, IY0, IX2, IY2]]), axis=1)
    k = np.arange(10, 35)
    rate = math.exp(np.polyfit(k, np.log(dist[k]), 1)[0])
    assert rate == pytest.approx(orbit.max_abs_multiplier, abs=0.03)


def test_wall_is_excluded():
    """A guess beyond WALL_EPS is never iterated: no orbit, status "wall"."""
    u = static_state(eps0=0.5 * (WALL_EPS + 1.0))
    orbit = periodic_orbit(u, 1.0, ZETA0, 1.0, PARAMS)
    assert not orbit.converged and orbit.status == "wall"


@pytest.mark.parametrize("field, kwargs, message", [
    ("period", {"period": 0}, "period = 0"),
    ("s", {"s": -1.0}, "s = -1.0"),
    ("steps_per_rev", {"steps_per_rev": 3}, "steps_per_rev = 3"),
])
def test_bad_input_names_the_field(field, kwargs, message):
    args = {"s": 1.0, "period": 1, "steps_per_rev": 600} | kwargs
    with pytest.raises(ValueError, match=message):
        periodic_orbit(static_state(), args["s"], ZETA0, 1.0, PARAMS, period=args["period"],
                       steps_per_rev=args["steps_per_rev"])


def test_period_one_orbit_is_not_reported_as_period_two(orbit_p3):
    """A fixed point of P is also a root of P^2(z) = z: it is flagged "lower-period", not converged."""
    orbit, _ = orbit_p3
    two = periodic_orbit(orbit.state, 0.3, ZETA0, 3.0, PARAMS, period=2)
    assert two.status == "lower-period" and two.minimal_period == 1 and not two.converged
    np.testing.assert_allclose(np.abs(two.multipliers), np.abs(orbit.multipliers) ** 2, rtol=1e-6)


def test_rotor_map_pickles_and_is_deterministic(orbit_p3):
    """The map a dask task would carry: a pickled copy gives the same P and Jacobian, bit for bit."""
    import pickle

    from rotorkernel.shooting import RotorMap, to_solver

    orbit, _ = orbit_p3
    rotor = RotorMap(ZETA0, 3.0, PARAMS, 600)
    z = to_solver(orbit.state)
    copy = pickle.loads(pickle.dumps(rotor.evaluate))
    a, b = rotor.evaluate(z, 0.3, 1, True), copy(z, 0.3, 1, True)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


@pytest.mark.parametrize("p", [1.0, 3.0])
def test_forward_differences_give_the_central_multipliers_and_liouvilles_determinant(p):
    """The branches' Jacobian at p >= 1 (forward differences, shooting.differences_for): its centre is
    the central scheme's P bit for bit, its multipliers agree with the central ones to 1e-6 relative
    (their error ~6e-8, the n/2n tolerance 3e-4), and so does its log det (the central one's is
    Liouville's integral, test_liouville_determinant)."""
    from rotorkernel.shooting import CENTRAL, FORWARD, RotorMap, differences_for, to_solver

    s = 0.3
    orbit = periodic_orbit(_sweep_to(s, p).final_state[-1], s, ZETA0, p, PARAMS)
    assert orbit.converged and differences_for(p) == FORWARD
    z = to_solver(orbit.state)
    central = RotorMap(ZETA0, p, PARAMS, orbit.steps_per_rev, CENTRAL).evaluate(z, s)
    forward = RotorMap(ZETA0, p, PARAMS, orbit.steps_per_rev, FORWARD).evaluate(z, s)
    assert np.array_equal(central[0], forward[0])
    assert not np.array_equal(central[1], forward[1])
    mu = np.linalg.eigvals(forward[1])
    assert multiplier_distance(orbit.multipliers, mu[np.argsort(-np.abs(mu))]) <= 1e-6
    assert float(np.sum(np.log(mu)).real) == pytest.approx(float(np.sum(np.log(orbit.multipliers)).real), abs=1e-6)


def test_differences_below_p_one_stay_central_and_a_bad_scheme_is_refused():
    from rotorkernel.shooting import CENTRAL, RotorMap, differences_for

    assert [differences_for(p) for p in (0.5, 0.99)] == [CENTRAL, CENTRAL]
    with pytest.raises(ValueError, match="differences = 'backward'"):
        RotorMap(ZETA0, 3.0, PARAMS, 600, "backward")
    assert RotorMap(ZETA0, 3.0, PARAMS, 600, "forward").with_steps(1200).differences == "forward"


@pytest.mark.parametrize("p, s", [(3.0, 0.3), (0.5, 0.5)])
def test_a_branch_uses_its_exponents_differences_at_every_step_count(p, s, monkeypatch):
    """Every Jacobian of a continued branch, its n/2n checks included, has differences_for(p)'s scheme."""
    from rotorkernel.branch_data import ContinuationSettings
    from rotorkernel.branches import continue_orbit
    from rotorkernel.shooting import RotorMap, differences_for

    orbit = periodic_orbit(_sweep_to(s, p).final_state[-1], s, ZETA0, p, PARAMS)
    assert orbit.converged
    seen, evaluate = set(), RotorMap.evaluate

    def recording(self, z, s_, period=1, jacobian=True):
        if jacobian:
            seen.add((self.differences, self.steps_per_rev))
        return evaluate(self, z, s_, period, jacobian)

    monkeypatch.setattr(RotorMap, "evaluate", recording)
    n = orbit.steps_per_rev
    branch = continue_orbit(orbit.state, s, +1, ZETA0, p, PARAMS, settings=ContinuationSettings(s_min=s, s_max=s + 0.01),
                            steps_per_rev=n, max_steps_per_rev=2 * n)
    assert branch is not None and len(branch.branch.points) > 1
    assert {scheme for scheme, _ in seen} == {differences_for(p)} and {k for _, k in seen} >= {n, 2 * n}
