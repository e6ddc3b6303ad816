"""Whole revolutions of fixed-step RK4: forcing tables, the stroboscopic map, trajectories.

Every kernel here starts at forcing phase tau = 0 and integrates whole
revolutions of ``n`` steps (h = 2 pi / n), reading the forcing ``b cos tau``,
``b sin tau`` from a table filled at every half step (:func:`forcing_table`).
A run stops at the first step where eps leaves (0, 1), or at the end of a
revolution whose state is not finite, and reports DIVERGED.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from .model import rk4_step
from .params import IEPS, N_STATE
from .status import DIVERGED, OK


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def load_state(a):
    """The state array ``a`` as a 10-tuple (kept in registers by the compiler)."""
    return (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9])


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def store_state(u, a):
    """Write the state tuple ``u`` into the array ``a``."""
    for i in range(N_STATE):
        a[i] = u[i]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def is_finite(u):
    """True when every component of the state tuple ``u`` is finite."""
    for i in range(N_STATE):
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


@lru_cache(maxsize=8)
def forcing_ladder(b: float, steps_per_rev: int, levels: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forcing tables of ``levels`` step counts steps_per_rev x 2^k, k = 0 .. levels-1, end to end.

    Returns read-only (cos, sin, offsets): the table of level k is
    ``cos[offsets[k]:offsets[k + 1]]``, exactly the table :func:`forcing_table`
    fills for that step count (so a refined point is the same computation as a
    fixed-step run at its step count). Made once per process for each
    (b, steps_per_rev, levels) and shared: about 32 bytes x the largest step count.
    """
    sizes = [2 * (steps_per_rev << k) + 1 for k in range(levels)]
    offsets = np.concatenate(([0], np.cumsum(sizes))).astype(np.int64)
    fc = np.empty(offsets[-1])
    fs = np.empty(offsets[-1])
    for k in range(levels):
        forcing_table(b, steps_per_rev << k, fc[offsets[k]:offsets[k + 1]], fs[offsets[k]:offsets[k + 1]])
    for a in (fc, fs, offsets):
        a.flags.writeable = False
    return fc, fs, offsets


@njit(cache=True, nogil=True, error_model="numpy")
def advance(u, revs, n, fc, fs, c, p, mode):
    """Integrate ``revs`` whole revolutions of ``n`` steps from tau = 0; returns (state, status)."""
    h = 2.0 * math.pi / n
    for _ in range(revs):
        for k in range(n):
            j = 2 * k
            u = rk4_step(u, h, fc[j], fs[j], fc[j + 1], fs[j + 1], fc[j + 2], fs[j + 2], c, p, mode)
            e = u[IEPS]
            if not (e > 0.0 and e < 1.0):
                return u, DIVERGED
        if not is_finite(u):
            return u, DIVERGED
    return u, OK


@njit(cache=True, nogil=True, error_model="numpy")
def revolution(ctx, x, out):
    """The stroboscopic map as a :func:`rotorkernel.lyapunov.benettin` step.

    ``ctx = (n, fc, fs, c, p, mode)``; writes the state one revolution after
    ``x`` into ``out`` and returns its status.
    """
    n, fc, fs, c, p, mode = ctx
    u, st = advance(load_state(x), 1, n, fc, fs, c, p, mode)
    store_state(u, out)
    return st


@njit(cache=True, nogil=True, error_model="numpy")
def trajectory_kernel(u0, n, revs, fc, fs, c, p, mode, out):
    """Fill ``out`` (revs*n + 1, 10) with the state after every step; rows after a divergence stay untouched."""
    h = 2.0 * math.pi / n
    u = load_state(u0)
    store_state(u, out[0])
    row = 1
    for _ in range(revs):
        for k in range(n):
            j = 2 * k
            u = rk4_step(u, h, fc[j], fs[j], fc[j + 1], fs[j + 1], fc[j + 2], fs[j + 2], c, p, mode)
            e = u[IEPS]
            if not (e > 0.0 and e < 1.0 and is_finite(u)):
                return DIVERGED
            store_state(u, out[row])
            row += 1
    return OK
