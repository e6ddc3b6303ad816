"""The stroboscopic map in solver coordinates and its Jacobian from perturbed trajectories in lanes.

Solver coordinates ``z``: the model's state with (eps, phi) replaced by the
journal's Cartesian offset from the bearing centre, ``xi = eps sin phi = x1 - x0``
and ``eta = -eps cos phi = y1 - y0``. They have no singularity at eps = 0 and
no 2 pi ambiguity: two states whose phi differ by 2 pi m have the same z, so a
period-k orbit is a root of ``P^k(z) - z`` whatever phi advanced by. The bearing
wall is the circle ``xi^2 + eta^2 = 1``.

The map ``P^k`` is fixed-step RK4 over k revolutions from tau = 0 (the sweep's
numerics). Its Jacobian is a finite difference of perturbed trajectories,
integrated beside the centre trajectory as one batch of lanes of
:mod:`rotorkernel.lanes`: central (2 x 10 perturbed, 21 lanes), or forward
(10 perturbed, 11 lanes) where the map is smooth and half the lanes are enough
(:func:`differences_for`; docs/model.md, "Periodic orbits", says why this and
not variational equations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .lanes import lane_kernel_damped, padded_width
from .model import C_DAMP, N_COEF, coefficients, model_array, power_mode
from .params import IEPS, IPHI, N_STATE, ModelParams
from .ensemble import forcing_arrays

#: Perturbation of the central differences, in solver coordinates (clearance
#: units and their tau-derivatives, all of order 1 on the study's orbits): the
#: truncation error is ~DELTA^2 |P'''| and the rounding error ~1e-16 |P| / DELTA,
#: both about 1e-10 at this value (measured in tests/rotorkernel/test_orbits.py).
DELTA = 1e-5
#: Lanes of one central-difference Jacobian: the centre and a +/- perturbation of each coordinate.
N_LANES = 2 * N_STATE + 1
#: Perturbation of the forward differences: the truncation error is ~FORWARD_DELTA |P''| / 2 and the
#: rounding error ~1e-15 / FORWARD_DELTA (the centre's rounding: DELTA's 1e-10 times DELTA), about
#: 5e-8 and 1e-8 at this value (~6e-8 together), near the optimum sqrt(2e-15 / |P''|) for |P''| of
#: order 1. Measured against the central differences on the paper's branches at p >= 1
#: (docs/model.md, "The monodromy matrix").
FORWARD_DELTA = 1e-7
#: Lanes of one forward-difference Jacobian: the centre and a + perturbation of each coordinate.
N_FORWARD_LANES = N_STATE + 1
#: The finite-difference schemes of :class:`RotorMap`.
CENTRAL, FORWARD = "central", "forward"
#: Exponents from this up make the map smooth in the state; below it sgn(v)|v|^p has no derivative at
#: v = 0 (p < 1), the map is only piecewise smooth and its multipliers have a floor
#: (rotorkernel.orbits.FLOOR_MULTIPLIER_TOLERANCE).
SMOOTH_P = 1.0


@lru_cache(maxsize=16)
def _forcing(b: float, steps_per_rev: int) -> tuple[np.ndarray, np.ndarray]:
    """The forcing tables of one revolution at ``steps_per_rev``, computed once per process and shared
    by every map evaluation (writable arrays, the lane kernel's signature; nothing writes them)."""
    return forcing_arrays(b, steps_per_rev)


#: The Jacobian's perturbed starts in a batch: row 1 + j has coordinate j plus DELTA, row 1 + N_STATE + j minus.
_AXES = np.arange(N_STATE)
_PLUS, _MINUS = 1 + _AXES, 1 + N_STATE + _AXES


def differences_for(p: float) -> str:
    """The Jacobian's scheme on the branches of exponent ``p``: FORWARD where the map is smooth in the
    state (p >= SMOOTH_P: half the lanes of CENTRAL, errors ~6e-8 against the n/2n multiplier
    tolerance 3e-4), CENTRAL below (the central difference over +/- DELTA averages over the RK4
    map's smooth pieces: docs/model.md, "p = 0.5")."""
    return FORWARD if float(p) >= SMOOTH_P else CENTRAL


@lru_cache(maxsize=64)
def _coefficients(params: ModelParams, s: float, zeta0: float, p: float) -> np.ndarray:
    """The model's coefficients at (s, zeta0, p) (:func:`rotorkernel.model.coefficients`), kept for the
    next evaluations at the same s (a corrector's chord iterations, a check's steps; nothing writes them)."""
    coef = np.empty(N_COEF)
    coefficients(model_array(params), s, zeta0, p, coef)
    return coef


def to_solver(u: np.ndarray) -> np.ndarray:
    """Model state(s) ``u`` (..., 10) -> solver coordinates (xi, eta in place of eps, phi)."""
    z = np.array(u, dtype=np.float64, copy=True)
    eps, phi = z[..., IEPS].copy(), z[..., IPHI].copy()
    z[..., IEPS] = eps * np.sin(phi)
    z[..., IPHI] = -eps * np.cos(phi)
    return z


def to_state(z: np.ndarray) -> np.ndarray:
    """Solver coordinates ``z`` (..., 10) -> model state, phi in (-pi, pi]."""
    u = np.array(z, dtype=np.float64, copy=True)
    xi, eta = u[..., IEPS].copy(), u[..., IPHI].copy()
    u[..., IEPS] = np.hypot(xi, eta)
    u[..., IPHI] = np.arctan2(xi, -eta)
    return u


def journal_eps(z: np.ndarray) -> float:
    """Eccentricity ratio of the solver point ``z``."""
    return float(math.hypot(z[IEPS], z[IPHI]))


@dataclass(frozen=True)
class RotorMap:
    """The stroboscopic map of one point (s is the continuation parameter) at a fixed step count.

    A plain frozen object (arrays and floats), so it pickles into a dask task;
    :meth:`evaluate` is deterministic and keeps no state between calls.

    Attributes
    ----------
    zeta0, p : suspension damping coefficient and power-law exponent.
    params : the other dimensionless groups.
    steps_per_rev : RK4 steps per revolution.
    differences : the Jacobian's finite differences: CENTRAL (2 x 10 perturbed trajectories, DELTA)
        or FORWARD (10, FORWARD_DELTA).
    """

    zeta0: float
    p: float
    params: ModelParams
    steps_per_rev: int
    differences: str = CENTRAL

    def __post_init__(self):
        if self.differences not in (CENTRAL, FORWARD):
            raise ValueError(f"differences = {self.differences!r}: must be {CENTRAL!r} or {FORWARD!r}")

    def with_steps(self, steps_per_rev: int) -> "RotorMap":
        """The same map, its differences too, at another step count."""
        return RotorMap(self.zeta0, self.p, self.params, int(steps_per_rev), self.differences)

    def evaluate(self, z: np.ndarray, s: float, period: int = 1, jacobian: bool = True):
        """``P^period(z)`` at speed ratio ``s`` and (with ``jacobian``) its Jacobian in z.

        Returns ``(Pz, J)`` (J None without ``jacobian``), or None when a
        trajectory left the oil-film domain (eps outside (0, 1)) or stopped
        being finite: the map is not defined there.
        """
        z = np.asarray(z, dtype=np.float64)
        if not (np.isfinite(z).all() and 0.0 < journal_eps(z) < 1.0):
            return None
        forward = self.differences == FORWARD
        starts = np.repeat(z[None, :], (N_FORWARD_LANES if forward else N_LANES) if jacobian else 1, axis=0)
        if jacobian:
            starts[_PLUS, _AXES] += FORWARD_DELTA if forward else DELTA
            if not forward:
                starts[_MINUS, _AXES] -= DELTA
        ends = self._advance(starts, s, period)
        if ends is None:
            return None
        if not jacobian:
            return ends[0], None
        if forward:
            return ends[0], (ends[1:] - ends[0]).T / FORWARD_DELTA
        jac = (ends[1:1 + N_STATE] - ends[1 + N_STATE:]).T / (2.0 * DELTA)
        return ends[0], jac

    def _advance(self, starts: np.ndarray, s: float, period: int):
        """``period`` revolutions of every row of ``starts`` (solver coordinates) in lanes."""
        u = to_state(starts)
        if not np.all((u[:, IEPS] > 0.0) & (u[:, IEPS] < 1.0)):
            return None
        k = u.shape[0]
        width = padded_width(k)
        lanes = np.empty((N_STATE, width))
        lanes[:, :k] = u.T
        lanes[:, k:] = u[:1].T
        alive = np.ones(width, dtype=np.bool_)
        n = int(self.steps_per_rev)
        fc, fs = _forcing(float(self.params.b), n)
        coef = _coefficients(self.params, float(s), float(self.zeta0), float(self.p))
        kernel = lane_kernel_damped(power_mode(self.p))
        kernel(lanes, alive, int(period), n, fc, fs, coef, np.full(width, coef[C_DAMP]), float(self.p))
        if not alive[:k].all():
            return None
        return to_solver(lanes[:, :k].T)
