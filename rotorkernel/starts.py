"""Random starts of an ensemble at one point of a study, reproducible from a seed.

An ensemble of ``size`` starts at grid point ``(i_zeta0, i_p, i_s)`` is drawn from its own
random stream, ``numpy.random.SeedSequence(seed, spawn_key=(i_zeta0, i_p, i_s))``: a point's
starts depend only on the seed and the point's place in the grid, never on which other points
are drawn, in which order, in which task or on which worker.

The first ``perturbed`` starts are the continuation state at the point (the state the upward
sweep started that point from) with each position and velocity moved by a uniform amount in
``[-perturbation, perturbation]`` clearances, eps moved likewise by up to ``perturbation`` /
10 (kept between ``eps_range[0]`` and the larger of ``eps_range[1]`` and the continuation's
own eps, so never nearer the wall than the continuation state or the box) and phi by up to ``perturbation`` radians. The others are drawn
uniformly from the box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import IEPS, IPHI, N_STATE

#: Index of the eight position and velocity components in a state vector.
_MOTION = slice(0, IEPS)


@dataclass(frozen=True)
class StartBox:
    """Where random starts are drawn (lengths in clearances, velocities per unit tau).

    Attributes
    ----------
    housing_position, housing_velocity, disk_position, disk_velocity : half-widths of the
        uniform ranges of (x0, y0), (vx0, vy0), (x2, y2) and (vx2, vy2). The 1st to 99th
        percentiles of the final states of the published study's upward sweeps (jobs/paper.yaml,
        the 2364 points that did not diverge) lie within +-11.7, +-5.6, +-7.5 and +-3.1; the
        defaults 13, 7, 8 and 4 cover them with a margin of about one unit.
    eps_range : (lo, hi) of the journal eccentricity ratio, inside the oil-film model's (0, 1).
        (0.05, 0.9): away from the wall (eps -> 1), where the model is singular.
    perturbed : how many of the starts are perturbations of the continuation state.
    perturbation : size of those perturbations (clearances). 0.1: small against every
        attractor size of interest (>= 1 clearance for the tori and 2-cycles of the study).
    """

    housing_position: float = 13.0
    housing_velocity: float = 7.0
    disk_position: float = 8.0
    disk_velocity: float = 4.0
    eps_range: tuple[float, float] = (0.05, 0.9)
    perturbed: int = 4
    perturbation: float = 0.1

    def __post_init__(self) -> None:
        for name in ("housing_position", "housing_velocity", "disk_position", "disk_velocity", "perturbation"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
                raise ValueError(f"StartBox.{name} = {v!r}: must be a finite number >= 0")
        lo, hi = self.eps_range
        if not (0.0 < lo < hi < 1.0):
            raise ValueError(f"StartBox.eps_range = {self.eps_range!r}: must be (lo, hi) with 0 < lo < hi < 1")
        if isinstance(self.perturbed, bool) or not isinstance(self.perturbed, int) or self.perturbed < 0:
            raise ValueError(f"StartBox.perturbed = {self.perturbed!r}: must be an integer >= 0")


DEFAULT_BOX = StartBox()


def point_rng(seed: int, point: tuple[int, int, int]) -> np.random.Generator:
    """The random stream of one grid point (see the module docstring)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed = {seed!r}: must be an integer >= 0")
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=tuple(int(i) for i in point)))


def ensemble_starts(size: int, seed: int, point: tuple[int, int, int], continuation: np.ndarray | None = None,
                    box: StartBox = DEFAULT_BOX) -> np.ndarray:
    """(size, 10) starts of the ensemble at ``point`` = (i_zeta0, i_p, i_s).

    ``continuation`` is the upward sweep's start state there; without it (or if it is not
    finite) no start is a perturbation and all are drawn from the box.
    """
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ValueError(f"size = {size!r}: must be an integer >= 1")
    rng = point_rng(seed, point)
    hp, hv, dp, dv = box.housing_position, box.housing_velocity, box.disk_position, box.disk_velocity
    half = np.array([hp, hv, hp, hv, dp, dv, dp, dv])  # STATE_VARS order
    out = np.empty((size, N_STATE))
    out[:, _MOTION] = rng.uniform(-1.0, 1.0, (size, 8)) * half
    out[:, IEPS] = rng.uniform(*box.eps_range, size)
    out[:, IPHI] = rng.uniform(0.0, 2.0 * math.pi, size)
    kick = rng.uniform(-1.0, 1.0, (size, N_STATE))
    n_pert = min(box.perturbed, size)
    if continuation is not None and n_pert and np.all(np.isfinite(continuation)):
        c = np.asarray(continuation, dtype=np.float64)
        out[:n_pert] = c + kick[:n_pert] * box.perturbation
        lo, hi = box.eps_range[0], max(box.eps_range[1], float(c[IEPS]))
        out[:n_pert, IEPS] = np.clip(c[IEPS] + kick[:n_pert, IEPS] * box.perturbation / 10, lo, hi)
    return out
