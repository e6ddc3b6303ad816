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

from dataclasses import asdict, dataclass

from rotorkernel.attractors import DEFAULT_EXTEND_REVS
from rotorkernel.starts import DEFAULT_BOX, StartBox

#: Sweep directions a census may ask for; ``up`` is the study's own sweep and always runs.
DIRECTIONS = ("up", "down")


@dataclass(frozen=True)
class Census:
    """Census settings of a study (all of them change computed numbers).

    directions : sweeps to run, a subset of :data:`DIRECTIONS` containing ``up``.
    ensemble_size : random starts per point (0: none).
    seed : seed of the random starts (``numpy.random.SeedSequence``).
    box : where random starts are drawn (:class:`rotorkernel.starts.StartBox`).
    extend_revs : revolutions a periodic record is followed to merge arcs of one slow torus
        (:data:`rotorkernel.attractors.DEFAULT_EXTEND_REVS`).
    """

    directions: tuple[str, ...] = ("up", "down")
    ensemble_size: int = 16
    seed: int = 1
    box: StartBox = DEFAULT_BOX
    extend_revs: int = DEFAULT_EXTEND_REVS

    @property
    def down(self) -> bool:
        return "down" in self.directions

    def identity(self) -> dict:
        """What enters the study's identity hash (only for a study with a census)."""
        return {"directions": list(self.directions), "ensemble": {"size": self.ensemble_size, "seed": self.seed},
                "box": {**asdict(self.box), "eps_range": list(self.box.eps_range)},
                "extend_revs": self.extend_revs}
