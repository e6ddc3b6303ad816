"""Ensembles: many trajectories at one speed ratio, integrated in SIMD lanes.

:func:`ensemble` integrates M starting states at a single ``(s, zeta0, p)``
with the numerics of :func:`rotorkernel.integrate.sweep` (fixed-step RK4,
transient then record, stroboscopic section at tau = 2 pi n, Benettin's
Lyapunov companion with the sweep's conventions), but advances the
trajectories together in the vector lanes of :mod:`rotorkernel.lanes`. The
Lyapunov companions run as a second batch of M lanes beside the main ones.

Step refinement, per lane: levels n = steps_per_rev, 2n, 4n, ... while
n <= max_steps_per_rev. An attempt at level n integrates the lane from its
own start (transient, record and companion). Its error estimate: from the
final state (end of the record, tau = 0) one revolution with n steps and one
with 2n steps; err = the largest absolute difference of x0, y0, x2, y2 and eps
(clearance units; inf if either revolution diverges). The attempt passes if it
did not diverge and err <= tolerance; the first passing level is kept. The
lanes that fail go on to the next level as a smaller batch; the others are not
touched. If no level passes, the last attempt is kept: DIVERGED if it
diverged, otherwise its status with ``converged`` False and its err.

A lane's result is bitwise independent of M, of its position in the batch and
of its neighbours: every lane runs the same instruction sequence on its own
data (the scalar copy of the loop that LLVM runs for leftover lanes rounds as
the vector code does), batches of two or more lanes are padded to whole vectors
with frozen copies (:func:`rotorkernel.lanes.padded_width`), and the lanes that go
on to the next level run as a batch of their own.

The compiled level itself (transient with its checkpoints, companions, record, error check) is
:mod:`rotorkernel.lane_attempt`'s; this module pads, runs the levels and collects the results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .integrate import LYAPUNOV_D0, LYAPUNOV_DIRECTION, LYAPUNOV_WARMUP_REVS
from .lane_attempt import attempt_for
from .refine import CHECK_EVERY, CHECK_FIRST
from .revolution import forcing_table
from .lanes import padded_width
from .model import C_DAMP, N_COEF, POWER_MIXED, coefficients, model_array, power_mode
from .params import IEPS, IX0, IX2, IY0, IY2, N_STATE, ModelParams
from .status import DIVERGED, OK

#: Components compared by the error estimate: positions and eps (clearance units).
ERROR_COMPONENTS = np.array([IX0, IY0, IX2, IY2, IEPS])


@dataclass(frozen=True)
class EnsembleResult:
    """What :func:`ensemble` computed for each of the M lanes (starting states).

    Attributes
    ----------
    s : the speed ratio all lanes share.
    section : (M, record_revs, 10) state at the end of each recorded revolution
        (NaN rows where the lane diverged).
    final_state : (M, 10) state at the end of the record (NaN where diverged).
    start_state : (M, 10) the starting states given.
    status : (M,) int8 codes from :mod:`rotorkernel.status` (OK or DIVERGED).
    lyapunov : (M,) largest Lyapunov exponent of the stroboscopic map, per
        revolution (NaN when switched off, diverged or not computable).
    steps_per_rev : (M,) RK4 steps per revolution of the attempt kept.
    error : (M,) its error estimate in clearance units (NaN where diverged,
        inf where an estimating revolution diverged).
    converged : (M,) True where the kept attempt passed (error <= tolerance).
    steps : RK4 steps integrated over all lanes, attempts, companions and
        error estimates (padding lanes not counted).
    """

    s: float
    section: np.ndarray
    final_state: np.ndarray
    start_state: np.ndarray
    status: np.ndarray
    lyapunov: np.ndarray
    steps_per_rev: np.ndarray
    error: np.ndarray
    converged: np.ndarray
    steps: int


def _check_starts(u0s) -> np.ndarray:
    u = np.ascontiguousarray(u0s, dtype=np.float64)
    if u.ndim != 2 or u.shape[1] != N_STATE or u.shape[0] < 1:
        raise ValueError(f"u0s has shape {u.shape}: must be (M, {N_STATE}) with M >= 1, one start per row")
    if not np.all(np.isfinite(u)):
        raise ValueError("u0s: every component of every start must be finite")
    bad = np.flatnonzero(~((u[:, IEPS] > 0.0) & (u[:, IEPS] < 1.0)))
    if bad.size:
        raise ValueError(f"u0s[{bad[0]}] eps = {float(u[bad[0], IEPS])!r}: must lie in (0, 1), "
                         "the oil-film model's domain")
    return u


def checked_int(name: str, value, minimum: int) -> int:
    """``value`` as an int; ValueError naming ``name`` unless it is an integer >= ``minimum``."""
    if isinstance(value, bool) or int(value) != value or value < minimum:
        raise ValueError(f"{name} = {value!r}: must be an integer >= {minimum}")
    return int(value)


def check_scalars(s, zeta0, p, tolerance) -> None:
    """ValueError naming the first of s, zeta0, p, tolerance outside its domain."""
    if not (math.isfinite(s) and s > 0):
        raise ValueError(f"s = {s!r}: must be finite and > 0 (the equations divide by s)")
    if not (math.isfinite(zeta0) and zeta0 >= 0):
        raise ValueError(f"zeta0 = {zeta0!r}: must be a finite number >= 0")
    if not (math.isfinite(p) and p > 0):
        raise ValueError(f"p = {p!r}: the damping exponent must be a finite number > 0")
    if not tolerance > 0:
        raise ValueError(f"tolerance = {tolerance!r}: must be > 0 (clearance units)")


def forcing_arrays(b: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The forcing tables (b cos, b sin at every RK4 half step) of one revolution of ``n`` steps."""
    fc = np.empty(2 * n + 1)
    fs = np.empty(2 * n + 1)
    forcing_table(b, n, fc, fs)
    return fc, fs


