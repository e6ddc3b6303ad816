"""Grid helpers: the decimal s-range, lookups of grid values, and RK4's step limit on the grid."""

from __future__ import annotations

import math
from decimal import Decimal

import numpy as np

from rotorkernel import ModelParams

#: The RK4 stability interval on the imaginary axis is |h w| <= 2 sqrt(2); a
#: little margin keeps the step clearly inside it.
RK4_STABILITY_LIMIT = 2.7
#: Relative tolerance of window-edge comparisons: grid values such as 2.35 are computed
#: by rounding 0.05 * k and may differ from the window's literal by a few ulps.
EDGE_RTOL = 1e-9
#: Refuse s-grids with more points than this outright (memory of the plan).
MAX_GRID_POINTS = 1_000_000

#: An interval of s: its first and last grid value (a single point gives ``(a, a)``).
Interval = tuple[float, float]

#: How to get a coast-down, for a refusal of a grid that descends in s.
COAST_DOWN_HINT = ("sweeps go upward in s; for a coast-down keep the grid ascending and add "
                   "census: {directions: [up, down]}, see docs/census.md")


def s_grid(start: float, stop: float, step: float) -> tuple[float, ...]:
    """start, start + step, ... <= stop, computed in decimal so 0.05 * k is exactly as written.

    ``ValueError`` (text relative to ``grid.s``) for a descending or empty range or too many points.
    """
    if stop < start:
        raise ValueError(f".stop = {stop!r}: must be >= grid.s.start = {start!r} ({COAST_DOWN_HINT})")
    if step <= 0:
        hint = f" ({COAST_DOWN_HINT})" if step < 0 else ""
        raise ValueError(f".step = {step!r}: must be > 0{hint}")
    d_start, d_stop, d_step = (Decimal(repr(float(x))) for x in (start, stop, step))
    n = int((d_stop - d_start) / d_step + Decimal("1e-9"))
    if n + 1 > MAX_GRID_POINTS:
        raise ValueError(f" has {n + 1} points: at most {MAX_GRID_POINTS} are allowed; use a larger step")
    return tuple(float(d_start + k * d_step) for k in range(n + 1))


def unique_values(values: tuple[float, ...]) -> tuple[float, ...]:
    """``values`` unchanged; ``ValueError`` (``"[i] = v: duplicate value ..."``) at the first repeat."""
    seen = set()
    for i, v in enumerate(values):
        if v in seen:
            raise ValueError(f"[{i}] = {v!r}: duplicate value; each value may appear once")
        seen.add(v)
    return values


def check_range(values: tuple[float, ...], *, low: float, strict: bool, why: str) -> None:
    """``ValueError`` (``"[i] = v: must be > low (why)"``) at the first value below ``low``."""
    for i, v in enumerate(values):
        if (v <= low) if strict else (v < low):
            op = ">" if strict else ">="
            raise ValueError(f"[{i}] = {v!r}: must be {op} {low:g} ({why})")


def ascending(values: tuple[float, ...]) -> tuple[float, ...]:
    """``values`` if they increase; ``ValueError`` naming the first step down and how to get a coast-down."""
    for i in range(1, len(values)):
        if values[i] <= values[i - 1]:
            raise ValueError(f"[{i}] = {values[i]!r}: must be > grid.s[{i - 1}] = {values[i - 1]!r} "
                             f"({COAST_DOWN_HINT})")
    return values


def max_frequency(model: ModelParams, s: float) -> float:
    """Upper bound of the undamped natural frequencies (rad per unit tau) at speed ratio s.

    Housing and disk coupled through a rigid journal (the oil film only adds
    compliance in series, which lowers the frequencies): eigenvalues of
    [[1, -1], [-1/(2 Pm), (Pk + 1/2)/Pm]] / s^2.
    """
    a = np.array([[1.0, -1.0], [-0.5 / model.Pm, (model.Pk + 0.5) / model.Pm]])
    return math.sqrt(max(np.linalg.eigvals(a).real)) / s


def min_steps_per_rev(model: ModelParams, s: float) -> int:
    """Fewest RK4 steps per revolution that keep h * w_max inside RK4's stability limit."""
    return math.ceil(2.0 * math.pi * max_frequency(model, s) / RK4_STABILITY_LIMIT)


def grid_index(grid: tuple[float, ...], value: float) -> int | None:
    """Index of ``value`` in ``grid`` (to round-off), or None when it is not a grid value."""
    for i, g in enumerate(grid):
        if math.isclose(g, value, rel_tol=1e-12, abs_tol=1e-12):
            return i
    return None


def nearest_text(grid: tuple[float, ...], value: float, n: int = 3) -> str:
    """The ``n`` grid values nearest to ``value``, ascending, for an error message."""
    return ", ".join(f"{g:g}" for g in sorted(sorted(grid, key=lambda g: abs(g - value))[:n]))


def off_grid(name: str, value: float, grid: tuple[float, ...], axis: str) -> str | None:
    """None if ``value`` is a grid value, else the refusal naming the nearest grid values."""
    if grid_index(grid, value) is None:
        return f"{name} = {value!r}: not on the grid's {axis} values; nearest: {nearest_text(grid, value)}"
    return None
