"""Benettin's method on maps with known exponents, and the same code in the sweep."""

import math

import numpy as np
import pytest
from numba import njit

from rotorkernel import OK, DIVERGED, ModelParams, sweep
from rotorkernel.integrate import LYAPUNOV_D0, LYAPUNOV_DIRECTION, LYAPUNOV_WARMUP_REVS
from rotorkernel.lyapunov import map_lyapunov
from rotorkernel.model import N_COEF, coefficients, model_array, power_mode
from rotorkernel.revolution import forcing_ladder, revolution


@njit(cache=True)
def logistic4(ctx, x, out):
    out[0] = 4.0 * x[0] * (1.0 - x[0])
    return OK


@njit(cache=True)
def contracting(ctx, x, out):
    # linear map with eigenvalues 0.5 and 0.25: largest exponent ln 0.5
    out[0] = 0.5 * x[0] + 0.1 * x[1]
    out[1] = 0.25 * x[1]
    return OK


@njit(cache=True)
def henon(ctx, x, out):
    a, b = ctx
    out[0] = 1.0 - a * x[0] * x[0] + x[1]
    out[1] = b * x[0]
    return OK


@njit(cache=True)
def escaping(ctx, x, out):
    # doubling map that reports failure once the orbit leaves [0, ctx]
    out[0] = 2.0 * x[0]
    return OK if out[0] <= ctx else DIVERGED


def test_logistic_r4_exponent_is_ln2():
    lam = map_lyapunov(logistic4, np.array([0.1234]), 20000, n_discard=100)
    assert lam == pytest.approx(math.log(2.0), abs=0.02)


def test_contracting_linear_map():
    lam = map_lyapunov(contracting, np.array([0.3, -0.2]), 200)
    assert lam == pytest.approx(math.log(0.5), abs=1e-3)
    # warm-up iterations turn the companion into the leading direction first: no bias
    warm = map_lyapunov(contracting, np.array([0.3, -0.2]), 20, n_warm=40)
    assert warm == pytest.approx(math.log(0.5), abs=1e-9)


def test_henon_map_known_exponent():
    # published value of the largest exponent of the Henon map (a=1.4, b=0.3): 0.419
    lam = map_lyapunov(henon, np.array([0.1, 0.1]), 50000, ctx=(1.4, 0.3), n_discard=1000)
    assert lam == pytest.approx(0.419, abs=0.01)


def test_failing_map_gives_nan():
    assert math.isnan(map_lyapunov(escaping, np.array([1.0]), 50, ctx=1e3))
    assert map_lyapunov(escaping, np.array([1.0]), 5, ctx=1e3) == pytest.approx(math.log(2.0), abs=1e-6)


def test_rejects_no_iterations():
    with pytest.raises(ValueError, match="n_iter"):
        map_lyapunov(logistic4, np.array([0.2]), 0)


def test_sweep_exponent_is_benettin_on_the_stroboscopic_map():
    """The sweep's exponent is map_lyapunov of the kernel's own one-revolution map, bit for bit."""
    u0 = np.array([0.0, 0.0, -0.42, 0.0, 0.3, 0.0, -1.4, 0.0, 0.5, 0.8])
    s, zeta0, p, n, transient, record = 2.35, 0.05, 3.0, 200, 30, 12
    params = ModelParams()
    res = sweep(u0, [s], zeta0, p, params, steps_per_rev=n, transient_revs=transient, record_revs=record)
    head = sweep(u0, [s], zeta0, p, params, steps_per_rev=n, transient_revs=transient - LYAPUNOV_WARMUP_REVS - 1,
                 record_revs=1, lyapunov=False)
    coef = np.empty(N_COEF)
    coefficients(model_array(params), s, zeta0, p, coef)
    fc, fs, _ = forcing_ladder(params.b, n, 1)
    ctx = (n, fc, fs, coef, p, power_mode(p))
    lam = map_lyapunov(revolution, head.final_state[0], record, ctx=ctx, n_warm=LYAPUNOV_WARMUP_REVS)
    assert np.isfinite(res.lyapunov[0])
    assert lam == res.lyapunov[0]
    assert LYAPUNOV_D0 == 1e-8 and LYAPUNOV_DIRECTION.shape == (10,)