def lane_exponents(p, mode: int, width: int):
    """The exponent argument and mode of a lane kernel for lanes of exponent ``p``, padded to
    ``width``: ``(p, mode)`` itself unless ``mode`` is ``POWER_MIXED``, where ``p`` holds each lane's
    exponent; then a (width,) array padded with the first, or, when every lane has one exponent,
    that exponent with its own mode (the same bits, since the mixed mode keeps each lane's own
    closed form)."""
    if mode != POWER_MIXED:
        return float(p), mode
    ps = np.asarray(p, dtype=np.float64)
    if np.all(ps == ps[0]):
        return float(ps[0]), power_mode(float(ps[0]))
    out = np.full(width, ps[0])
    out[:ps.size] = ps
    return out, mode


def run_level(u0s, coef, damps, n, transient, record, lyapunov, p, mode, b, tolerance, last):
    """One refinement level for the starts ``u0s`` (K, 10) sharing the coefficients ``coef``, lane k
    with the damping coefficient ``damps[k]`` and the exponent ``p`` (``p[k]`` with ``POWER_MIXED``):
    (section, final, status, lyap, err, steps), each but ``steps`` with K rows; a lane that misses
    ``tolerance`` at a transient checkpoint stops there unless ``last`` (:mod:`rotorkernel.refine`).
    ``steps``: the trajectory-steps the K lanes integrated (companions and error checks included)."""
    k = u0s.shape[0]
    width = padded_width(k)
    p, mode = lane_exponents(p, mode, width)
    u = np.empty((N_STATE, width))
    u[:, :k] = u0s.T
    u[:, k:] = u0s[:1].T
    damp = np.empty(width)
    damp[:k] = damps
    damp[k:] = damps[0]
    alive = np.zeros(width, dtype=np.bool_)
    alive[:k] = True
    section = np.full((k, record, N_STATE), np.nan)
    final = np.full((k, N_STATE), np.nan)
    status = np.full(k, DIVERGED, dtype=np.int8)
    lyap = np.full(k, np.nan)
    err = np.full(k, np.nan)
    check = np.zeros(k)
    stop_rev = np.zeros(k, dtype=np.int64)
    fc, fs = forcing_arrays(b, n)
    fc2, fs2 = forcing_arrays(b, 2 * n)
    attempt_for(mode)(u, np.empty_like(u), np.empty_like(u), alive, np.zeros(width, dtype=np.bool_),
                      np.zeros(width, dtype=np.bool_), n, transient, record,
                      LYAPUNOV_D0 if lyapunov else 0.0, LYAPUNOV_WARMUP_REVS, LYAPUNOV_DIRECTION, fc, fs,
                      fc2, fs2, coef, damp, p, ERROR_COMPONENTS, float(tolerance), bool(last), section, final,
                      status, lyap, err, check, stop_rev)
    steps = _level_steps(stop_rev, n, transient, record, lyapunov)
    return section, final, status, lyap, err, steps


