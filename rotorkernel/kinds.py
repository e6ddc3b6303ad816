"""Kinds of an identified attractor and the interval of its share of an ensemble.

The census names every attractor it identifies (:mod:`rotorkernel.identify`) by one of these
kinds: ``period-k`` (a stable periodic orbit of least period k), ``torus``, ``chaotic``, and
``transient`` for a group that is none of these (unconverged, or creeping along the bearing wall).
"""

from __future__ import annotations

import math

import numpy as np

from .classify import Label

#: Kind codes of an identified attractor (stored as int8).
KIND_ORBIT, KIND_TORUS, KIND_CHAOTIC, KIND_TRANSIENT = 0, 1, 2, 3
#: Kind texts other than the periodic orbit's ``period-k``.
KIND_NAMES = {KIND_TORUS: "torus", KIND_CHAOTIC: "chaotic", KIND_TRANSIENT: "transient"}
#: z of the two-sided 95 % normal interval (Phi^-1(0.975)).
Z95 = 1.959963984540054


def kind_name(kind: int, period: int) -> str:
    """The kind's text: ``period-k`` for a periodic orbit, else ``torus``, ``chaotic`` or ``transient``."""
    if kind == KIND_ORBIT:
        return f"period-{int(period)}"
    return KIND_NAMES[int(kind)]


def kind_of_label(code: int) -> int:
    """The kind a classifier label gives a non-periodic record (quasi-periodic: torus, chaotic, else transient)."""
    if code == Label.QUASI_PERIODIC:
        return KIND_TORUS
    if code == Label.CHAOTIC:
        return KIND_CHAOTIC
    return KIND_TRANSIENT


#: Smallest |arg mu| (radians) of a multiplier pair counted as complex: below it the pair is a real
#: multiplier split by rounding (the solver's multipliers carry about 1e-8 of error).
COMPLEX_ARG = 1e-6


def rotation_number(multipliers: np.ndarray) -> float | None:
    """Rotation number of a torus around an unstable period-k orbit, from that orbit's multipliers.

    The torus born in a Neimark-Sacker bifurcation turns, per k revolutions, by about the argument
    of the complex pair that left the unit circle: arg(mu) / 2 pi in (0, 1/2], exact at the
    bifurcation and an estimate away from it. None when the multipliers are unknown (NaN), when
    none lies outside the unit circle, or when the largest one outside is real (an orbit unstable
    through +1 or -1 has no such torus).
    """
    mu = np.asarray(multipliers, dtype=np.complex128)
    if mu.size == 0 or not np.all(np.isfinite(mu)):
        return None
    outside = mu[np.abs(mu) > 1.0]
    if outside.size == 0:
        return None
    lead = outside[np.argmax(np.abs(outside))]
    angle = abs(math.atan2(lead.imag, lead.real))
    if angle < COMPLEX_ARG or math.pi - angle < COMPLEX_ARG:
        return None
    return angle / (2.0 * math.pi)


def wilson_interval(hits: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a share ``hits / n`` (95 % by default; (nan, nan) for n = 0)."""
    if n <= 0:
        return math.nan, math.nan
    q = hits / n
    denom = 1.0 + z * z / n
    centre = (q + z * z / (2 * n)) / denom
    half = z * math.sqrt(q * (1.0 - q) / n + z * z / (4 * n * n)) / denom
    # at 0 and n hits the bound is exactly 0 or 1 (centre = half), whatever the rounding says
    return (0.0 if hits == 0 else centre - half), (1.0 if hits == n else centre + half)
