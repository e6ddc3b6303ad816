"""The ``orbits.chart`` section of a study: the stability chart's bifurcation curves in (zeta0, s).

With it the chart stage (:mod:`pipeline.stages.chart`) continues, per p, the period-doubling
and Neimark-Sacker points that bound the stable stretches of the orbits stage's branches
in zeta0 over ``zeta0_range`` (:func:`rotorkernel.bifurcation_curves.rotor_curve`), with zeta0
steps of at most ``max_step``.
"""

from __future__ import annotations

from typing import Any

from pydantic import field_validator, model_validator

from .schema import Frozen

#: Default zeta0 range of the chart: issue 22's dense set, 0.005 to 0.3 (the paper's 0.01 to 0.2 inside it).
ZETA0_RANGE = (0.005, 0.3)
#: Default largest zeta0 step of a curve: the dense set's spacing (25 values over 0.005 to 0.3 are 0.012 apart).
MAX_STEP = 0.005


class Chart(Frozen):
    """Chart settings (both change computed numbers).

    zeta0_range : [zeta0_min, zeta0_max] every curve is continued over, 0 < zeta0_min < zeta0_max.
    max_step : largest zeta0 step of a curve, > 0 and at most the range's width.
    """

    zeta0_range: tuple[float, float] = ZETA0_RANGE
    max_step: float = MAX_STEP

    @field_validator("zeta0_range", mode="before")
    @classmethod
    def _as_tuple(cls, v: Any) -> Any:
        return tuple(v) if isinstance(v, list) else v

    @field_validator("zeta0_range")
    @classmethod
    def _range(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not 0.0 < v[0] < v[1]:
            raise ValueError(f" = {list(v)}: must be [zeta0_min, zeta0_max] with 0 < zeta0_min < zeta0_max")
        return v

    @model_validator(mode="after")
    def _step(self) -> Chart:
        width = self.zeta0_range[1] - self.zeta0_range[0]
        if not 0.0 < self.max_step <= width:
            raise ValueError(f".max_step = {self.max_step!r}: must be > 0 and at most the zeta0 range's width "
                             f"({width:g})")
        return self
