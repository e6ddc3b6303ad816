"""Benettin's estimate of the largest Lyapunov exponent of a map.

The rotor sweep (:func:`rotorkernel.integrate.sweep_kernel`) applies this method
to the stroboscopic map, one revolution at a time. :func:`map_lyapunov` is the
same algorithm for any map given as a numba function ``step(x, out)``; it is
what the method is validated on (maps with known exponents).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .integrate import LYAPUNOV_D0


@njit(cache=True, nogil=True, error_model="numpy")
def _map_lyapunov(step, x0, n_iter, n_discard, d0, direction, x, y, fx, fy):
    for i in range(x0.shape[0]):
        x[i] = x0[i]
    for _ in range(n_discard):
        step(x, fx)
        x[:] = fx
    for i in range(x.shape[0]):
        y[i] = x[i] + d0 * direction[i]
    total = 0.0
    for _ in range(n_iter):
        step(x, fx)
        step(y, fy)
        d = 0.0
        for i in range(x.shape[0]):
            d += (fy[i] - fx[i]) ** 2
        d = math.sqrt(d)
        if not (d > 0.0 and math.isfinite(d)):
            return np.nan
        total += math.log(d / d0)
        g = d0 / d
        for i in range(x.shape[0]):
            x[i] = fx[i]
            y[i] = fx[i] + g * (fy[i] - fx[i])
    return total / n_iter


def map_lyapunov(step, x0, n_iter: int, *, n_discard: int = 0, d0: float = LYAPUNOV_D0) -> float:
    """Largest Lyapunov exponent (per iteration) of the map ``step`` from ``x0``.

    Parameters
    ----------
    step : numba ``@njit`` function ``step(x, out)`` writing the image of ``x`` into ``out``.
    x0 : initial point (float64 array).
    n_iter : iterations averaged; ``n_discard`` iterations are skipped first.
    d0 : separation the companion orbit is renormalised to after every iteration.
    """
    x0 = np.ascontiguousarray(x0, dtype=np.float64).reshape(-1)
    if n_iter < 1:
        raise ValueError(f"n_iter = {n_iter!r}: must be >= 1")
    n = x0.shape[0]
    direction = np.full(n, 1.0 / math.sqrt(n))
    bufs = [np.empty(n) for _ in range(4)]
    return float(_map_lyapunov(step, x0, int(n_iter), int(n_discard), float(d0), direction, *bufs))
