"""RK4 sweeps over the speed ratio with per-point step refinement, and single trajectories.

The kernels follow the contract in :mod:`rotorkernel.model`; the public
functions :func:`sweep` and :func:`trajectory` are their typed wrappers.

Numerics (the published method): classical RK4 with ``steps_per_rev`` steps per
revolution; the stroboscopic section is the state at tau = 2 pi n. For each s the
first ``transient_revs`` revolutions are discarded, then ``record_revs`` are
recorded. Continuation: the final state at s_k is the initial state at s_(k+1);
the forcing phase restarts at tau = 0 for every s.

Each point is integrated at the coarsest step count steps_per_rev x 2^k (up to
``max_steps_per_rev``) that does not diverge and passes the error check
(:mod:`rotorkernel.refine`). A point that diverges at every level leaves NaN
rows; the next point starts from that point's start state (status CONTINUED),
or, with ``after_divergence="initial"``, from ``restart_state`` (RESTARTED).

The largest Lyapunov exponent of the stroboscopic map is estimated over the
recorded revolutions by Benettin's method (:mod:`rotorkernel.lyapunov`), the
companion starting ``LYAPUNOV_WARMUP_REVS`` before the record (units:
1/revolution).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .lyapunov import LYAPUNOV_D0, unit_direction
from .model import N_COEF, coefficients, model_array, power_mode
from .params import IEPS, N_STATE, ModelParams
from .refine import AFTER_DIVERGENCE_CHOICES, TOLERANCE, refined_point, step_levels
from .revolution import forcing_ladder, load_state, store_state, trajectory_kernel
from .status import CONTINUED, DIVERGED, NOT_RUN, OK, RESTARTED, Status

__all__ = ["LYAPUNOV_D0", "LYAPUNOV_DIRECTION", "LYAPUNOV_WARMUP_REVS", "SweepResult", "Trajectory",
           "sweep", "sweep_kernel", "trajectory"]

#: Fixed unit direction of the companion's initial separation in state space.
LYAPUNOV_DIRECTION = unit_direction(N_STATE)
#: Revolutions at the end of the transient during which the companion is
#: renormalised but not averaged, so it has turned into the most unstable
#: direction before the record starts. Without it the decay of the initial
#: direction's contracting components biases a 100-revolution estimate
#: negative by ~0.01 per revolution (seen on tori of the published study).
LYAPUNOV_WARMUP_REVS = 20


@njit(cache=True, nogil=True, error_model="numpy")
def sweep_kernel(u0, restart, follows_divergence, s_values, zeta0, p, mode, model, n0, levels,
                 fc_all, fs_all, offsets, transient, record, lyap_d0, warmup, direction, tolerance,
                 continue_after, coef, work, section, final, start, status, lyap, steps_used, err):
    """Continuation over ``s_values``; fills the caller's NaN-initialised buffers.

    Every point goes through :func:`rotorkernel.refine.refined_point`.
    ``lyap_d0 <= 0`` switches the Lyapunov estimate off. After a point that
    diverged the next starts from that point's start state (``continue_after``,
    status CONTINUED) or from ``restart`` (status RESTARTED);
    ``follows_divergence`` gives the first point that flag. Returns DIVERGED if
    any point diverged, else OK.
    """
    u = load_state(u0)
    flag = follows_divergence
    after = CONTINUED if continue_after else RESTARTED
    outcome = OK
    for i in range(s_values.shape[0]):
        coefficients(model, s_values[i], zeta0, p, coef)
        store_state(u, start[i])
        st, uf, lam, n_used, e = refined_point(u, n0, levels, fc_all, fs_all, offsets, coef, p, mode,
                                               transient, record, lyap_d0, warmup, direction,
                                               tolerance, section[i], work)
        steps_used[i] = n_used
        err[i] = e
        if st == OK:
            status[i] = after if flag else OK
            store_state(uf, final[i])
            if not math.isnan(lam):
                lyap[i] = lam
            u = uf
            flag = False
        else:
            status[i] = DIVERGED
            outcome = DIVERGED
            for r in range(record):
                for m in range(N_STATE):
                    section[i, r, m] = np.nan
            if not continue_after:
                u = load_state(restart)
            flag = True
    return outcome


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
    status : (n_s,) int8 codes of :class:`rotorkernel.status.Status`.
    lyapunov : (n_s,) largest Lyapunov exponent of the stroboscopic map, per
        revolution (NaN when switched off or not computable).
    steps : RK4 steps of the main trajectories at the base step count
        (n_s x (transient_revs + record_revs) x steps_per_rev); refinement, the
        companion and the error checks come on top.
    steps_per_rev : (n_s,) int32 steps per revolution the kept attempt used (for a
        diverged point: the last level tried).
    error_estimate : (n_s,) one-revolution error estimate of the kept attempt,
        clearance units (:mod:`rotorkernel.refine`; inf if an error-check
        revolution diverged, NaN for a diverged point).
    refined : (n_s,) bool, the point needed more than the base step count.
    converged : (n_s,) bool, the point is valid and its error estimate <= ``tolerance``.
    tolerance : the tolerance the points were checked against.
    status_code : the kernel's overall status (DIVERGED if any point diverged).
    """

    s: np.ndarray
    section: np.ndarray
    final_state: np.ndarray
    start_state: np.ndarray
    status: np.ndarray
    lyapunov: np.ndarray
    steps: int
    steps_per_rev: np.ndarray
    error_estimate: np.ndarray
    refined: np.ndarray
    converged: np.ndarray
    tolerance: float
    status_code: Status


