"""The RK4 step in lanes: many independent trajectories advanced together.

The state of L trajectories lives in one C-contiguous (10, L) array, each
component contiguous over the lanes, and one RK4 step is a straight-line loop
body over the lanes. With the branch-free sincos and power law of
:mod:`rotorkernel.vecmath` LLVM compiles that loop to AVX-512 code, eight
trajectories per register. The right-hand side is the algebra of
:func:`rotorkernel.model.rhs`, operation for operation; only sin and cos (and
``|v|**p`` for a general p) come from :mod:`rotorkernel.vecmath` instead of libm.

A lane whose eps leaves (0, 1) (checked after every step, as in the scalar
kernel) or whose state is not finite at the end of a revolution stops: its
``alive`` flag drops and its state stays frozen at the last good step, while
the other lanes go on. A lane's arithmetic does not depend on its position or
its neighbours, so its result is bitwise the same in any batch.
"""

from __future__ import annotations

import math

from numba import njit, types

from .model import (C_AS, C_D2, C_DAMP, C_G0, C_K0, C_K2, C_PR, PI, PI2, POWER_GENERAL,
                    POWER_HALF, POWER_ONE, POWER_THREE, POWER_TWO)
from .vecmath import KERNEL_FLAGS, always_inline, lane_kernel_attributes, signed_power, sincos, sqrt_ieee


@njit(**KERNEL_FLAGS)
def _power_law(v, p, mode):
    always_inline()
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
def _rhs(u, fx, fy, damp, k0, g0, pr, k2, d2, a_s, p, mode):
    always_inline()
    x0, vx0, y0, vy0, x2, vx2, y2, vy2, eps, phi = u
    sp, cp = sincos(phi)
    dx = x2 - x0
    dy = y2 - y0
    gx = dx - eps * sp
    gy = dy + eps * cp
    ax0 = -damp * _power_law(vx0, p, mode) - k0 * x0 + g0 * gx
    ay0 = -damp * _power_law(vy0, p, mode) - k0 * y0 + g0 * gy - pr
    ax2 = -d2 * vx2 - k2 * gx + fx
    ay2 = -d2 * vy2 - k2 * gy + fy - pr
    e2 = eps * eps
    q = 1.0 - e2
    sq = sqrt_ieee(q)
    one2 = 1.0 + 2.0 * e2
    t = a_s / (eps * (PI2 * one2 - 16.0 * e2))
    vv = dx * sp - dy * cp - eps
    ww = dx * cp + dy * sp
    deps = q * q * (PI * sq * vv + 4.0 * eps * ww) * (eps * t)
    dphi = 0.5 + q * (4.0 * eps * q * vv + PI * one2 * sq * ww) * t
    return (vx0, ax0, vy0, ay0, vx2, ax2, vy2, ay2, deps, dphi)


@njit(**KERNEL_FLAGS)
def _axpy(u, k, a):
    always_inline()
    return (
        u[0] + a * k[0], u[1] + a * k[1], u[2] + a * k[2], u[3] + a * k[3], u[4] + a * k[4],
        u[5] + a * k[5], u[6] + a * k[6], u[7] + a * k[7], u[8] + a * k[8], u[9] + a * k[9],
    )


@njit(**KERNEL_FLAGS)
def _rk4(u, h, fx0, fy0, fxm, fym, fx1, fy1, damp, k0, g0, pr, k2, d2, a_s, p, mode):
    always_inline()
    h2 = 0.5 * h
    k1 = _rhs(u, fx0, fy0, damp, k0, g0, pr, k2, d2, a_s, p, mode)
    k2_ = _rhs(_axpy(u, k1, h2), fxm, fym, damp, k0, g0, pr, k2, d2, a_s, p, mode)
    k3 = _rhs(_axpy(u, k2_, h2), fxm, fym, damp, k0, g0, pr, k2, d2, a_s, p, mode)
    k4 = _rhs(_axpy(u, k3, h), fx1, fy1, damp, k0, g0, pr, k2, d2, a_s, p, mode)
    w = h / 6.0
    return (
        u[0] + w * (k1[0] + 2.0 * (k2_[0] + k3[0]) + k4[0]),
        u[1] + w * (k1[1] + 2.0 * (k2_[1] + k3[1]) + k4[1]),
        u[2] + w * (k1[2] + 2.0 * (k2_[2] + k3[2]) + k4[2]),
        u[3] + w * (k1[3] + 2.0 * (k2_[3] + k3[3]) + k4[3]),
        u[4] + w * (k1[4] + 2.0 * (k2_[4] + k3[4]) + k4[4]),
        u[5] + w * (k1[5] + 2.0 * (k2_[5] + k3[5]) + k4[5]),
        u[6] + w * (k1[6] + 2.0 * (k2_[6] + k3[6]) + k4[6]),
        u[7] + w * (k1[7] + 2.0 * (k2_[7] + k3[7]) + k4[7]),
        u[8] + w * (k1[8] + 2.0 * (k2_[8] + k3[8]) + k4[8]),
        u[9] + w * (k1[9] + 2.0 * (k2_[9] + k3[9]) + k4[9]),
    )


