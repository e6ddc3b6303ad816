"""The ``orbits`` section of a study: periodic orbits continued in s and their bifurcations.

With an ``orbits`` section every cell (zeta0, p) gets one orbit task
(:mod:`pipeline.stages.orbits`): the cell's period-1 branch from its low-s orbit and, if
``periods`` lists 2, the period-2 branch of each of its period doublings
(:func:`rotorkernel.branches.cell_branches`, docs/model.md section 11). The branches are
continued over ``s_range`` (default: the grid's s range).
"""

from __future__ import annotations

from typing import Any

from pydantic import Field, field_validator, model_validator

from rotorkernel.defaults import BRANCH_MAX_STEPS_PER_REV

from .chart import Chart
from .schema import Frozen

#: Orbit periods a study may ask for: the period-1 branch, and period-2 branches switched onto at its doublings.
PERIODS = (1, 2)
#: The published step count per revolution, where every branch starts (rotorkernel.branches.cell_branches).
STEPS_PER_REV = 600


class Orbits(Frozen):
    """Orbit settings of a study (all of them change computed numbers).

    periods : a subset of :data:`PERIODS` containing 1, held in ascending order.
    s_range : [s_start, s_end] of the continuation; None: the grid's s range.
    steps_per_rev : step count a branch is first continued at.
    max_steps_per_rev : largest step count a branch is refined to
        (:data:`rotorkernel.defaults.BRANCH_MAX_STEPS_PER_REV`).
    chart : the stability chart's settings (:mod:`pipeline.study.chart`); None: no chart stage.
    """

    periods: tuple[int, ...] = Field(PERIODS, min_length=1)
    s_range: tuple[float, float] | None = None
    steps_per_rev: int = Field(STEPS_PER_REV, ge=1)
    max_steps_per_rev: int = Field(BRANCH_MAX_STEPS_PER_REV, ge=1)
    chart: Chart | None = None

    @field_validator("periods", "s_range", mode="before")
    @classmethod
    def _as_tuple(cls, v: Any) -> Any:
        return tuple(v) if isinstance(v, list) else v

    @field_validator("periods")
    @classmethod
    def _periods(cls, v: tuple[int, ...]) -> tuple[int, ...]:
        if 1 not in v or len(set(v)) != len(v) or not set(v) <= set(PERIODS):
            raise ValueError(f" = {list(v)}: must list 1 and optionally 2, each once")
        return tuple(sorted(v))

    @field_validator("s_range")
    @classmethod
    def _s_range(cls, v: tuple[float, float] | None) -> tuple[float, float] | None:
        if v is not None and not 0.0 < v[0] < v[1]:
            raise ValueError(f" = {list(v)}: must be [s_start, s_end] with 0 < s_start < s_end")
        return v

    @model_validator(mode="after")
    def _steps(self) -> Orbits:
        if self.max_steps_per_rev < self.steps_per_rev:
            raise ValueError(f".max_steps_per_rev = {self.max_steps_per_rev}: must be >= steps_per_rev "
                             f"({self.steps_per_rev})")
        return self

    def cell_range(self, s_grid: tuple[float, ...]) -> tuple[float, float]:
        """[s_start, s_end] of every cell's continuation."""
        return self.s_range if self.s_range is not None else (s_grid[0], s_grid[-1])
