"""Fixed-step RK4 sweeps over the speed ratio and single trajectories.

The kernels follow the contract in :mod:`rotorkernel.model`; the public
functions :func:`sweep` and :func:`trajectory` are their typed wrappers.

Numerics (the published method): classical RK4 with ``steps_per_rev`` steps per
revolution; the stroboscopic section is the state at tau = 2 pi n. For each s the
first ``transient_revs`` revolutions are discarded, then ``record_revs`` are
recorded. Continuation: the final state at s_k is the initial state at s_(k+1);
the forcing phase restarts at tau = 0 for every s. A point that diverges leaves
NaN rows, and the next point restarts from ``restart_state`` with status
RESTARTED.

The largest Lyapunov exponent of the stroboscopic map is estimated over the
recorded revolutions by Benettin's method: a companion trajectory started
``LYAPUNOV_D0`` away along a fixed direction, ``LYAPUNOV_WARMUP_REVS`` before
the record, is renormalised back to that distance after every revolution; the
exponent is the mean log growth per recorded revolution (units: 1/revolution).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .model import N_COEF, coefficients, model_array, power_mode, rk4_step
from .params import N_STATE, ModelParams
from .status import DIVERGED, NOT_RUN, OK, RESTARTED

#: Initial separation of Benettin's companion trajectory (state-vector norm).
#: Small enough to stay in the linear regime over one revolution, large enough
#: (1e8 x machine epsilon) that round-off does not swamp the difference.
LYAPUNOV_D0 = 1e-8
#: Fixed unit direction of the initial separation (all components equal), so the
#: estimate is deterministic and independent of how the sweep is segmented.
LYAPUNOV_DIRECTION = np.full(N_STATE, 1.0 / math.sqrt(N_STATE))
#: Revolutions at the end of the transient during which the companion is
#: renormalised but not averaged, so it has turned into the most unstable
#: direction before the record starts. Without it the decay of the initial
#: direction's contracting components biases a 100-revolution estimate
#: negative by ~0.01 per revolution (seen on tori of the published study).
LYAPUNOV_WARMUP_REVS = 20


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _load(a):
    return (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9])


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _store(u, a):
    for i in range(10):
        a[i] = u[i]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _finite(u):
    for i in range(10):
        if not math.isfinite(u[i]):
            return False
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def forcing_table(b, steps_per_rev, out_cos, out_sin):
    """Fill ``b cos tau`` and ``b sin tau`` at every half step of one revolution (2N + 1 values)."""
    half = math.pi / steps_per_rev
    for j in range(2 * steps_per_rev + 1):
        out_cos[j] = b * math.cos(j * half)
        out_sin[j] = b * math.sin(j * half)


@njit(cache=True, nogil=True, error_model="numpy")
def _advance(u, revs, n, fc, fs, c, p, mode):
    """Integrate ``revs`` whole revolutions from tau = 0; returns (state, status)."""
    h = 2.0 * math.pi / n
    for _ in range(revs):
        for k in range(n):
            j = 2 * k
            u = rk4_step(u, h, fc[j], fs[j], fc[j + 1], fs[j + 1], fc[j + 2], fs[j + 2], c, p, mode)
            e = u[8]
            if not (e > 0.0 and e < 1.0):
                return u, DIVERGED
        if not _finite(u):
            return u, DIVERGED
    return u, OK


@njit(cache=True, nogil=True, error_model="numpy")
def sweep_kernel(u0, restart, restarted_first, s_values, zeta0, p, mode, model, n,
                 transient, record, lyap_d0, warmup, direction, fc, fs, coef,
                 section, final, start, status, lyap):
    """Continuation over ``s_values``; fills the caller's NaN-initialised buffers.

    ``lyap_d0 <= 0`` switches the Lyapunov estimate off; the companion starts
    ``warmup`` revolutions before the end of the transient. Returns the number of
    points that diverged.
    """
    u = _load(u0)
    flag = restarted_first
    n_div = 0
    for i in range(s_values.shape[0]):
        coefficients(model, s_values[i], zeta0, p, coef)
        _store(u, start[i])
        lok = lyap_d0 > 0.0
        lsum = 0.0
        warm = min(warmup, transient) if lok else 0
        u, st = _advance(u, transient - warm, n, fc, fs, coef, p, mode)
        v = u
        if st == OK and lok:
            v = (u[0] + lyap_d0 * direction[0], u[1] + lyap_d0 * direction[1],
                 u[2] + lyap_d0 * direction[2], u[3] + lyap_d0 * direction[3],
                 u[4] + lyap_d0 * direction[4], u[5] + lyap_d0 * direction[5],
                 u[6] + lyap_d0 * direction[6], u[7] + lyap_d0 * direction[7],
                 u[8] + lyap_d0 * direction[8], u[9] + lyap_d0 * direction[9])
        # the last `warm` transient revolutions align the companion with the
        # most unstable direction; they are renormalised but not averaged
        for r in range(warm + record):
            if st != OK:
                break
            u, st = _advance(u, 1, n, fc, fs, coef, p, mode)
            if st != OK:
                break
            if r >= warm:
                _store(u, section[i, r - warm])
            if lok:
                v, stv = _advance(v, 1, n, fc, fs, coef, p, mode)
                d2 = 0.0
                for m in range(10):
                    d2 += (v[m] - u[m]) ** 2
                d = math.sqrt(d2)
                if stv != OK or not (d > 0.0 and math.isfinite(d)):
                    lok = False
                else:
                    if r >= warm:
                        lsum += math.log(d / lyap_d0)
                    g = lyap_d0 / d
                    v = (u[0] + g * (v[0] - u[0]), u[1] + g * (v[1] - u[1]),
                         u[2] + g * (v[2] - u[2]), u[3] + g * (v[3] - u[3]),
                         u[4] + g * (v[4] - u[4]), u[5] + g * (v[5] - u[5]),
                         u[6] + g * (v[6] - u[6]), u[7] + g * (v[7] - u[7]),
                         u[8] + g * (v[8] - u[8]), u[9] + g * (v[9] - u[9]))
        if st == OK:
            status[i] = RESTARTED if flag else OK
            _store(u, final[i])
            if lok:
                lyap[i] = lsum / record
            flag = False
        else:
            status[i] = DIVERGED
            n_div += 1
            for r in range(record):
                for m in range(10):
                    section[i, r, m] = np.nan
            u = _load(restart)
            flag = True
    return n_div


@njit(cache=True, nogil=True, error_model="numpy")
def trajectory_kernel(u0, s, zeta0, p, mode, model, n, revs, fc, fs, coef, out):
    """Fill ``out`` (revs*n + 1, 10) with the state after every step; NaN after a divergence."""
    coefficients(model, s, zeta0, p, coef)
    h = 2.0 * math.pi / n
    u = _load(u0)
    _store(u, out[0])
    row = 1
    for _ in range(revs):
        for k in range(n):
            j = 2 * k
            u = rk4_step(u, h, fc[j], fs[j], fc[j + 1], fs[j + 1], fc[j + 2], fs[j + 2], coef, p, mode)
            e = u[8]
            if not (e > 0.0 and e < 1.0 and _finite(u)):
                return DIVERGED
            _store(u, out[row])
            row += 1
    return OK


@dataclass(frozen=True)
class SweepResult:
    """What :func:`sweep` computed for each point of ``s``.

    Attributes
    ----------
    s : (n_s,) speed ratios, in sweep order.
    section : (n_s, record_revs, 10) state at the end of each recorded revolution
        (NaN rows where the point diverged).
    final_state : (n_s, 10) state at the end of the record (the next point's start).
    start_state : (n_s, 10) state each point started from.
    status : (n_s,) int8 codes from :mod:`rotorkernel.status`.
    lyapunov : (n_s,) largest Lyapunov exponent of the stroboscopic map, per
        revolution (NaN when switched off or not computable).
    steps : RK4 steps requested (n_s x (transient_revs + record_revs) x steps_per_rev).
    """

    s: np.ndarray
    section: np.ndarray
    final_state: np.ndarray
    start_state: np.ndarray
    status: np.ndarray
    lyapunov: np.ndarray
    steps: int


def _check_state(name: str, u: np.ndarray) -> np.ndarray:
    u = np.ascontiguousarray(u, dtype=np.float64)
    if u.shape != (N_STATE,):
        raise ValueError(f"{name} has shape {u.shape}: must be ({N_STATE},), one value per state variable")
    if not np.all(np.isfinite(u)):
        raise ValueError(f"{name} = {u.tolist()}: every component must be finite")
    if not 0.0 < u[8] < 1.0:
        raise ValueError(f"{name} eps = {u[8]!r}: must lie in (0, 1), the oil-film model's domain")
    return u


def _check_numerics(zeta0, p, steps_per_rev, revs_name, revs, min_revs) -> None:
    if not (math.isfinite(zeta0) and zeta0 >= 0):
        raise ValueError(f"zeta0 = {zeta0!r}: must be a finite number >= 0")
    if not (math.isfinite(p) and p > 0):
        raise ValueError(f"p = {p!r}: the damping exponent must be a finite number > 0")
    if int(steps_per_rev) != steps_per_rev or steps_per_rev < 4:
        raise ValueError(f"steps_per_rev = {steps_per_rev!r}: must be an integer >= 4")
    if int(revs) != revs or revs < min_revs:
        raise ValueError(f"{revs_name} = {revs!r}: must be an integer >= {min_revs}")


def _forcing(b: float, steps_per_rev: int) -> tuple[np.ndarray, np.ndarray]:
    fc = np.empty(2 * steps_per_rev + 1)
    fs = np.empty(2 * steps_per_rev + 1)
    forcing_table(b, steps_per_rev, fc, fs)
    return fc, fs


def sweep(u0, s_values, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
          steps_per_rev: int = 600, transient_revs: int = 1000, record_revs: int = 100,
          lyapunov: bool = True, restart_state=None, restarted: bool = False,
          specialise: bool = True) -> SweepResult:
    """Sweep ``s_values`` upward with continuation from ``u0``.

    Parameters
    ----------
    u0 : (10,) initial state at the first s.
    s_values : speed ratios, each > 0, in sweep order.
    zeta0, p : suspension damping coefficient and power-law exponent.
    params : the other dimensionless groups.
    steps_per_rev, transient_revs, record_revs : numerics (see module docstring).
    lyapunov : estimate the largest Lyapunov exponent over the record.
    restart_state : state a point restarts from after its predecessor diverged
        (default ``u0``). A chain of segments passes the study's initial state.
    restarted : mark the first point RESTARTED (the segment before it ended diverged).
    specialise : use the closed-form power laws for p in {0.5, 1, 2, 3}.
    """
    u0 = _check_state("u0", u0)
    restart = u0 if restart_state is None else _check_state("restart_state", restart_state)
    s_arr = np.ascontiguousarray(s_values, dtype=np.float64).reshape(-1)
    if s_arr.size == 0:
        raise ValueError("s_values is empty: give at least one speed ratio")
    if not np.all(np.isfinite(s_arr) & (s_arr > 0)):
        raise ValueError(f"s_values = {s_arr.tolist()}: every s must be finite and > 0 (the equations divide by s)")
    _check_numerics(zeta0, p, steps_per_rev, "record_revs", record_revs, 1)
    _check_numerics(zeta0, p, steps_per_rev, "transient_revs", transient_revs, 0)
    n_s = s_arr.size
    section = np.full((n_s, record_revs, N_STATE), np.nan)
    final = np.full((n_s, N_STATE), np.nan)
    start = np.full((n_s, N_STATE), np.nan)
    status = np.full(n_s, NOT_RUN, dtype=np.int8)
    lyap = np.full(n_s, np.nan)
    fc, fs = _forcing(params.b, steps_per_rev)
    sweep_kernel(u0, restart, bool(restarted), s_arr, float(zeta0), float(p),
                 power_mode(p, specialise), model_array(params), int(steps_per_rev),
                 int(transient_revs), int(record_revs), LYAPUNOV_D0 if lyapunov else 0.0,
                 LYAPUNOV_WARMUP_REVS, LYAPUNOV_DIRECTION, fc, fs, np.empty(N_COEF), section, final, start, status, lyap)
    steps = n_s * (int(transient_revs) + int(record_revs)) * int(steps_per_rev)
    return SweepResult(s_arr, section, final, start, status, lyap, steps)


def trajectory(u0, s: float, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
               steps_per_rev: int = 600, revs: int, specialise: bool = True) -> np.ndarray:
    """The state at every RK4 step over ``revs`` revolutions from ``u0`` at tau = 0.

    Returns an array (revs * steps_per_rev + 1, 10); rows after a divergence are NaN.
    """
    u0 = _check_state("u0", u0)
    if not (math.isfinite(s) and s > 0):
        raise ValueError(f"s = {s!r}: must be finite and > 0 (the equations divide by s)")
    _check_numerics(zeta0, p, steps_per_rev, "revs", revs, 1)
    out = np.full((int(revs) * int(steps_per_rev) + 1, N_STATE), np.nan)
    fc, fs = _forcing(params.b, steps_per_rev)
    trajectory_kernel(u0, float(s), float(zeta0), float(p), power_mode(p, specialise),
                      model_array(params), int(steps_per_rev), int(revs), fc, fs,
                      np.empty(N_COEF), out)
    return out
