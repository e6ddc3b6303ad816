"""Periodic orbits of the stroboscopic map: Newton shooting, Floquet multipliers, step-count convergence.

:func:`periodic_orbit` solves ``P^k(z) = z`` in the solver coordinates of
:mod:`rotorkernel.shooting` (Cartesian journal offset, so eps = 0 is regular and
phi is compared modulo 2 pi) with the trust-region Newton of
:mod:`rotorkernel.newton`, the bearing wall excluded (eps < WALL_EPS at every
iterate). The multipliers are the eigenvalues of the central-difference
Jacobian of P^k. Step counts follow the sweep's refinement rule
(:mod:`rotorkernel.refine`): levels n = steps_per_rev x 2^m up to
max_steps_per_rev, the first level that passes is kept. A level passes when the
orbit solved again at 2n lies within ``step_tolerance`` of it (x0, y0, x2, y2,
eps) and its multipliers within ``multiplier_tolerance``; only then is the
orbit reported converged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .ensemble import check_scalars, checked_int
from .newton import least_period, solve_fixed_point
from .params import IEPS, N_STATE, ModelParams
from .refine import ERROR_VARS, MAX_STEPS_PER_REV, TOLERANCE, step_levels
from .shooting import SMOOTH_P, RotorMap, journal_eps, to_solver, to_state

#: Largest eccentricity ratio a solver iterate may have at the section. The
#: oil-film model is singular at eps = 1, and near it eps' ~ (1 - eps^2)^(5/2)
#: vanishes, so P is nearly the identity in eps there: least-squares searches
#: found spurious near-"orbits" at eps -> 1 (issue 22). 0.999 keeps every
#: orbit the sweep meets (the largest section eps seen in the study is 0.99)
#: and excludes the wall region outright.
WALL_EPS = 0.999
#: Max-norm of P^k(z) - z (solver coordinates) a solved orbit must meet: well
#: below the 1e-8 agreement with the sweep's section the tests demand.
ORBIT_TOLERANCE = 1e-10
#: Agreement of the multipliers at n and 2n steps per revolution (relative to
#: max(1, |mu|), :func:`multiplier_distance`).
#: A bifurcation is located to 1e-3 in s; |mu| moves by 0.3 (Neimark-Sacker,
#: zeta0 0.05, p 0.5) to 7 (its period doubling) per unit s at the study's
#: crossings, so 3e-4 in mu is at most 1e-3 in s. Measured change from n
#: to 2n: 3e-7 at 600 steps for p = 1 (falling ~16x per doubling), but a
#: 1e-5 floor for p = 0.5 that does not fall with the steps (docs/model.md).
MULTIPLIER_TOLERANCE = 3e-4
#: The same agreement for p < 1 (:func:`multiplier_tolerance_for`): there the RK4 map is only piecewise
#: smooth (sgn(v)|v|^p) and the n/2n change of the multipliers has a floor that does not fall with
#: the step count, measured 3.6e-6 to 2.3e-5 at (0.05, 0.5, 0.5) from 600 to 19200 steps and up to
#: 6e-4 where |mu| reaches 3.6 (docs/model.md section 11). No step count meets 3e-4 reliably there,
#: so refining for it only costs time; 1e-3 lies above the whole measured floor. It is not what
#: decides stability: a branch point must also give the same stability and the same signs of the
#: three test functions at n and 2n (rotorkernel.branches).
FLOOR_MULTIPLIER_TOLERANCE = 1e-3
# Exponents below SMOOTH_P (rotorkernel.shooting, which chooses the Jacobian's differences by it) have the floor.


@dataclass(frozen=True)
class Orbit:
    """A periodic orbit of the stroboscopic map (one point of it on the section tau = 2 pi n).

    Attributes
    ----------
    state : (10,) the orbit's point in the model's state layout (phi in (-pi, pi]).
    period : k, in revolutions (the orbit is a fixed point of P^k).
    multipliers : (10,) complex Floquet multipliers (eigenvalues of DP^k), largest modulus first.
    converged : Newton converged and the step count passed (n against 2n).
    residual : max-norm of P^k(z) - z at the returned point (solver coordinates).
    iterations : Jacobian evaluations of the Newton solve that gave the kept level's root (above the
        first level: the solve at 2n of the level below, which that level reuses).
    steps_per_rev : RK4 steps per revolution of the kept level.
    status : "converged", "steps-unconverged" (no level passed the n/2n check), "lower-period",
        "no-root" (Newton failed at every level), or "wall" (the root found lies
        beyond WALL_EPS).
    step_error : largest difference of x0, y0, x2, y2, eps between the orbits at n and 2n.
    multiplier_error : largest difference of the matched multipliers at n and 2n.
    minimal_period : the least d dividing ``period`` with P^d(z) = z (a period-1 orbit is also
        a root of P^2(z) = z: such a root has status "lower-period" and is not converged).
    """

    state: np.ndarray
    period: int
    multipliers: np.ndarray
    converged: bool
    residual: float
    iterations: int
    steps_per_rev: int
    status: str
    step_error: float
    multiplier_error: float
    minimal_period: int

    @property
    def max_abs_multiplier(self) -> float:
        """Largest |mu|."""
        return float(np.max(np.abs(self.multipliers)))

    @property
    def stable(self) -> bool:
        """All multipliers inside the unit circle."""
        return self.max_abs_multiplier < 1.0


def multiplier_tolerance_for(p: float) -> float:
    """The n/2n multiplier agreement for exponent ``p``: MULTIPLIER_TOLERANCE, or FLOOR_MULTIPLIER_TOLERANCE below SMOOTH_P."""
    return MULTIPLIER_TOLERANCE if p >= SMOOTH_P else FLOOR_MULTIPLIER_TOLERANCE


def outside_wall(z: np.ndarray) -> bool:
    """The solver point ``z`` lies inside the admissible region eps < WALL_EPS."""
    return journal_eps(z) < WALL_EPS


def sorted_multipliers(jac: np.ndarray) -> np.ndarray:
    """Eigenvalues of ``jac``, largest modulus first."""
    mu = np.linalg.eigvals(jac)
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def multiplier_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance between the multipliers of ``a`` and ``b``, matched greedily (nearest pairs first).

    Relative to max(1, |a_i|): only multipliers near the unit circle decide
    stability, an unstable |mu| = 3 needs no more absolute digits than mu = 1.
    """
    dist = np.abs(a[:, None] - b[None, :]) / np.maximum(1.0, np.abs(a))[:, None]
    worst = 0.0
    for _ in range(a.size):
        i, j = np.unravel_index(np.argmin(dist), dist.shape)
        worst = max(worst, float(dist[i, j]))
        dist[i, :] = np.inf
        dist[:, j] = np.inf
    return worst


