"""The RK4 step in lanes: many independent trajectories advanced together.

The state of L trajectories lives in one C-contiguous (10, L) array, each
component contiguous over the lanes, and one RK4 step is a straight-line loop
body over the lanes. With the branch-free sincos and power law of
:mod:`rotorkernel.vecmath` LLVM compiles that loop to vector code: eight
trajectories per register with AVX-512, four with AVX2 (batches are padded to
whole registers, :func:`padded_width`). The step is :func:`rotorkernel.model.rk4_terms`, the
scalar kernels' own: IEEE operations and explicit fused multiply-adds, which
round the same in a vector register and in a scalar one, so a lane has the bits
of the scalar kernel. Each lane has its own damping coefficient (``damp``), so
one batch can hold cells of different zeta0 at one s.

A lane whose eps leaves (0, 1) (checked after every step, as in the scalar
kernel) or whose state is not finite at the end of a revolution stops: its
``alive`` flag drops and its state stays frozen at the last good step, while
the other lanes go on. A lane's arithmetic does not depend on its position or
its neighbours, so its result is bitwise the same in any batch.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit, types
from numba.core import errors
from numba.extending import overload

from .model import (C_AS, C_D2, C_DAMP, C_G0, C_K0, C_K2, C_PR, POWER_GENERAL, POWER_HALF,
                    POWER_MIXED, POWER_ONE, POWER_THREE, POWER_TWO, rk4_terms)
from .vecmath import KERNEL_FLAGS, always_inline, lane_kernel_attributes, named_after


def lane_p(p, m):
    """Lane ``m``'s exponent: ``p`` itself, or ``p[m]`` when ``p`` holds one per lane (compiled code only)."""
    raise TypeError("lane_p is called from compiled code only")


@overload(lane_p, inline="always")
def _lane_p_typed(p, m):
    if isinstance(p, types.Array):
        return lambda p, m: p[m]
    return lambda p, m: p


@njit(**KERNEL_FLAGS)
def _lane_revs(u, alive, revs, n, fc, fs, coef, damp, p, mode):
    """Integrate every lane of ``u`` (10, L) over ``revs`` revolutions from tau = 0.

    ``u`` is C-contiguous float64,
    ``alive`` (L,) bool; ``fc``/``fs`` hold ``b cos tau``/``b sin tau`` at the
    2n + 1 half steps of one revolution, ``coef`` the coefficients the lanes
    share (:func:`rotorkernel.model.coefficients`: one s) except the damping,
    ``damp`` (L,), each lane's own (its zeta0); ``p`` the exponent, or (L,) one per lane
    (mode ``POWER_MIXED``). Lanes with ``alive`` False are computed but not updated; a lane that
    diverges drops its flag.
    """
    always_inline()
    k0, g0, pr = coef[C_K0], coef[C_G0], coef[C_PR]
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
                y = rk4_terms(x, h, fx0, fy0, fxm, fym, fx1, fy1, damp[m], k0, g0, pr, k2, d2, a_s,
                              lane_p(p, m), mode)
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


def named_for_mode(mode: int):
    """Decorator: the closure renamed after the power-law ``mode`` (:func:`vecmath.named_after`)."""
    return named_after(f"mode{mode}")


def _make_advance(mode):
    """:func:`_lane_revs` compiled with the power-law ``mode`` fixed.

    A run-time mode would leave a five-way branch inside the lane loop, which
    LLVM neither unswitches nor vectorises, so each mode is its own kernel.
    """

    @njit(**KERNEL_FLAGS)
    @named_for_mode(mode)
    def advance(u, alive, revs, n, fc, fs, coef, damp, p):
        lane_kernel_attributes()
        _lane_revs(u, alive, revs, n, fc, fs, coef, damp, p, mode)
        return 0

    return advance


def _signature(p_type):
    return types.int64(types.float64[:, ::1], types.boolean[::1], types.int64, types.int64,
                       types.float64[::1], types.float64[::1], types.float64[::1], types.float64[::1], p_type)


#: The lane kernels' one signature: u (10, L), alive (L,), revs, n, fc, fs, coef (N_COEF,),
#: damp (L,), p; for ``POWER_MIXED`` p is (L,), each lane's exponent.
ADVANCE_SIGNATURE = _signature(types.float64)
MIXED_SIGNATURE = _signature(types.float64[::1])

_KERNELS = {mode: _make_advance(mode) for mode in
            (POWER_GENERAL, POWER_HALF, POWER_ONE, POWER_TWO, POWER_THREE, POWER_MIXED)}


#: The kernels compiled (or loaded) in this process, by mode: asking a dispatcher for its signatures
#: hashes their types, 8 us a call, as much as a map evaluation's other work at 600 steps.
_READY: dict = {}


