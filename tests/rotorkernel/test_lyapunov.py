"""Benettin's method on maps with known exponents."""

import math

import numpy as np
import pytest
from numba import njit

from rotorkernel.lyapunov import map_lyapunov


@njit(cache=True)
def logistic4(x, out):
    out[0] = 4.0 * x[0] * (1.0 - x[0])


@njit(cache=True)
def contracting(x, out):
    # linear map with eigenvalues 0.5 and 0.25: largest exponent ln 0.5
    out[0] = 0.5 * x[0] + 0.1 * x[1]
    out[1] = 0.25 * x[1]


@njit(cache=True)
def henon(x, out):
    out[0] = 1.0 - 1.4 * x[0] * x[0] + x[1]
    out[1] = 0.3 * x[0]


def test_logistic_r4_exponent_is_ln2():
    lam = map_lyapunov(logistic4, np.array([0.1234]), 20000, n_discard=100)
    assert lam == pytest.approx(math.log(2.0), abs=0.02)


def test_contracting_linear_map():
    lam = map_lyapunov(contracting, np.array([0.3, -0.2]), 200)
    assert lam == pytest.approx(math.log(0.5), abs=1e-3)


def test_henon_map_known_exponent():
    # published value of the largest exponent of the Henon map (a=1.4, b=0.3): 0.419
    lam = map_lyapunov(henon, np.array([0.1, 0.1]), 50000, n_discard=1000)
    assert lam == pytest.approx(0.419, abs=0.01)


def test_rejects_no_iterations():
    with pytest.raises(ValueError, match="n_iter"):
        map_lyapunov(logistic4, np.array([0.2]), 0)
