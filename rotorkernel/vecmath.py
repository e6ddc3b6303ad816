"""Branchless sin/cos, log and exp that LLVM can vectorise across lanes.

numba's calls to libm's ``sin``, ``cos`` and ``pow`` stay scalar calls inside a
loop (SVML is not available with this llvmlite), which stops the loop
vectoriser. The functions here are straight-line float64 arithmetic plus a few
integer bit operations, so a lane loop that inlines them compiles to AVX-512
(``zmm``) code. Quadrants and exponents are chosen by arithmetic and selects,
never by branches.

The algorithms are those of fdlibm (Sun Microsystems, 1993, freely
redistributable), whose coefficient tables are copied below:

* :func:`sincos`: ``__rem_pio2``'s medium-size Cody-Waite reduction (pi/2 in
  three 33-bit pieces plus tails, used unconditionally; exact to 151 bits for
  |x| < 2^20 pi/2) and the ``__kernel_sin``/``__kernel_cos`` polynomials on
  [-pi/4, pi/4] with the reduction's tail.
* :func:`log_pos`: ``__ieee754_log``'s reduction to [sqrt(1/2), sqrt(2)) and
  its degree-14 polynomial in s = f/(2 + f).
* :func:`exp_clamped`: ``__ieee754_exp``'s reduction by ln 2 and its
  Remez rational form.

Accuracy against glibc's libm (measured, see docs/model.md section 10): sin and
cos within 1 ulp for |x| <= 1e5; ``exp(p ln a)`` within (1 + |p ln a|) 2^-52
relative of ``a**p`` (the rounding of p ln a).

All functions call :func:`always_inline` first: each is compiled on its own
and LLVM inlines it into the calling lane kernel, whose vector width then
applies to it. numba's own ``inline="always"`` (inlining at numba's IR level)
gives the same machine code and bits but took 25-30 s to compile each lane
kernel, against 4-7 s this way (docs/model.md section 10).
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

#: Compile flags of every kernel of the model's arithmetic, scalar and lanes
#: (and of the functions here, inlined into them): ``error_model="numpy"`` drops
#: the zero-division checks that stop LLVM vectorising. No ``contract`` (FMA
#: fusion by LLVM): which multiply-adds LLVM fuses depends on the code around
#: them, and that differed between a process that compiled the lane kernels and
#: one that loaded them from numba's cache (Lyapunov exponents of one start 7
#: ulps apart on dask workers). The fused multiply-adds are written out
#: (:func:`fma`) instead, so every operation rounds as written, whatever the
#: compilation context, the vector width or the process.
KERNEL_FLAGS = dict(cache=True, nogil=True, error_model="numpy")

# fdlibm e_rem_pio2.c: 2/pi and pi/2 as three 33-bit pieces with their tails.
INVPIO2 = 6.36619772367581382433e-01
PIO2_1 = 1.57079632673412561417e+00
PIO2_1T = 6.07710050650619224932e-11
PIO2_2 = 6.07710050630396597660e-11
PIO2_2T = 2.02226624879595063154e-21
PIO2_3 = 2.02226624871116645580e-21
PIO2_3T = 8.47842766036889956997e-32
#: 1.5 * 2^52: adding and subtracting it rounds a double below 2^51 to the nearest integer.
ROUND_SHIFT = 6755399441055744.0

# fdlibm k_sin.c and k_cos.c minimax coefficients on [-pi/4, pi/4].
S1, S2, S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
S4, S5, S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
C1, C2, C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
C4, C5, C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11

# fdlibm e_log.c: ln 2 split in two, and the polynomial in s^2.
LN2_HI, LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
LG1, LG2, LG3 = 6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01
LG4, LG5 = 2.222219843214978396e-01, 1.818357216161805012e-01
LG6, LG7 = 1.531383769920937332e-01, 1.479819860511658591e-01
#: Bit pattern of sqrt(1/2): subtracting it puts the reduced argument in [sqrt(1/2), sqrt(2)).
SQRT_HALF_BITS = 0x3FE6A09E667F3BCD
#: Below 2^-1000 an argument is first scaled by 2^64 so subnormals decompose correctly.
LOG_TINY, LOG_SCALE, LOG_SCALE_EXP = 2.0 ** -1000, 2.0 ** 64, 64

# fdlibm e_exp.c: 1/ln 2 and the Remez coefficients of the rational form.
INVLN2 = 1.44269504088896338700e+00
P1, P2, P3 = 1.66666666666666019037e-01, -2.77777777770155933842e-03, 6.61375632143793436117e-05
P4, P5 = -1.65339022054652515390e-06, 4.13813679705723846039e-08
#: exp's argument is clamped to this range so 2^k stays a normal double (no
#: overflow to inf, no subnormal scaling); exp(-708) = 3.3e-308.
EXP_MIN, EXP_MAX = -708.0, 709.0


@intrinsic
def f64_bits(typingctx, x):
    """The IEEE-754 bit pattern of float64 ``x`` as int64 (a bitcast, vectorisable)."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def bits_f64(typingctx, i):
    """The float64 whose IEEE-754 bit pattern is int64 ``i`` (a bitcast, vectorisable)."""
    if i != types.int64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


