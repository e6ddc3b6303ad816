"""The shape of continued periodic orbits: their points on the section and their size.

Each point of a branch (a period-k orbit at one s) is integrated once around its period with
the sweep's RK4 (:func:`rotorkernel.integrate.trajectory`) at the step count the point was
solved at (a branch's own, or more on a locally refined stretch), from its state at tau = 0. Kept per point:

- ``section``: the state at tau = 2 pi r for r = 0 .. k - 1, the orbit's k points on the
  stroboscopic section (row 0 is the orbit's state; a period-2 whirl has two);
- ``size``: the peak-to-peak of the rotor's x2 and y2 over every RK4 step of the period, the
  orbit's size (the published study calls the T-periodic motion of its Fig. 14 "about 1" in it).

Plain numpy over the existing kernel; nothing here is a new integrator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .integrate import trajectory
from .params import IX2, IY2, N_STATE, ModelParams
from .status import OK

#: The rotor coordinates whose peak-to-peak over the period is an orbit's size, in ``size`` order.
SIZE_VARS = ("x2", "y2")
SIZE_INDEX = (IX2, IY2)


@dataclass(frozen=True)
class OrbitShapes:
    """Section points and sizes of the points of one branch.

    Attributes
    ----------
    period : the orbit period in revolutions.
    section : (n_points, period, 10) state at tau = 2 pi r, r = 0 .. period - 1 (NaN where the
        integration diverged).
    size : (n_points, 2) peak-to-peak of x2 and y2 over the period (NaN where it diverged).
    """

    period: int
    section: np.ndarray
    size: np.ndarray


def orbit_shapes(states, s_values, zeta0: float, p: float, params: ModelParams = ModelParams(), *,
                 period: int, steps_per_rev) -> OrbitShapes:
    """Section points and sizes of the period-``period`` orbits ``states`` (n, 10) at ``s_values`` (n,).

    Every orbit is integrated ``period`` revolutions from its state at ``steps_per_rev``: one
    step count for all, or one per orbit (n,).
    """
    u = np.asarray(states, dtype=np.float64).reshape(-1, N_STATE)
    s = np.asarray(s_values, dtype=np.float64).reshape(-1)
    if s.shape[0] != u.shape[0]:
        raise ValueError(f"{u.shape[0]} states and {s.shape[0]} speed ratios: one s per state")
    if int(period) != period or period < 1:
        raise ValueError(f"period = {period!r}: must be an integer >= 1 (revolutions)")
    steps = np.broadcast_to(np.asarray(steps_per_rev, dtype=np.int64), s.shape)
    k = int(period)
    section = np.full((u.shape[0], k, N_STATE), np.nan)
    size = np.full((u.shape[0], len(SIZE_INDEX)), np.nan)
    for i in range(u.shape[0]):
        n = int(steps[i])
        tr = trajectory(u[i], float(s[i]), zeta0, p, params, steps_per_rev=n, revs=k)
        if tr.status != OK:
            continue
        section[i] = tr.states[0:k * n:n]
        rotor = tr.states[:, SIZE_INDEX]
        size[i] = rotor.max(axis=0) - rotor.min(axis=0)
    return OrbitShapes(k, section, size)


def branch_shapes(branches, params: ModelParams = ModelParams()) -> list[OrbitShapes]:
    """:func:`orbit_shapes` of every :class:`rotorkernel.branches.OrbitBranch` of ``branches``, in order."""
    out = []
    for ob in branches:
        pts = ob.branch.points
        states = np.array([pt.state for pt in pts], dtype=np.float64).reshape(-1, N_STATE)
        out.append(orbit_shapes(states, [pt.s for pt in pts], ob.zeta0, ob.p, params, period=ob.period,
                                steps_per_rev=ob.point_steps))
    return out
