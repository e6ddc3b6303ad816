"""The sweep of :func:`rotorkernel.integrate.sweep` for several cells at once, in SIMD lanes.

:func:`sweep_lanes` sweeps K cells over one s-grid, each cell a lane with its
own zeta0, its own start and its own continuation in s. The cells share a
damping exponent p (one lane kernel, :mod:`rotorkernel.lanes`), or each has its
own p among the closed forms 0.5, 1, 2, 3 (the mixed lane kernel, which gives
each lane the bits of its own p's kernel). At every s all
lanes run the first refinement level together (:func:`rotorkernel.ensemble.refined_point`:
transient, Lyapunov companion, record and the error check); the lanes whose
attempt does not pass redo the point at the next level as a smaller batch of
their own, the others wait for the next s. The rule is
:mod:`rotorkernel.refine`'s, lane by lane: the first passing level is kept; if
none passes, the last attempt (DIVERGED if it diverged). After a diverged point
a lane goes on from that point's start state (``after_divergence="continue"``,
status CONTINUED) or from its restart state (RESTARTED), as the scalar sweep does.

Since the lanes and the scalar kernel share one arithmetic
(:func:`rotorkernel.model.rk4_terms`, no contraction, explicit FMAs), each
cell's result is bitwise the scalar sweep's, whatever the batch, the lane's
position or its neighbours (tested).
"""

from __future__ import annotations

import numpy as np

from .ensemble import refined_point
from .integrate import SweepResult, _check_numerics, _check_refinement, _check_state, _s_values
from .model import C_DAMP, N_COEF, POWER_MIXED, coefficients, mixable, model_array, power_mode
from .params import N_STATE, ModelParams
from .refine import TOLERANCE, step_levels
from .status import CONTINUED, DIVERGED, NOT_RUN, OK, RESTARTED, Status

__all__ = ["sweep_lanes"]


def _cells(u0s, zeta0s, restart_states, restarted):
    """The checked per-cell inputs: (starts, zeta0s, restart states, restarted flags)."""
    u0s = np.atleast_2d(np.asarray(u0s, dtype=np.float64))
    starts = np.array([_check_state(f"u0s[{k}]", u) for k, u in enumerate(u0s)])
    k_cells = starts.shape[0]
    restart = starts.copy() if restart_states is None else np.array(
        [_check_state(f"restart_states[{k}]", u) for k, u in enumerate(np.atleast_2d(restart_states))])
    flags = np.zeros(k_cells, dtype=bool) if restarted is None else np.array(restarted, dtype=bool).reshape(-1)
    zetas = np.asarray(zeta0s, dtype=np.float64).reshape(-1)
    if not (zetas.size == k_cells == restart.shape[0] == flags.size):
        raise ValueError(f"u0s has {k_cells} rows, zeta0s {zetas.size}, restart_states {restart.shape[0]}, "
                         f"restarted {flags.size}: give one per cell")
    return starts, zetas, restart, flags


def _exponents(p, k_cells: int) -> np.ndarray:
    """Each cell's exponent (K,), from one ``p`` or one per cell."""
    ps = np.asarray(p, dtype=np.float64).reshape(-1)
    if ps.size == 1:
        ps = np.full(k_cells, ps[0])
    if ps.size != k_cells:
        raise ValueError(f"p has {ps.size} values for {k_cells} cells: give one p, or one per cell")
    return ps


def _lane_mode(ps: np.ndarray, specialise: bool) -> int:
    """The power-law mode of the lane kernel for cells of exponents ``ps``."""
    if np.all(ps == ps[0]):
        return power_mode(float(ps[0]), specialise)
    odd = [float(x) for x in ps if not (specialise and mixable(x))]
    if odd:
        raise ValueError(f"p = {odd[0]!r} in a batch of cells with different p: cells of different p share "
                         "a batch only when every p is 0.5, 1, 2 or 3 (a closed-form power law, specialised); "
                         "sweep the others in batches of one p")
    return POWER_MIXED


