"""Benettin's estimate of the largest Lyapunov exponent of a map, written once.

:func:`benettin_for` compiles the method for any map given as a numba function
``step(ctx, x, out) -> Status`` (write the image of ``x`` into ``out``; ``ctx``
carries the map's parameters). The rotor sweep
(:func:`rotorkernel.refine.attempt`) uses it with the stroboscopic map, one RK4
revolution per iteration (:func:`rotorkernel.revolution.revolution`);
:func:`map_lyapunov` uses the same code for maps with known exponents, which is
how the method is validated.

Method: a companion point starts ``d0`` away from ``x`` along a fixed
direction; after every iteration the separation d is measured and the companion
is pulled back to distance ``d0`` along it. The first ``n_warm`` iterations turn
the separation into the most unstable direction and are not averaged; the
exponent is the mean of log(d / d0) over the next ``n_iter`` iterations (units:
1 / iteration).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from .status import OK
from .vecmath import named_after

#: Initial separation of Benettin's companion (state-vector norm). Small enough
#: to stay in the linear regime over one revolution of the rotor, large enough
#: (1e8 x machine epsilon) that round-off does not swamp the difference.
LYAPUNOV_D0 = 1e-8


def unit_direction(dim: int) -> np.ndarray:
    """The fixed initial separation direction: all ``dim`` components equal, unit norm.

    Fixed (not random) so the estimate is deterministic and independent of how a
    sweep is segmented.
    """
    return np.full(dim, 1.0 / math.sqrt(dim))


@lru_cache(maxsize=None)
def benettin_for(step):
    """Benettin's method for the map ``step``: a compiled function

    ``benettin(ctx, x, n_warm, n_iter, d0, direction, orbit, y, fx, fy) -> (status, exponent)``

    that iterates ``x`` ``n_warm + n_iter`` times with the companion. ``x`` is
    overwritten with the last iterate; row r of ``orbit`` (n_iter, dim) receives
    the (n_warm + r + 1)-th iterate. ``y``, ``fx``, ``fy`` are scratch buffers of
    x's size. With ``d0 <= 0`` there is no companion. The status is OK, or the
    first other status ``step`` returned for ``x`` (the orbit failed; the
    iteration stops there). The exponent is NaN when there is no companion, the
    orbit failed, or the companion failed (its step did not return OK, or the
    separation was zero or not finite).

    The map is bound at compile time (a closure, not a function argument), so a
    kernel that calls the result can still be cached on disk.
    """

    @njit(cache=True, nogil=True, error_model="numpy")
    @named_after(step.__name__)
    def benettin(ctx, x, n_warm, n_iter, d0, direction, orbit, y, fx, fy):
        dim = x.shape[0]
        track = d0 > 0.0
        if track:
            for i in range(dim):
                y[i] = x[i] + d0 * direction[i]
        total = 0.0
        for r in range(n_warm + n_iter):
            st = step(ctx, x, fx)
            if st != OK:
                return st, np.nan
            for i in range(dim):
                x[i] = fx[i]
            if r >= n_warm:
                for i in range(dim):
                    orbit[r - n_warm, i] = x[i]
            if track:
                st_y = step(ctx, y, fy)
                d2 = 0.0
                for i in range(dim):
                    d2 += (fy[i] - x[i]) ** 2
                d = math.sqrt(d2)
                if st_y != OK or not (d > 0.0 and math.isfinite(d)):
                    track = False
                else:
                    if r >= n_warm:
                        total += math.log(d / d0)
                    g = d0 / d
                    for i in range(dim):
                        y[i] = x[i] + g * (fy[i] - x[i])
        if not track:
            return OK, np.nan
        return OK, total / n_iter

    return benettin


@lru_cache(maxsize=None)
def _map_lyapunov_for(step):
    benettin = benettin_for(step)

    @njit(cache=True, nogil=True, error_model="numpy")
    @named_after(step.__name__)
    def run(ctx, x, n_discard, n_warm, n_iter, d0, direction, orbit, y, fx, fy):
        for _ in range(n_discard):
            st = step(ctx, x, fx)
            if st != OK:
                return st, np.nan
            for i in range(x.shape[0]):
                x[i] = fx[i]
        return benettin(ctx, x, n_warm, n_iter, d0, direction, orbit, y, fx, fy)

    return run


def map_lyapunov(step, x0, n_iter: int, *, ctx=0.0, n_discard: int = 0, n_warm: int = 0,
                 d0: float = LYAPUNOV_D0) -> float:
    """Largest Lyapunov exponent (per iteration) of the map ``step`` from ``x0``; NaN if it fails.

    Parameters
    ----------
    step : numba ``@njit`` function ``step(ctx, x, out)`` writing the image of ``x``
        into ``out`` and returning a :class:`rotorkernel.status.Status` (OK unless the map failed).
    x0 : initial point (float64 array).
    n_iter : iterations averaged; before them ``n_discard`` iterations are skipped
        without a companion and ``n_warm`` with one (see the module docstring).
    ctx : the map's parameters, passed to ``step`` unchanged (any numba-typable value).
    d0 : separation the companion is renormalised to after every iteration.
    """
    x = np.array(x0, dtype=np.float64).reshape(-1)
    if n_iter < 1:
        raise ValueError(f"n_iter = {n_iter!r}: must be >= 1")
    if n_discard < 0 or n_warm < 0:
        raise ValueError(f"n_discard = {n_discard!r}, n_warm = {n_warm!r}: must be >= 0")
    n = x.shape[0]
    orbit = np.empty((int(n_iter), n))
    _, lam = _map_lyapunov_for(step)(ctx, x, int(n_discard), int(n_warm), int(n_iter), float(d0),
                           unit_direction(n), orbit, np.empty(n), np.empty(n), np.empty(n))
    return float(lam)
