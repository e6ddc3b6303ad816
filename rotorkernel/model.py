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
* One arithmetic (:func:`rhs_terms`, :func:`rk4_terms`) for the scalar kernels
  and the lanes: no FMA contraction by the compiler, the fused multiply-adds
  written out, sin/cos (and ``|v|**p`` for a general p) from
  :mod:`rotorkernel.vecmath`, so a result has the same bits in every process and
  whether it was computed alone or in lanes.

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
from .vecmath import KERNEL_FLAGS, always_inline, fma, signed_power, sincos, sqrt_ieee

PI = math.pi
PI2 = math.pi * math.pi

#: Power-law modes: the exponents the study uses get a closed form, any other
#: p > 0 takes the general ``|v|**p`` path. ``POWER_MIXED`` is the lanes' mode for a batch whose
#: lanes have different closed-form exponents: every lane computes the four closed forms and keeps
#: its own p's, so it has the bits of that p's mode (:func:`power_law`).
POWER_GENERAL, POWER_HALF, POWER_ONE, POWER_TWO, POWER_THREE, POWER_MIXED = 0, 1, 2, 3, 4, 5
_SPECIAL_POWERS = {0.5: POWER_HALF, 1.0: POWER_ONE, 2.0: POWER_TWO, 3.0: POWER_THREE}

#: Layout of the per-s coefficient array built by :func:`coefficients`.
(C_DAMP, C_K0, C_G0, C_PR, C_D2, C_K2, C_AS, N_COEF) = range(8)


def power_mode(p: float, specialise: bool = True) -> int:
    """The power-law mode for exponent ``p`` (``POWER_GENERAL`` unless specialised)."""
    if not specialise:
        return POWER_GENERAL
    return _SPECIAL_POWERS.get(float(p), POWER_GENERAL)


def mixable(p: float) -> bool:
    """Whether exponent ``p`` has a closed form, so that its lanes can share a batch
    (``POWER_MIXED``) with lanes of another such p."""
    return float(p) in _SPECIAL_POWERS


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


@njit(**KERNEL_FLAGS)
def power_law(v, p, mode):
    """sgn(v) |v|^p, in closed form for the specialised exponents (else :func:`vecmath.signed_power`).

    ``POWER_MIXED``: ``p`` is the lane's own exponent, one of 0.5, 1, 2, 3; the four closed forms
    are computed (branch-free, so the lane loop stays vector code) and p's is selected, the very
    operations of p's own mode.
    """
    always_inline()
    if mode == POWER_MIXED:
        a = abs(v)
        half = math.copysign(math.sqrt(a), v)
        return half if p == 0.5 else (v if p == 1.0 else (v * a if p == 2.0 else v * v * v))
    if mode == POWER_THREE:
        return v * v * v
    if mode == POWER_TWO:
        return v * abs(v)
    if mode == POWER_ONE:
        return v
    if mode == POWER_HALF:
        return math.copysign(math.sqrt(abs(v)), v)
    return signed_power(v, p)


@njit(**KERNEL_FLAGS)
def rhs_terms(u, fx, fy, damp, k0, g0, pr, k2, d2, a_s, p, mode):
    """du/dtau at state ``u`` (10-tuple), the coefficients of :func:`coefficients` given one by one.

    The one arithmetic of the model, for the scalar kernels and the lanes
    (:mod:`rotorkernel.lanes`) alike: IEEE operations, the fused multiply-adds
    written out (:func:`vecmath.fma`), sin and cos from :func:`vecmath.sincos`,
    so a trajectory has the same bits whichever shape computes it.
    """
    always_inline()
    x0, vx0, y0, vy0, x2, vx2, y2, vy2, eps, phi = u
    sp, cp = sincos(phi)
    dx = x2 - x0
    dy = y2 - y0
    gx = fma(-eps, sp, dx)
    gy = fma(eps, cp, dy)
    ax0 = fma(g0, gx, fma(-k0, x0, -damp * power_law(vx0, p, mode)))
    ay0 = fma(g0, gy, fma(-k0, y0, -damp * power_law(vy0, p, mode))) - pr
    ax2 = fma(-k2, gx, fma(-d2, vx2, fx))
    ay2 = fma(-k2, gy, fma(-d2, vy2, fy - pr))
    e2 = eps * eps
    q = fma(-eps, eps, 1.0)
    sq = sqrt_ieee(q)
    one2 = fma(2.0, e2, 1.0)
    # one division for both equations: t = alpha / (s eps D)
    t = a_s / (eps * fma(PI2, one2, -16.0 * e2))
    vv = fma(dx, sp, fma(-dy, cp, -eps))
    ww = fma(dx, cp, dy * sp)
    deps = q * q * fma(PI * sq, vv, 4.0 * eps * ww) * (eps * t)
    dphi = fma(q * fma(4.0 * eps * q, vv, PI * one2 * sq * ww), t, 0.5)
    return (vx0, ax0, vy0, ay0, vx2, ax2, vy2, ay2, deps, dphi)