@dataclass(frozen=True)
class Trajectory:
    """What :func:`trajectory` computed.

    Attributes
    ----------
    states : (revs * steps_per_rev + 1, 10) state after every RK4 step from tau = 0
        (row 0 is the start); rows after a divergence are NaN.
    status : OK, or DIVERGED when eps left (0, 1) or the state stopped being finite.
    steps_per_rev : steps per revolution used.
    """

    states: np.ndarray
    status: Status
    steps_per_rev: int


def _check_state(name: str, u: np.ndarray) -> np.ndarray:
    u = np.ascontiguousarray(u, dtype=np.float64)
    if u.shape != (N_STATE,):
        raise ValueError(f"{name} has shape {u.shape}: must be ({N_STATE},), one value per state variable")
    if not np.all(np.isfinite(u)):
        raise ValueError(f"{name} = {u.tolist()}: every component must be finite")
    if not 0.0 < u[IEPS] < 1.0:
        raise ValueError(f"{name} eps = {u[IEPS]!r}: must lie in (0, 1), the oil-film model's domain")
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


def _check_refinement(tolerance, after_divergence) -> None:
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance = {tolerance!r}: must be a finite number > 0 (clearance units)")
    if after_divergence not in AFTER_DIVERGENCE_CHOICES:
        raise ValueError(f"after_divergence = {after_divergence!r}: must be one of "
                         f"{', '.join(AFTER_DIVERGENCE_CHOICES)}")


def _s_values(s_values) -> np.ndarray:
    s_arr = np.ascontiguousarray(s_values, dtype=np.float64).reshape(-1)
    if s_arr.size == 0:
        raise ValueError("s_values is empty: give at least one speed ratio")
    if not np.all(np.isfinite(s_arr) & (s_arr > 0)):
        raise ValueError(f"s_values = {s_arr.tolist()}: every s must be finite and > 0 (the equations divide by s)")
    return s_arr