def sweep_lanes(u0s, s_values, zeta0s, p, params: ModelParams = ModelParams(), *,
                steps_per_rev: int = 600, transient_revs: int = 1000, record_revs: int = 100,
                lyapunov: bool = True, restart_states=None, restarted=None,
                specialise: bool = True, max_steps_per_rev: int | None = None,
                tolerance: float = TOLERANCE, after_divergence: str = "initial") -> tuple[SweepResult, ...]:
    """Sweep ``s_values`` upward for the K cells (``u0s[k]``, ``zeta0s[k]``), one SIMD lane each.

    Parameters are those of :func:`rotorkernel.integrate.sweep`, one per cell where they
    differ: ``u0s`` (K, 10), ``zeta0s`` (K,), ``p`` one for all or (K,) (different ones only
    among 0.5, 1, 2, 3), ``restart_states`` (K, 10) (default ``u0s``), ``restarted`` (K,) bool
    (default all False). Returns one :class:`SweepResult` per cell,
    bitwise the one ``sweep`` gives for that cell alone.
    """
    starts, zetas, restart, flags = _cells(u0s, zeta0s, restart_states, restarted)
    k_cells = starts.shape[0]
    s_arr = _s_values(s_values)
    ps = _exponents(p, k_cells)
    for z, pk in zip(zetas, ps):
        _check_numerics(float(z), float(pk), steps_per_rev, "record_revs", record_revs, 1)
    _check_numerics(float(zetas[0]), float(ps[0]), steps_per_rev, "transient_revs", transient_revs, 0)
    mode = _lane_mode(ps, specialise)
    _check_refinement(tolerance, after_divergence)
    n0 = int(steps_per_rev)
    n_max = n0 << (step_levels(n0, n0 if max_steps_per_rev is None else max_steps_per_rev) - 1)
    n_s, record = s_arr.size, int(record_revs)
    section = np.full((k_cells, n_s, record, N_STATE), np.nan)
    final = np.full((k_cells, n_s, N_STATE), np.nan)
    start = np.full((k_cells, n_s, N_STATE), np.nan)
    status = np.full((k_cells, n_s), NOT_RUN, dtype=np.int8)
    lyap = np.full((k_cells, n_s), np.nan)
    used = np.zeros((k_cells, n_s), dtype=np.int32)
    err = np.full((k_cells, n_s), np.nan)
    model = model_array(params)
    lane_p = ps if mode == POWER_MIXED else float(ps[0])
    after = CONTINUED if after_divergence == "continue" else RESTARTED
    coefs = np.empty((k_cells, N_COEF))
    for i, s in enumerate(s_arr):
        for k in range(k_cells):  # only the damping depends on zeta0
            coefficients(model, float(s), float(zetas[k]), float(ps[k]), coefs[k])
        start[:, i] = starts
        sec, fin, st, lam, e, n_used, _ = refined_point(starts, coefs[0], coefs[:, C_DAMP].copy(), n0, n_max,
                                                        int(transient_revs), record, lyapunov, lane_p, mode,
                                                        float(params.b), float(tolerance))
        used[:, i], err[:, i] = n_used, e
        ok = st == OK
        status[:, i] = np.where(ok, np.where(flags, after, OK), DIVERGED)
        section[ok, i], final[ok, i], lyap[ok, i] = sec[ok], fin[ok], lam[ok]
        starts = np.where(ok[:, None], fin, starts if after_divergence == "continue" else restart)
        flags = ~ok
    steps = n_s * (int(transient_revs) + record) * n0
    out = []
    for k in range(k_cells):
        converged = (status[k] != DIVERGED) & (err[k] <= tolerance)
        code = DIVERGED if np.any(status[k] == DIVERGED) else OK
        out.append(SweepResult(s_arr.copy(), section[k], final[k], start[k], status[k], lyap[k], steps,
                               used[k], err[k], used[k] > n0, converged, float(tolerance), Status(code)))
    return tuple(out)