#: LLVM function attribute asking for 512-bit vectors. LLVM's tuning for
#: recent Xeons prefers 256-bit registers; for the lane kernels 512-bit (zmm)
#: code is measured ~1.6x faster (docs/model.md section 10).
PREFER_512 = '"prefer-vector-width"="512"'


#: LLVM function attribute that keeps a lane kernel out of its callers. A
#: caller compiled in the same process as the kernel could otherwise inline it
#: (its IR is at hand), one that loads it from numba's cache cannot (only object
#: code is): the kernel stays one compiled function with one vector shape.
NOINLINE = "noinline"


@intrinsic
def lane_kernel_attributes(typingctx):
    """Call first in a lane kernel: its LLVM function gets :data:`PREFER_512`
    and :data:`NOINLINE`.

    llvmlite's attribute set accepts only a fixed list of names, so the string
    attribute is added with ``set.add``; it is printed verbatim into the IR.
    The attributes change which vector width LLVM chooses and that the kernel
    stays one compiled function, never the arithmetic of a lane. Emits no
    instruction.
    """

    def codegen(context, builder, signature, args):
        set.add(builder.function.attributes, PREFER_512)
        builder.function.attributes.add(NOINLINE)
        return context.get_dummy_value()

    return types.none(), codegen


def named_after(suffix: str):
    """Decorator for a kernel closure, applied before ``njit``: the function renamed with ``suffix``.

    numba names a compiled function by its qualified name and a counter of the process. The
    closures of one factory share the qualified name, so two of them compiled in two processes
    can get one symbol name, and once both are loaded from numba's cache into a third process
    one name resolves to one of them: a call of one closure runs the other's code. A suffix per
    closure (the power-law mode of a lane kernel, the map of a Lyapunov kernel) keeps them apart.
    """

    def rename(fn):
        fn.__qualname__ = f"{fn.__qualname__}_{suffix}"
        fn.__name__ = f"{fn.__name__}_{suffix}"
        return fn

    return rename


@intrinsic
def always_inline(typingctx):
    """Call first in a lane helper: its LLVM function gets ``alwaysinline``.

    The helper is then compiled on its own (fast) and LLVM inlines it into the
    lane kernel when the two are linked, which vectorises the lane loop as
    numba's own IR inlining (``inline="always"``) does, at a fraction of its
    compile time. Emits no instruction; the arithmetic is unchanged.
    """

    def codegen(context, builder, signature, args):
        builder.function.attributes.add("alwaysinline")
        set.add(builder.function.attributes, PREFER_512)
        return context.get_dummy_value()

    return types.none(), codegen


@intrinsic
def sqrt_ieee(typingctx, x):
    """IEEE square root (NaN for x < 0), as the ``llvm.sqrt`` intrinsic.

    ``math.sqrt`` of an argument LLVM cannot prove non-negative stays a libm
    call (it may set errno), which stops the vectoriser; the value is the same.
    """
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):
        fn = builder.module.declare_intrinsic("llvm.sqrt", [ir.DoubleType()])
        return builder.call(fn, args)

    return types.float64(types.float64), codegen


