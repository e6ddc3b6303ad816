"""The kinds of attractor the census reports, and how every figure draws them.

Vocabulary (exact strings): ``"period-1"``, ``"period-2"``, ... ``"period-k"`` (a stable period-k
orbit), ``"torus"`` (quasi-periodic, a k-band torus or a torus around an unstable orbit included),
``"chaotic"``, and ``"transient"``: a group that is none of these (unconverged, or creeping along
the bearing wall; :mod:`rotorkernel.identify` decides). An
empty string marks an unused attractor slot.

Drawing. One colour and one marker per *class* of kind, the same in every panel and every figure.
Periods 1 to :data:`OWN_COLOUR_PERIODS` have a class each; longer periods share the class
``"period-k, k ≥ 5"``. The colours are the Okabe-Ito colour-blind-safe set plus greys, chosen so that
the five common classes (period-1, period-2, torus, chaotic, transient) also differ in greyscale
(CIE L* 29, 71, 57, 13, 88); period-3, period-4 and the long periods (L* 54, 58, 61) are told apart
by hue and marker only. Tori are grey on purpose: the periodic orbits stand out against them.
"""

from __future__ import annotations

import numpy as np

from rotorkernel.kinds import kind_name

TORUS, CHAOTIC, TRANSIENT = "torus", "chaotic", "transient"
#: The kind of an unused attractor slot.
NO_KIND = ""
#: Periods drawn in a colour of their own; longer periods share :data:`LONG_PERIODS`. 4: the
#: period-doubling cascade's first two steps and period 3; period 5 to 8 (the classifier's k_max)
#: are rare in the census and share one colour.
OWN_COLOUR_PERIODS = 4
LONG_PERIODS = f"period-k, k \u2265 {OWN_COLOUR_PERIODS + 1}"

#: Class -> (colour, marker), in the order of legends and of the stacked shares (bottom first).
KIND_STYLE = {
    "period-1": ("#004488", "o"),   # dark blue (Paul Tol), L* 29
    "period-2": ("#E69F00", "s"),   # orange (Okabe-Ito), L* 71
    "period-3": ("#D55E00", "^"),   # vermillion (Okabe-Ito), L* 54
    "period-4": ("#009E73", "D"),   # bluish green (Okabe-Ito), L* 58
    LONG_PERIODS: ("#CC79A7", "v"),  # reddish purple (Okabe-Ito), L* 61
    TORUS: ("#888888", "."),         # mid grey, L* 57
    CHAOTIC: ("#222222", "+"),       # near black, L* 13
    TRANSIENT: ("#DDDDDD", "x"),     # light grey, L* 88
}
CLASSES = tuple(KIND_STYLE)


def period_kind(period: int) -> str:
    """``"period-k"`` for ``period`` = k >= 1."""
    if isinstance(period, bool) or int(period) != period or period < 1:
        raise ValueError(f"period = {period!r}: must be an integer >= 1")
    return f"period-{int(period)}"


def kind_period(kind: str) -> int:
    """k of ``"period-k"``; 0 for every other kind; ValueError for a string outside the vocabulary."""
    if kind in (TORUS, CHAOTIC, TRANSIENT):
        return 0
    head, _, k = str(kind).partition("-")
    if head == "period" and k.isdigit() and int(k) >= 1 and k == str(int(k)):
        return int(k)
    raise ValueError(f"attractor kind {kind!r}: must be period-k (k >= 1), {TORUS!r}, {CHAOTIC!r} or {TRANSIENT!r}")


def kind_class(kind: str) -> str:
    """The drawing class of ``kind``: itself, or :data:`LONG_PERIODS` for a period above the own colours."""
    k = kind_period(kind)
    return LONG_PERIODS if k > OWN_COLOUR_PERIODS else kind


def kind_colour(kind: str) -> str:
    """The colour of ``kind`` (the same in every panel and figure)."""
    return KIND_STYLE[kind_class(kind)][0]


def kind_marker(kind: str) -> str:
    """The marker of ``kind`` in the section plane."""
    return KIND_STYLE[kind_class(kind)][1]


def kind_rank(kind: str) -> tuple[int, int]:
    """Sort key: periods by k, then torus, chaotic, transient (the order of :data:`KIND_STYLE`)."""
    return CLASSES.index(kind_class(kind)), kind_period(kind)


def is_attractor(kind: str) -> bool:
    """True for a period-k orbit, a torus or a chaotic set; False for a transient or an empty slot."""
    return kind not in (NO_KIND, TRANSIENT)


def kind_names(kinds: np.ndarray, periods: np.ndarray) -> np.ndarray:
    """The kind text of every attractor slot (any shape) from the census's stored kind codes and orbit
    periods (:func:`rotorkernel.kinds.kind_name`); :data:`NO_KIND` where the slot is unused (code -1)."""
    kinds, periods = np.asarray(kinds), np.asarray(periods)
    out = np.full(kinds.shape, NO_KIND, dtype=object)
    for idx in zip(*np.nonzero(kinds >= 0)):
        out[idx] = kind_name(int(kinds[idx]), int(periods[idx]))
    return out