@njit(**KERNEL_FLAGS)
def _lane_revs(u, alive, revs, n, fc, fs, coef, p, mode):
    """Integrate every lane of ``u`` (10, L) over ``revs`` revolutions from tau = 0.

    ``u`` is C-contiguous float64,
    ``alive`` (L,) bool; ``fc``/``fs`` hold ``b cos tau``/``b sin tau`` at the
    2n + 1 half steps of one revolution, ``coef`` the per-s coefficients
    (:func:`rotorkernel.model.coefficients`). Lanes with ``alive`` False are
    computed but not updated; a lane that diverges drops its flag.
    """
    always_inline()
    damp, k0, g0, pr = coef[C_DAMP], coef[C_K0], coef[C_G0], coef[C_PR]
    k2, d2, a_s = coef[C_K2], coef[C_D2], coef[C_AS]
    h = 2.0 * math.pi / n
    for _ in range(revs):
        for k in range(n):
            j = 2 * k
            fx0, fy0, fxm, fym = fc[j], fs[j], fc[j + 1], fs[j + 1]
            fx1, fy1 = fc[j + 2], fs[j + 2]
            for m in range(u.shape[1]):
                x = (u[0, m], u[1, m], u[2, m], u[3, m], u[4, m],
                     u[5, m], u[6, m], u[7, m], u[8, m], u[9, m])
                y = _rk4(x, h, fx0, fy0, fxm, fym, fx1, fy1,
                         damp, k0, g0, pr, k2, d2, a_s, p, mode)
                e = y[8]
                ok = alive[m] & (e > 0.0) & (e < 1.0)
                alive[m] = ok
                u[0, m] = y[0] if ok else x[0]
                u[1, m] = y[1] if ok else x[1]
                u[2, m] = y[2] if ok else x[2]
                u[3, m] = y[3] if ok else x[3]
                u[4, m] = y[4] if ok else x[4]
                u[5, m] = y[5] if ok else x[5]
                u[6, m] = y[6] if ok else x[6]
                u[7, m] = y[7] if ok else x[7]
                u[8, m] = y[8] if ok else x[8]
                u[9, m] = y[9] if ok else x[9]
        for m in range(u.shape[1]):
            for i in range(10):
                if not math.isfinite(u[i, m]):
                    alive[m] = False


def _make_advance(mode):
    """:func:`_lane_revs` compiled with the power-law ``mode`` fixed.

    A run-time mode would leave a five-way branch inside the lane loop, which
    LLVM neither unswitches nor vectorises, so each mode is its own kernel.
    """

    @njit(**KERNEL_FLAGS)
    def advance(u, alive, revs, n, fc, fs, coef, p):
        lane_kernel_attributes()
        _lane_revs(u, alive, revs, n, fc, fs, coef, p, mode)
        return 0

    return advance


#: The lane kernels' one signature: u (10, L), alive (L,), revs, n, fc, fs, coef, p.
ADVANCE_SIGNATURE = types.int64(types.float64[:, ::1], types.boolean[::1], types.int64, types.int64,
                                types.float64[::1], types.float64[::1], types.float64[::1], types.float64)

_KERNELS = {mode: _make_advance(mode) for mode in
            (POWER_GENERAL, POWER_HALF, POWER_ONE, POWER_TWO, POWER_THREE)}


def lane_kernel(mode: int):
    """The lane kernel of power-law ``mode`` (:func:`rotorkernel.model.power_mode`),
    ``kernel(u, alive, revs, n, fc, fs, coef, p)`` running :func:`_lane_revs`.

    Compiled (or loaded from numba's cache) on first use for
    :data:`ADVANCE_SIGNATURE` only, and closed to other signatures: a call with a
    literal ``revs`` would otherwise compile a second, constant-folded kernel whose
    FMA contraction may differ, and which of the two a caller gets would depend
    on what the process compiled before.
    """
    kernel = _KERNELS[mode]
    if not kernel.signatures:
        kernel.compile(ADVANCE_SIGNATURE)
        kernel.disable_compile()
    return kernel
