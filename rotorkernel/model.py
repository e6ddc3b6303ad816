"""Right-hand side of the rotor-bearing-damper model and one classical RK4 step.

Kernel contract (holds for every numba function in :mod:`rotorkernel`)
---------------------------------------------------------------------
* ``@njit(cache=True, nogil=True, error_model="numpy")``: compiled once per
  machine and cached on disk; the GIL is released so threads can share a
  process; floating-point errors give inf/NaN instead of raising.
* Arguments are numpy arrays (float64; int8/int32 for status and count
  buffers) and float64, int64 or bool scalars, never Python objects (a map's
  ``ctx`` is a tuple of such values). Benettin's method is compiled once per map
  by :func:`rotorkernel.lyapunov.benettin_for` (the map is bound as a closure,
  so callers stay cacheable). Thin typed wrappers (:mod:`rotorkernel.integrate`)
  turn frozen parameter objects into arrays, allocate every output and check
  inputs.
* Kernels fill caller-allocated buffers and return a status code
  (:class:`rotorkernel.status.Status`, alone or with the values they compute);
  they never raise for a numerical failure.
* No allocation inside a step loop. The state travels as a 10-tuple of floats
  so the compiler keeps it in registers.

Equations (dimensionless, prime = d/dtau, tau = omega t; see docs/model.md):

    x0'' = -C f(x0') - Pk/(Pm s^2) x0 + gx/(2 Pm s^2)
    y0'' = -C f(y0') - Pk/(Pm s^2) y0 + gy/(2 Pm s^2) - Pr/s^2
    x2'' = -(2 zeta2/s) x2' - gx/s^2 + b cos tau
    y2'' = -(2 zeta2/s) y2' - gy/s^2 + b sin tau - Pr/s^2
    eps' = alpha [pi q^(5/2) V + 4 eps q^2 W] / (s D)
    phi' = 1/2 + alpha [4 eps q^2 V + pi (1 + 2 eps^2) q^(3/2) W] / (s eps D)

with f(v) = sgn(v)|v|^p, q = 1 - eps^2, D = pi^2 (1 + 2 eps^2) - 16 eps^2,
gx = x2 - x0 - eps sin(phi), gy = y2 - y0 + eps cos(phi),
V = dx sin(phi) - dy cos(phi) - eps, W = dx cos(phi) + dy sin(phi),
C = (2 zeta0/s) sqrt(Pk/Pm) (gamma s)^(p-1).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .params import ModelParams

PI = math.pi
PI2 = math.pi * math.pi

#: Power-law modes: the exponents the study uses get a closed form, any other
#: p > 0 takes the general ``|v|**p`` path.
POWER_GENERAL, POWER_HALF, POWER_ONE, POWER_TWO, POWER_THREE = 0, 1, 2, 3, 4
_SPECIAL_POWERS = {0.5: POWER_HALF, 1.0: POWER_ONE, 2.0: POWER_TWO, 3.0: POWER_THREE}

#: Layout of the per-s coefficient array built by :func:`coefficients`.
(C_DAMP, C_K0, C_G0, C_PR, C_D2, C_K2, C_AS, N_COEF) = range(8)


def power_mode(p: float, specialise: bool = True) -> int:
    """The power-law mode for exponent ``p`` (``POWER_GENERAL`` unless specialised)."""
    if not specialise:
        return POWER_GENERAL
    return _SPECIAL_POWERS.get(float(p), POWER_GENERAL)


def model_array(params: ModelParams) -> np.ndarray:
    """``params`` as the float64 array ``[Pm, Pk, Pr, b, alpha, zeta2, gamma]`` the kernels take."""
    return np.array(
        [params.Pm, params.Pk, params.Pr, params.b, params.alpha, params.zeta2, params.gamma],
        dtype=np.float64,
    )


@njit(cache=True, nogil=True, error_model="numpy")
def coefficients(model, s, zeta0, p, out):
    """Fill ``out`` (length N_COEF) with the coefficients that are constant at speed ratio s."""
    pm, pk, pr, alpha, zeta2, gamma = model[0], model[1], model[2], model[4], model[5], model[6]
    inv_s2 = 1.0 / (s * s)
    out[C_DAMP] = (2.0 * zeta0 / s) * math.sqrt(pk / pm) * (gamma * s) ** (p - 1.0)
    out[C_K0] = pk / pm * inv_s2
    out[C_G0] = 0.5 / pm * inv_s2
    out[C_PR] = pr * inv_s2
    out[C_D2] = 2.0 * zeta2 / s
    out[C_K2] = inv_s2
    out[C_AS] = alpha / s


@njit(cache=True, nogil=True, error_model="numpy", inline="always", fastmath={"contract"})
def power_law(v, p, mode):
    """sgn(v) |v|^p, in closed form for the specialised exponents."""
    if mode == POWER_THREE:
        return v * v * v
    if mode == POWER_TWO:
        return v * abs(v)
    if mode == POWER_ONE:
        return v
    if mode == POWER_HALF:
        return math.copysign(math.sqrt(abs(v)), v)
    return math.copysign(abs(v) ** p, v)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", fastmath={"contract"})
def rhs(u, fx, fy, c, p, mode):
    """du/dtau at state ``u`` (10-tuple) with forcing ``fx = b cos tau``, ``fy = b sin tau``.

    ``c`` is the coefficient array from :func:`coefficients`. Returns a 10-tuple.
    """
    x0, vx0, y0, vy0, x2, vx2, y2, vy2, eps, phi = u
    sp = math.sin(phi)
    cp = math.cos(phi)
    dx = x2 - x0
    dy = y2 - y0
    gx = dx - eps * sp
    gy = dy + eps * cp
    damp = c[C_DAMP]
    k0 = c[C_K0]
    g0 = c[C_G0]
    pr = c[C_PR]
    k2 = c[C_K2]
    d2 = c[C_D2]
    a_s = c[C_AS]
    ax0 = -damp * power_law(vx0, p, mode) - k0 * x0 + g0 * gx
    ay0 = -damp * power_law(vy0, p, mode) - k0 * y0 + g0 * gy - pr
    ax2 = -d2 * vx2 - k2 * gx + fx
    ay2 = -d2 * vy2 - k2 * gy + fy - pr
    e2 = eps * eps
    q = 1.0 - e2
    sq = math.sqrt(q)
    one2 = 1.0 + 2.0 * e2
    # one division for both equations: t = alpha / (s eps D)
    t = a_s / (eps * (PI2 * one2 - 16.0 * e2))
    vv = dx * sp - dy * cp - eps
    ww = dx * cp + dy * sp
    deps = q * q * (PI * sq * vv + 4.0 * eps * ww) * (eps * t)
    dphi = 0.5 + q * (4.0 * eps * q * vv + PI * one2 * sq * ww) * t
    return (vx0, ax0, vy0, ay0, vx2, ax2, vy2, ay2, deps, dphi)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", fastmath={"contract"})
def _axpy(u, k, a):
    return (
        u[0] + a * k[0], u[1] + a * k[1], u[2] + a * k[2], u[3] + a * k[3], u[4] + a * k[4],
        u[5] + a * k[5], u[6] + a * k[6], u[7] + a * k[7], u[8] + a * k[8], u[9] + a * k[9],
    )


@njit(cache=True, nogil=True, error_model="numpy", inline="always", fastmath={"contract"})
def rk4_step(u, h, fx0, fy0, fxm, fym, fx1, fy1, c, p, mode):
    """One classical RK4 step of size ``h``; forcing at the start, middle and end of the step."""
    h2 = 0.5 * h
    k1 = rhs(u, fx0, fy0, c, p, mode)
    k2 = rhs(_axpy(u, k1, h2), fxm, fym, c, p, mode)
    k3 = rhs(_axpy(u, k2, h2), fxm, fym, c, p, mode)
    k4 = rhs(_axpy(u, k3, h), fx1, fy1, c, p, mode)
    w = h / 6.0
    return (
        u[0] + w * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
        u[1] + w * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
        u[2] + w * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
        u[3] + w * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
        u[4] + w * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
        u[5] + w * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]),
        u[6] + w * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6]),
        u[7] + w * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7]),
        u[8] + w * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8]),
        u[9] + w * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9]),
    )
