"""Kinds of an identified attractor and the interval of its share of an ensemble.

The census names every attractor it identifies (:mod:`rotorkernel.identify`) by one of these
kinds: ``period-k`` (a stable periodic orbit of least period k), ``torus``, ``chaotic``, and
``transient`` for a group that is none of these (unconverged, or creeping along the bearing wall).
"""

from __future__ import annotations

import math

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
