"""One refinement level of many trajectories in SIMD lanes: the compiled attempt of :mod:`rotorkernel.ensemble`.

:func:`attempt_kernel` integrates the lanes loaded in a (10, L) array through one level of the
refinement rule of :mod:`rotorkernel.refine` (transient with its checkpoints, Lyapunov companions,
record, the end's error check), each lane on its own; :func:`attempt_for` gives it for one power-law
mode, so that it links that mode's lane kernel alone and stays in numba's cache. The Python side
(padding, levels, results) is :mod:`rotorkernel.ensemble`'s.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from .lanes import advance_lanes, named_for_mode
from .refine import CHECK_EVERY, CHECK_FIRST
from .status import DIVERGED, OK
from .vecmath import KERNEL_FLAGS


@njit(**KERNEL_FLAGS)
def attempt_kernel(u, v, w, alive, valive, walive, n, transient, record, lyap_d0, warmup, direction, fc, fs,
                   fc2, fs2, coef, damp, p, comps, tolerance, last, section, final, status, lyap, err, check,
                   stop_rev, mode):
    """One refinement level for the K = section.shape[0] lanes loaded in ``u`` (10, L).

    ``mode`` is the power-law mode, a compile-time constant (called through
    :func:`attempt_for`), so the lane kernel of that mode alone is linked
    (``lanes.advance_lanes``); ``v`` (10, L) holds the companions, ``w`` (10, L) is scratch
    for the checkpoints' 2n revolution; ``coef`` (N_COEF,)
    the lanes' shared coefficients and ``damp`` (L,) each lane's damping coefficient
    (its companion's too); ``alive`` is True for the K real lanes, False for padding. Fills the NaN-initialised outputs (section,
    final, lyap, err) and ``status``; ``check`` (K,), zero-initialised, receives each lane's
    largest checkpoint estimate above ``tolerance``
    (:mod:`rotorkernel.refine`); unless ``last``, a lane that misses the tolerance at a checkpoint
    stops there (status OK, err its check, no section; ``stop_rev`` (K,) receives the revolution), and
    the attempt ends when every lane has stopped. Returns the number of diverged lanes.
    """
    n_lanes = section.shape[0]
    lok = lyap_d0 > 0.0
    warm = min(warmup, transient) if lok else 0
    alone = transient - warm
    done = 0
    running = n_lanes  # lanes still integrating after the last checkpoint (stopped: stop_rev > 0)
    for r in range(CHECK_FIRST, alone, CHECK_EVERY):
        advance_lanes(u, alive, r - done, n, fc, fs, coef, damp, p, mode)
        done = r
        for m in range(u.shape[1]):
            valive[m] = alive[m]
            walive[m] = alive[m]
            for i in range(10):
                v[i, m] = u[i, m]
                w[i, m] = u[i, m]
        advance_lanes(v, valive, 1, n, fc, fs, coef, damp, p, mode)
        advance_lanes(w, walive, 1, 2 * n, fc2, fs2, coef, damp, p, mode)
        running = 0
        for m in range(n_lanes):
            if not alive[m]:
                continue
            e = np.inf
            if valive[m] and walive[m]:
                e = 0.0
                for i in comps:
                    e = max(e, abs(v[i, m] - w[i, m]))
            if not e <= tolerance:
                check[m] = max(check[m], e)
                if not last:
                    alive[m] = False
                    status[m] = OK
                    err[m] = check[m]
                    stop_rev[m] = r
                    continue
            running += 1
        if running == 0:
            break
    n_div = 0
    if running == 0:  # every lane stopped at a checkpoint or diverged before one: nothing left to run
        for m in range(n_lanes):
            if stop_rev[m] == 0:
                status[m] = DIVERGED
                n_div += 1
        return n_div
    advance_lanes(u, alive, alone - done, n, fc, fs, coef, damp, p, mode)
    for m in range(u.shape[1]):
        valive[m] = alive[m] and lok
        for i in range(10):
            v[i, m] = u[i, m] + lyap_d0 * direction[i]
    for m in range(n_lanes):
        if stop_rev[m] == 0:
            lyap[m] = 0.0
    for r in range(warm + record):
        advance_lanes(u, alive, 1, n, fc, fs, coef, damp, p, mode)
        if lok:
            advance_lanes(v, valive, 1, n, fc, fs, coef, damp, p, mode)
        for m in range(n_lanes):
            if not alive[m]:
                valive[m] = False
                continue
            if r >= warm:
                for i in range(10):
                    section[m, r - warm, i] = u[i, m]
            if not valive[m]:
                continue
            d2 = 0.0
            for i in range(10):
                d2 += (v[i, m] - u[i, m]) ** 2
            d = math.sqrt(d2)
            if not (d > 0.0 and math.isfinite(d)):
                valive[m] = False
                continue
            if r >= warm:
                lyap[m] += math.log(d / lyap_d0)
            g = lyap_d0 / d
            for i in range(10):
                v[i, m] = u[i, m] + g * (v[i, m] - u[i, m])
    for m in range(n_lanes):
        if stop_rev[m] > 0:
            continue  # stopped at a checkpoint
        if alive[m]:
            status[m] = OK
            for i in range(10):
                final[m, i] = u[i, m]
            lyap[m] = lyap[m] / record if valive[m] else np.nan
        else:
            status[m] = DIVERGED
            n_div += 1
            lyap[m] = np.nan
            section[m, :, :] = np.nan
    # error estimate: one revolution from the final state with n and with 2n steps
    for m in range(u.shape[1]):
        valive[m] = alive[m]
        for i in range(10):
            v[i, m] = u[i, m]
    advance_lanes(u, alive, 1, n, fc, fs, coef, damp, p, mode)
    advance_lanes(v, valive, 1, 2 * n, fc2, fs2, coef, damp, p, mode)
    for m in range(n_lanes):
        if status[m] != OK or stop_rev[m] > 0:
            continue
        if not (alive[m] and valive[m]):
            err[m] = np.inf
            continue
        e = 0.0
        for i in comps:
            e = max(e, abs(u[i, m] - v[i, m]))
        err[m] = max(e, check[m])
    return n_div


def _make_attempt(mode):
    """:func:`attempt_kernel` with the power-law ``mode`` a free variable (a constant to numba)."""

    @njit(**KERNEL_FLAGS)
    @named_for_mode(mode)
    def attempt(u, v, w, alive, valive, walive, n, transient, record, lyap_d0, warmup, direction, fc, fs,
                fc2, fs2, coef, damp, p, comps, tolerance, last, section, final, status, lyap, err, check,
                stop_rev):
        return attempt_kernel(u, v, w, alive, valive, walive, n, transient, record, lyap_d0, warmup, direction,
                              fc, fs, fc2, fs2, coef, damp, p, comps, tolerance, last, section, final, status,
                              lyap, err, check, stop_rev, mode)

    return attempt


@lru_cache(maxsize=None)
def attempt_for(mode: int):
    """The attempt kernel of power-law ``mode``: ``attempt(u, v, ..., err)``, the arguments of
    :func:`attempt_kernel` but ``mode``. It is in numba's cache (its closure holds an int, its
    signature plain arrays) and links the lane kernel of ``mode`` alone."""
    return _make_attempt(mode)