def lane_kernel_damped(mode: int):
    """The lane kernel of power-law ``mode`` (:func:`rotorkernel.model.power_mode`),
    ``kernel(u, alive, revs, n, fc, fs, coef, damp, p)`` running :func:`_lane_revs`
    with each lane's own damping coefficient (``damp`` (L,); ``coef[C_DAMP]`` unused).

    The other coefficients are shared: read once per call, they stay out of the
    lane loop; per-lane arrays of all of them would put seven more arrays the
    loop reads beside ``u`` it writes, and LLVM then gives up vectorising (the
    runtime alias checks exceed its limit; measured: 106 against 19 ns per
    trajectory-step).

    Compiled (or loaded from numba's cache) on first use for
    :data:`ADVANCE_SIGNATURE` only (:data:`MIXED_SIGNATURE`, a (L,) ``p``, for
    ``POWER_MIXED``), and closed to other signatures: a call with a
    literal ``revs`` would otherwise compile a second, constant-folded kernel
    (the same bits, since nothing is contracted, but another compilation).
    """
    kernel = _READY.get(mode)
    if kernel is None:
        kernel = _KERNELS[mode]
        if not kernel.signatures:
            kernel.compile(MIXED_SIGNATURE if mode == POWER_MIXED else ADVANCE_SIGNATURE)
            kernel.disable_compile()
        _READY[mode] = kernel
    return kernel


def advance_lanes(u, alive, revs, n, fc, fs, coef, damp, p, mode):
    """The lane kernel of power-law ``mode`` called from another kernel (only there).

    ``mode`` must be a compile-time constant (a closure's free variable, or an argument
    that is one): the call is typed as a call of that mode's kernel alone, made ready
    first (:func:`lane_kernel_damped`), so the caller links that kernel and nothing else,
    and it names no dispatcher in its signature or closure. A dispatcher passed as an
    argument is typed by its address, unique to the process, so such a caller is never
    found in numba's cache; this one is.
    """
    raise TypeError("advance_lanes is called from compiled code only; use lane_kernel_damped(mode)")


@overload(advance_lanes)
def _advance_lanes_typed(u, alive, revs, n, fc, fs, coef, damp, p, mode):
    if not isinstance(mode, types.IntegerLiteral):
        raise errors.TypingError(f"advance_lanes: mode must be a compile-time constant, got {mode}")
    kernel = lane_kernel_damped(mode.literal_value)

    def impl(u, alive, revs, n, fc, fs, coef, damp, p, mode):
        return kernel(u, alive, revs, n, fc, fs, coef, damp, p)

    return impl


class SharedCoefficients:
    """A lane kernel called with one coefficient array (N_COEF,) for all lanes: ``kernel(u, alive,
    revs, n, fc, fs, coef, p)``, the damping ``coef[C_DAMP]`` repeated over the lanes of ``u``."""

    def __init__(self, mode: int):
        self.kernel = lane_kernel_damped(mode)

    def __call__(self, u, alive, revs, n, fc, fs, coef, p):
        return self.kernel(u, alive, revs, n, fc, fs, coef, np.full(u.shape[1], coef[C_DAMP]), p)


def lane_kernel(mode: int) -> SharedCoefficients:
    """The lane kernel of power-law ``mode`` for lanes that share their coefficients (N_COEF,)."""
    return SharedCoefficients(mode)


#: Doubles per SIMD register by instruction set (llvmlite's feature names).
_WIDTHS = (("avx512f", 8), ("avx", 4), ("sse2", 2))


def vector_width() -> int:
    """Doubles per SIMD register of the code numba generates here: 8 with AVX-512, 4 with AVX/AVX2,
    2 with SSE2, else 1 (the CPU's features, or those ``NUMBA_CPU_FEATURES`` names)."""
    from llvmlite import binding
    from numba.core import config

    if config.CPU_FEATURES is not None:
        named = {f[1:]: f[0] == "+" for f in str(config.CPU_FEATURES).split(",") if f[:1] in "+-" and f[1:]}
    else:
        named = dict(binding.get_host_cpu_features())
    return next((w for name, w in _WIDTHS if named.get(name, False)), 1)


@lru_cache(maxsize=None)
def padded_width(k: int) -> int:
    """Lanes a batch of ``k`` is padded to: a multiple of :func:`vector_width` (one register's lanes
    cost what one lane costs, a second register's twice that: on AVX2, p = 2, 167 ns per step for one
    lane, 191 for four, 369 for eight), except a batch of one lane, which runs in LLVM's scalar copy
    of the loop unpadded (117 against 148 ns per lane-step padded on AVX-512). Every lane computes
    the same bits whatever the batch around it."""
    k = int(k)
    if k < 2:
        return k
    w = vector_width()
    return -(-k // w) * w