def sweep(u0, s_values, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
          steps_per_rev: int = 600, transient_revs: int = 1000, record_revs: int = 100,
          lyapunov: bool = True, restart_state=None, restarted: bool = False,
          specialise: bool = True, max_steps_per_rev: int | None = None,
          tolerance: float = TOLERANCE, after_divergence: str = "initial") -> SweepResult:
    """Sweep ``s_values`` upward with continuation from ``u0``.

    Parameters
    ----------
    u0 : (10,) initial state at the first s.
    s_values : speed ratios, each > 0, in sweep order.
    zeta0, p : suspension damping coefficient and power-law exponent.
    params : the other dimensionless groups.
    steps_per_rev, transient_revs, record_revs : numerics (see module docstring).
    lyapunov : estimate the largest Lyapunov exponent over the record.
    restart_state : state a point restarts from after its predecessor diverged, with
        ``after_divergence="initial"`` (default ``u0``). A chain of segments passes
        the study's initial state.
    restarted : the point before the first one diverged: flag the first point
        RESTARTED (``after_divergence="initial"``) or CONTINUED (``"continue"``).
    specialise : use the closed-form power laws for p in {0.5, 1, 2, 3}.
    max_steps_per_rev : largest step count of refinement (levels steps_per_rev x 2^k);
        None (the default) means ``steps_per_rev``: fixed step, no refinement.
        Studies use :data:`rotorkernel.refine.MAX_STEPS_PER_REV`.
    tolerance : error tolerance of a point, clearance units (:mod:`rotorkernel.refine`).
    after_divergence : ``"initial"`` (the default, this function's behaviour before
        refinement) or ``"continue"`` (the studies' default,
        :data:`rotorkernel.refine.AFTER_DIVERGENCE`).
    """
    u0 = _check_state("u0", u0)
    restart = u0 if restart_state is None else _check_state("restart_state", restart_state)
    s_arr = _s_values(s_values)
    _check_numerics(zeta0, p, steps_per_rev, "record_revs", record_revs, 1)
    _check_numerics(zeta0, p, steps_per_rev, "transient_revs", transient_revs, 0)
    _check_refinement(tolerance, after_divergence)
    n = int(steps_per_rev)
    levels = step_levels(n, n if max_steps_per_rev is None else max_steps_per_rev)
    n_s = s_arr.size
    section = np.full((n_s, record_revs, N_STATE), np.nan)
    final = np.full((n_s, N_STATE), np.nan)
    start = np.full((n_s, N_STATE), np.nan)
    status = np.full(n_s, NOT_RUN, dtype=np.int8)
    lyap = np.full(n_s, np.nan)
    used = np.zeros(n_s, dtype=np.int32)
    err = np.full(n_s, np.nan)
    fc, fs, offsets = forcing_ladder(float(params.b), n, levels + 1)
    code = sweep_kernel(u0, restart, bool(restarted), s_arr, float(zeta0), float(p), power_mode(p, specialise),
                        model_array(params), n, levels, fc, fs, offsets, int(transient_revs), int(record_revs),
                        LYAPUNOV_D0 if lyapunov else 0.0, LYAPUNOV_WARMUP_REVS, LYAPUNOV_DIRECTION,
                        float(tolerance), after_divergence == "continue", np.empty(N_COEF),
                        np.empty((4, N_STATE)), section, final, start, status, lyap, used, err)
    steps = n_s * (int(transient_revs) + int(record_revs)) * n
    converged = (status != DIVERGED) & (err <= tolerance)
    return SweepResult(s_arr, section, final, start, status, lyap, steps, used, err, used > n, converged,
                       float(tolerance), Status(code))


def trajectory(u0, s: float, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
               steps_per_rev: int = 600, revs: int, specialise: bool = True) -> Trajectory:
    """The state at every RK4 step over ``revs`` revolutions from ``u0`` at tau = 0, and the kernel's status."""
    u0 = _check_state("u0", u0)
    if not (math.isfinite(s) and s > 0):
        raise ValueError(f"s = {s!r}: must be finite and > 0 (the equations divide by s)")
    _check_numerics(zeta0, p, steps_per_rev, "revs", revs, 1)
    n = int(steps_per_rev)
    out = np.full((int(revs) * n + 1, N_STATE), np.nan)
    fc, fs, _ = forcing_ladder(float(params.b), n, 1)
    coef = np.empty(N_COEF)
    coefficients(model_array(params), float(s), float(zeta0), float(p), coef)
    code = trajectory_kernel(u0, n, int(revs), fc, fs, coef, float(p), power_mode(p, specialise), out)
    return Trajectory(out, Status(code), n)
