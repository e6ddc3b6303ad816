"""The attractor census of a study: downward sweeps and ensembles of random starts, planned as tasks.

With a ``census`` section, every cell gets, besides its upward chain:

- a *downward chain* (``directions`` includes ``down``): the cell's s-grid swept from the top
  down, starting from the upward sweep's final state at the top s, cut into the same segments as
  the upward chain (taken in reverse order, so each task writes whole chunks of its own);
- one *ensemble task* per segment (``ensemble.size`` > 0): at each point of the segment,
  ``size`` independent random starts (:mod:`rotorkernel.starts`, seeded per point), each
  integrated for the study's transient and record; then the records of the upward sweep, the
  downward sweep and the ensemble are grouped into distinct attractors
  (:mod:`rotorkernel.attractors`). An ensemble task runs after the upward and downward tasks of
  its segment, whose records it reads from the store.

A point's census depends only on the seed and the point, never on the segmentation or the
worker count: each member starts from its own seeded state, and the downward chain, like the
upward one, is segmentation-invariant.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, create_model, field_validator

from rotorkernel.defaults import DEFAULT_EXTEND_REVS
from rotorkernel.starts import StartBox

from .schema import Frozen, KernelSection, kernel_fields

#: Sweep directions a census may ask for; ``up`` is the study's own sweep and always runs.
DIRECTIONS = ("up", "down")


class _BoxBase(KernelSection):
    kernel_type = StartBox

    @property
    def start_box(self) -> StartBox:
        """Where the random starts are drawn (:class:`rotorkernel.starts.StartBox`)."""
        return self._kernel


#: ``census.box``: the keys and defaults of :class:`rotorkernel.starts.StartBox`.
Box = create_model("Box", __base__=_BoxBase, __module__=__name__, **kernel_fields(StartBox))


class Ensemble(Frozen):
    """Random starts per point (``size``, 0: none) and their ``seed`` (``numpy.random.SeedSequence``)."""

    size: int = Field(16, ge=0)
    seed: int = Field(1, ge=0)


class Census(Frozen):
    """Census settings of a study (all of them change computed numbers).

    directions : sweeps to run, a subset of :data:`DIRECTIONS` containing ``up``, held in that order.
    ensemble : random starts per point and their seed.
    box : where random starts are drawn (:class:`rotorkernel.starts.StartBox`).
    extend_revs : revolutions a periodic record is followed to merge arcs of one slow torus
        (:data:`rotorkernel.defaults.DEFAULT_EXTEND_REVS`).
    """

    directions: tuple[Literal["up", "down"], ...] = Field(DIRECTIONS, min_length=1)
    ensemble: Ensemble = Ensemble()
    box: Box = Box()
    extend_revs: int = Field(DEFAULT_EXTEND_REVS, ge=1)

    @field_validator("directions", mode="before")
    @classmethod
    def _as_tuple(cls, v: Any) -> Any:
        return tuple(v) if isinstance(v, list) else v

    @field_validator("directions")
    @classmethod
    def _directions(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if "up" not in v or len(set(v)) != len(v):
            raise ValueError(f" = {list(v)}: must list 'up' (the study's sweep) and optionally 'down', each once")
        return tuple(d for d in DIRECTIONS if d in v)

    @property
    def down(self) -> bool:
        return "down" in self.directions

    @property
    def ensemble_size(self) -> int:
        return self.ensemble.size

    @property
    def seed(self) -> int:
        return self.ensemble.seed

    def identity(self) -> dict:
        """What enters the study's identity hash (only for a study with a census)."""
        return self.model_dump(mode="json")