def _level_steps(stop_rev: np.ndarray, n: int, transient: int, record: int, lyapunov: bool) -> int:
    """Trajectory-steps of one level's lanes: a lane that ran to the end integrated its transient, record,
    companion and every checkpoint's and the end's error check (3n steps each); one that stopped at
    revolution r (``stop_rev``, 0: did not stop), r revolutions and the checks up to r."""
    warm = min(LYAPUNOV_WARMUP_REVS, transient) if lyapunov else 0
    companion = warm + record if lyapunov else 0
    checks = len(range(CHECK_FIRST, transient - warm, CHECK_EVERY))
    full = transient + record + companion + 3 * (checks + 1)
    stopped = stop_rev + 3 * ((stop_rev - CHECK_FIRST) // CHECK_EVERY + 1)
    return int(n * np.where(stop_rev > 0, stopped, full).sum())


def refined_point(starts, coef, damps, n0: int, n_max: int, transient: int, record: int, lyapunov: bool,
                  p: float, mode: int, b: float, tolerance: float):
    """Per-lane step refinement of one point: every lane runs level ``n0``; the lanes whose attempt
    diverged or missed ``tolerance`` (at a transient checkpoint or at the end) run the next level (2n)
    as a batch of their own, up to ``n_max``.
    ``p``: the exponent, or with ``mode`` ``POWER_MIXED`` one per lane (K,).

    Returns (section, final, status, lyap, err, steps_per_rev, steps): each lane's last attempt, the
    level it used, and the trajectory-steps of all attempts.
    """
    k = starts.shape[0]
    section = np.full((k, record, N_STATE), np.nan)
    final = np.full((k, N_STATE), np.nan)
    status = np.full(k, DIVERGED, dtype=np.int8)
    lyap = np.full(k, np.nan)
    err = np.full(k, np.nan)
    spr = np.zeros(k, dtype=np.int64)
    todo = np.arange(k)
    steps = 0
    n = n0
    while todo.size and n <= n_max:
        lane_p = p[todo] if mode == POWER_MIXED else p
        *out, level_steps = run_level(starts[todo], coef, damps[todo], n, transient, record, lyapunov, lane_p,
                                      mode, b, tolerance, 2 * n > n_max)
        section[todo], final[todo], status[todo], lyap[todo], err[todo] = out
        spr[todo] = n
        steps += level_steps
        todo = todo[~((out[2] == OK) & (out[4] <= tolerance))]
        n *= 2
    return section, final, status, lyap, err, spr, steps


def ensemble(u0s, s: float, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
             steps_per_rev: int = 600, transient_revs: int = 1000, record_revs: int = 100,
             lyapunov: bool = True, max_steps_per_rev: int = 76800,
             tolerance: float = 1e-4) -> EnsembleResult:
    """Integrate the M starting states ``u0s`` (M, 10) at speed ratio ``s``, in SIMD lanes.

    Parameters
    ----------
    u0s : (M, 10) starting states (tau = 0), one per lane.
    s, zeta0, p : speed ratio, suspension damping coefficient, power-law exponent.
    params : the other dimensionless groups.
    steps_per_rev, transient_revs, record_revs, lyapunov : as for
        :func:`rotorkernel.integrate.sweep`; ``steps_per_rev`` is the first level.
    max_steps_per_rev : the finest refinement level allowed.
    tolerance : the error estimate an attempt must meet (clearance units).
    """
    u0s = _check_starts(u0s)
    check_scalars(s, zeta0, p, tolerance)
    n0 = checked_int("steps_per_rev", steps_per_rev, 4)
    n_max = checked_int("max_steps_per_rev", max_steps_per_rev, n0)
    transient = checked_int("transient_revs", transient_revs, 0)
    record = checked_int("record_revs", record_revs, 1)
    mode = power_mode(p)
    coef = np.empty(N_COEF)
    coefficients(model_array(params), float(s), float(zeta0), float(p), coef)
    damps = np.full(u0s.shape[0], coef[C_DAMP])
    section, final, status, lyap, err, spr, steps = refined_point(
        u0s, coef, damps, n0, n_max, transient, record, lyapunov, p, mode, params.b, tolerance)
    converged = (status == OK) & (err <= tolerance)
    return EnsembleResult(float(s), section, final, u0s.copy(), status, lyap, spr, err, converged, steps)
