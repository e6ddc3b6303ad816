"""Grid helpers: the decimal s-range, lookups of grid values, and RK4's step limit on the grid."""

from __future__ import annotations

import math
from decimal import Decimal

import numpy as np

from rotorkernel import ModelParams

from .errors import StudyError

#: The RK4 stability interval on the imaginary axis is |h w| <= 2 sqrt(2); a
#: little margin keeps the step clearly inside it.
RK4_STABILITY_LIMIT = 2.7
#: Refuse s-grids with more points than this outright (memory of the plan).
MAX_GRID_POINTS = 1_000_000


def s_grid(start: float, stop: float, step: float) -> tuple[float, ...]:
    """start, start + step, ... <= stop, computed in decimal so 0.05 * k is exactly as written."""
    if stop < start:
        raise StudyError(f"grid.s.stop = {stop!r}: must be >= grid.s.start = {start!r}")
    d_start, d_stop, d_step = (Decimal(repr(float(x))) for x in (start, stop, step))
    n = int((d_stop - d_start) / d_step + Decimal("1e-9"))
    if n + 1 > MAX_GRID_POINTS:
        raise StudyError(f"grid.s has {n + 1} points: at most {MAX_GRID_POINTS} are allowed; use a larger step")
    return tuple(float(d_start + k * d_step) for k in range(n + 1))


def unique_values(name: str, values: list[float]) -> tuple[float, ...]:
    seen = set()
    for i, v in enumerate(values):
        if v in seen:
            raise StudyError(f"{name}[{i}] = {v!r}: duplicate value; each value may appear once")
        seen.add(v)
    return tuple(float(v) for v in values)


def check_range(name: str, values: tuple[float, ...], *, low: float, strict: bool, why: str) -> None:
    for i, v in enumerate(values):
        if (v <= low) if strict else (v < low):
            op = ">" if strict else ">="
            raise StudyError(f"{name}[{i}] = {v!r}: must be {op} {low:g} ({why})")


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


def on_grid(name: str, value: float, grid: tuple[float, ...], axis: str) -> float:
    i = grid_index(grid, value)
    if i is None:
        raise StudyError(f"{name} = {value!r}: not on the grid's {axis} values; nearest: {nearest_text(grid, value)}")
    return grid[i]