@intrinsic
def fma(typingctx, a, b, c):
    """a * b + c rounded once, as the ``llvm.fma`` intrinsic (an explicit fused multiply-add).

    The kernels are compiled without FMA contraction, so LLVM fuses no
    multiply-add on its own; the ones written with this function are always
    fused, in scalar and in vector code, whatever the code around them and
    whether the caller was compiled in this process or loaded from numba's
    cache. On a CPU without FMA instructions LLVM calls libm's ``fma``: slower,
    same bits.
    """
    if not (a == types.float64 and b == types.float64 and c == types.float64):
        return None

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(d, [d, d, d]), "llvm.fma.f64")
        return builder.call(fn, args)

    return types.float64(types.float64, types.float64, types.float64), codegen


@njit(**KERNEL_FLAGS)
def sincos(x):
    """(sin x, cos x) for finite |x| < 2^20 pi/2 (about 1.6e6), branch-free."""
    always_inline()
    fn = fma(x, INVPIO2, ROUND_SHIFT) - ROUND_SHIFT
    n = int(fn) & 3
    # three-round Cody-Waite reduction: r = x - fn pi/2, y0 + y1 = r to 151 bits
    # (fn * PIO2_k is exact: 33-bit pieces times an integer below 2^20)
    r = fma(-fn, PIO2_1, x)
    t = r
    w = fn * PIO2_2
    r = t - w
    w = fma(fn, PIO2_2T, -((t - r) - w))
    t = r
    w = fn * PIO2_3
    r = t - w
    w = fma(fn, PIO2_3T, -((t - r) - w))
    y0 = r - w
    y1 = (r - y0) - w
    z = y0 * y0
    zz = z * z
    rs = fma(z * zz, fma(z, S6, S5), fma(z, fma(z, S4, S3), S2))
    v = z * y0
    ks = y0 - fma(-v, S1, fma(z, fma(-v, rs, 0.5 * y1), -y1))
    rc = fma(zz * zz, fma(z, fma(z, C6, C5), C4), z * fma(z, fma(z, C3, C2), C1))
    hz = 0.5 * z
    wc = 1.0 - hz
    kc = wc + (((1.0 - wc) - hz) + fma(z, rc, -(y0 * y1)))
    # quadrant n: sin = (ks, kc, -ks, -kc)[n], cos = (kc, -ks, -kc, ks)[n]
    odd = (n & 1) == 1
    sa = kc if odd else ks
    ca = ks if odd else kc
    sn = -sa if (n & 2) == 2 else sa
    cn = -ca if ((n + 1) & 2) == 2 else ca
    return sn, cn


@njit(**KERNEL_FLAGS)
def log_pos(a):
    """Natural log of a finite a > 0 (subnormals included), branch-free."""
    always_inline()
    tiny = a < LOG_TINY
    a = a * LOG_SCALE if tiny else a
    ix = f64_bits(a)
    tmp = ix - SQRT_HALF_BITS
    k = tmp >> 52
    f = bits_f64(ix - (k << 52)) - 1.0
    dk = float(k - LOG_SCALE_EXP) if tiny else float(k)
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * fma(w, fma(w, LG6, LG4), LG2)
    t2 = z * fma(w, fma(w, fma(w, LG7, LG5), LG3), LG1)
    rr = t2 + t1
    hfsq = 0.5 * f * f
    return fma(dk, LN2_HI, -((hfsq - fma(s, hfsq + rr, dk * LN2_LO)) - f))


@njit(**KERNEL_FLAGS)
def exp_clamped(x):
    """exp(x) with x clamped to [EXP_MIN, EXP_MAX] (NaN propagates), branch-free."""
    always_inline()
    x = EXP_MIN if x < EXP_MIN else x
    x = EXP_MAX if x > EXP_MAX else x
    fk = fma(x, INVLN2, ROUND_SHIFT) - ROUND_SHIFT
    hi = fma(-fk, LN2_HI, x)
    lo = fk * LN2_LO
    r = hi - lo
    t = r * r
    c = fma(-t, fma(t, fma(t, fma(t, fma(t, P5, P4), P3), P2), P1), r)
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    return bits_f64(f64_bits(y) + (int(fk) << 52))


@njit(**KERNEL_FLAGS)
def signed_power(v, p):
    """sgn(v) |v|^p for p > 0 as exp(p log |v|); exactly 0 at v = 0."""
    always_inline()
    a = abs(v)
    m = exp_clamped(p * log_pos(a if a > 0.0 else 1.0))
    # a * 0.0: exactly 0 at v = 0, NaN stays NaN
    return math.copysign(m if a > 0.0 else a * 0.0, v)