def state_distance(z_a: np.ndarray, z_b: np.ndarray) -> float:
    """Largest difference of x0, y0, x2, y2 and eps between two solver points (the sweep's error components)."""
    a, b = to_state(z_a), to_state(z_b)
    return float(max(abs(a[i] - b[i]) for i in ERROR_VARS))


def _check_inputs(u_guess, s, zeta0, p, period, steps_per_rev, tolerance) -> np.ndarray:
    u = np.asarray(u_guess, dtype=np.float64)
    if u.shape != (N_STATE,) or not np.all(np.isfinite(u)):
        raise ValueError(f"u_guess has shape {u.shape}: must be ({N_STATE},) finite values, one per state variable")
    if not 0.0 < u[IEPS] < 1.0:
        raise ValueError(f"u_guess eps = {u[IEPS]!r}: must lie in (0, 1), the oil-film model's domain")
    check_scalars(s, zeta0, p, tolerance)
    if not math.isfinite(tolerance):
        raise ValueError(f"tolerance = {tolerance!r}: must be a finite number > 0")
    checked_int("period", period, 1)
    checked_int("steps_per_rev", steps_per_rev, 4)
    return u


def periodic_orbit(u_guess, s: float, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
                   period: int = 1, steps_per_rev: int = 600, tolerance: float = ORBIT_TOLERANCE,
                   max_steps_per_rev: int = MAX_STEPS_PER_REV, step_tolerance: float = TOLERANCE,
                   multiplier_tolerance: float | None = None) -> Orbit:
    """The period-``period`` orbit of the stroboscopic map near ``u_guess`` at speed ratio ``s``.

    Parameters
    ----------
    u_guess : (10,) a state near the orbit (e.g. a sweep's section point), model layout.
    s, zeta0, p, params : the model point.
    period : k, the orbit is a fixed point of P^k.
    steps_per_rev, max_steps_per_rev : first and largest refinement level.
    tolerance : max-norm of P^k(z) - z the Newton solve must meet.
    step_tolerance, multiplier_tolerance : what n and 2n must agree to (module docstring);
        multiplier_tolerance None: :func:`multiplier_tolerance_for` of p.
    """
    u = _check_inputs(u_guess, s, zeta0, p, period, steps_per_rev, tolerance)
    if multiplier_tolerance is None:
        multiplier_tolerance = multiplier_tolerance_for(float(p))
    n = int(steps_per_rev)
    levels = step_levels(n, max_steps_per_rev)
    z = to_solver(u)
    rotor = RotorMap(float(zeta0), float(p), params, n)
    last, coarse = None, solve_fixed_point(rotor.evaluate, z, s, period=period, tolerance=tolerance,
                                           admissible=outside_wall)
    for level in range(levels):
        fine_rotor = rotor.with_steps(2 * rotor.steps_per_rev)
        if not coarse.converged:
            last = last or _failed(coarse, period, rotor.steps_per_rev)
            if level + 1 < levels:
                rotor, coarse = fine_rotor, solve_fixed_point(fine_rotor.evaluate, z, s, period=period,
                                                              tolerance=tolerance, admissible=outside_wall)
            continue
        fine = solve_fixed_point(fine_rotor.evaluate, coarse.x, s, period=period, tolerance=tolerance,
                                 admissible=outside_wall)
        mu = sorted_multipliers(coarse.jacobian)
        err_x = state_distance(coarse.x, fine.x) if fine.converged else math.inf
        err_mu = multiplier_distance(mu, sorted_multipliers(fine.jacobian)) if fine.converged else math.inf
        passed = err_x <= step_tolerance and err_mu <= multiplier_tolerance
        lower = lower_period(rotor, coarse.x, s, period)
        status = "converged" if passed else "steps-unconverged"
        last = Orbit(to_state(coarse.x), int(period), mu, passed and lower == period, coarse.residual,
                     coarse.iterations, rotor.steps_per_rev, status if lower == period else "lower-period",
                     err_x, err_mu, lower)
        if passed:
            return last
        # the next level's solve is the one just done at 2n: from fine.x it would return fine itself,
        # and where fine failed it is the same solve from coarse.x
        z, rotor, coarse = (fine.x if fine.converged else coarse.x), fine_rotor, fine
    return last


def lower_period(rotor: RotorMap, z: np.ndarray, s: float, period: int) -> int:
    """The least d dividing ``period`` with P^d(z) = z (:func:`rotorkernel.newton.least_period`)."""
    return least_period(rotor.evaluate, z, s, period)


def _failed(sol, period: int, steps_per_rev: int) -> Orbit:
    """The Orbit of a Newton solve that found no root (status "wall" when it ended pressed on the wall)."""
    near_wall = journal_eps(sol.x) > WALL_EPS - 1e-3
    mu = sorted_multipliers(sol.jacobian) if sol.jacobian is not None else np.full(N_STATE, np.nan + 0j)
    return Orbit(to_state(sol.x), int(period), mu, False, sol.residual, sol.iterations, steps_per_rev,
                 "wall" if near_wall else "no-root", math.nan, math.nan, int(period))