@njit(**KERNEL_FLAGS)
def rhs(u, fx, fy, c, p, mode):
    """du/dtau at state ``u`` (10-tuple) with forcing ``fx = b cos tau``, ``fy = b sin tau``.

    ``c`` is the coefficient array from :func:`coefficients`. Returns a 10-tuple.
    """
    always_inline()
    return rhs_terms(u, fx, fy, c[C_DAMP], c[C_K0], c[C_G0], c[C_PR], c[C_K2], c[C_D2], c[C_AS], p, mode)


@njit(**KERNEL_FLAGS)
def _axpy(u, k, a):
    always_inline()
    return (
        fma(a, k[0], u[0]), fma(a, k[1], u[1]), fma(a, k[2], u[2]), fma(a, k[3], u[3]),
        fma(a, k[4], u[4]), fma(a, k[5], u[5]), fma(a, k[6], u[6]), fma(a, k[7], u[7]),
        fma(a, k[8], u[8]), fma(a, k[9], u[9]),
    )


@njit(**KERNEL_FLAGS)
def _combine(u, w, k1, k2, k3, k4):
    """u + w (k1 + 2 (k2 + k3) + k4), component by component."""
    always_inline()
    return (
        fma(w, fma(2.0, k2[0] + k3[0], k1[0]) + k4[0], u[0]),
        fma(w, fma(2.0, k2[1] + k3[1], k1[1]) + k4[1], u[1]),
        fma(w, fma(2.0, k2[2] + k3[2], k1[2]) + k4[2], u[2]),
        fma(w, fma(2.0, k2[3] + k3[3], k1[3]) + k4[3], u[3]),
        fma(w, fma(2.0, k2[4] + k3[4], k1[4]) + k4[4], u[4]),
        fma(w, fma(2.0, k2[5] + k3[5], k1[5]) + k4[5], u[5]),
        fma(w, fma(2.0, k2[6] + k3[6], k1[6]) + k4[6], u[6]),
        fma(w, fma(2.0, k2[7] + k3[7], k1[7]) + k4[7], u[7]),
        fma(w, fma(2.0, k2[8] + k3[8], k1[8]) + k4[8], u[8]),
        fma(w, fma(2.0, k2[9] + k3[9], k1[9]) + k4[9], u[9]),
    )


@njit(**KERNEL_FLAGS)
def rk4_terms(u, h, fx0, fy0, fxm, fym, fx1, fy1, damp, k0, g0, pr, k2, d2, a_s, p, mode):
    """One classical RK4 step of size ``h`` (:func:`rhs_terms`); forcing at the start, middle and end."""
    always_inline()
    h2 = 0.5 * h
    k1 = rhs_terms(u, fx0, fy0, damp, k0, g0, pr, k2, d2, a_s, p, mode)
    k2_ = rhs_terms(_axpy(u, k1, h2), fxm, fym, damp, k0, g0, pr, k2, d2, a_s, p, mode)
    k3 = rhs_terms(_axpy(u, k2_, h2), fxm, fym, damp, k0, g0, pr, k2, d2, a_s, p, mode)
    k4 = rhs_terms(_axpy(u, k3, h), fx1, fy1, damp, k0, g0, pr, k2, d2, a_s, p, mode)
    return _combine(u, h / 6.0, k1, k2_, k3, k4)


@njit(**KERNEL_FLAGS)
def rk4_step(u, h, fx0, fy0, fxm, fym, fx1, fy1, c, p, mode):
    """One classical RK4 step of size ``h``; forcing at the start, middle and end of the step."""
    always_inline()
    return rk4_terms(u, h, fx0, fy0, fxm, fym, fx1, fy1, c[C_DAMP], c[C_K0], c[C_G0], c[C_PR],
                     c[C_K2], c[C_D2], c[C_AS], p, mode)
