"""``rotorpipe cell --orbits``: the periodic orbits at one point (zeta0, p, s) of a study with orbits.

The branches come from the store's ``orbits`` group when it holds the cell (``source``
"store"), else from :func:`pipeline.stages.orbits.compute_cell` in-process ("computed": the branch of
the low-s orbit, found from the study's sweep integrated up to it, and those of its doublings; the
seeded branches need the sweep's store). Every
crossing of s by a branch gives a guess, its point nearest s, which
:func:`rotorkernel.orbits.periodic_orbit` solves at s exactly (period and step count of the branch).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rotorkernel.orbits import periodic_orbit

from ..errors import UserError
from ..stages.chain import Continuation
from ..stages.orbits import compute_cell, first_orbit_indices, first_orbit_states, orbits_context
from ..stages.sweep import sweep_points
from ..store.layout import open_store, require_identity, store_path
from ..store.orbits import GROUP
from .cell import on_grid

#: Two solved orbits of one period closer than this (max norm, clearance units) are the same orbit.
SAME_ORBIT = 1e-6


@dataclass(frozen=True)
class CellOrbits:
    """The orbits at a point and where their branches came from (``store`` or ``computed``)."""

    zeta0: float
    p: float
    s: float
    source: str
    orbits: tuple[dict, ...]

    def as_json(self) -> dict:
        return {"zeta0": self.zeta0, "p": self.p, "s": self.s, "source": self.source, "orbits": list(self.orbits)}


def _stored_branches(store: Path, study, iz: int, ip: int):
    """[(period, steps_per_rev, s of points, states of points)] of the stored cell, or None if not stored."""
    path = store if (store / "zarr.json").is_file() else store_path(store)
    g = open_store(path)
    require_identity(g, study, where=path, remedy="pass the study file the store was made with")
    if GROUP not in g or not int(g[GROUP]["done"][iz, ip]):
        return None
    o = g[GROUP]
    out = []
    for b in np.nonzero(np.asarray(o["branch_period"][iz, ip]) >= 0)[0]:
        n = int(o["branch_n_points"][iz, ip, b])
        out.append((int(o["branch_period"][iz, ip, b]), int(o["branch_steps_per_rev"][iz, ip, b]),
                    np.asarray(o["point_s"][iz, ip, b, :n]), np.asarray(o["point_state"][iz, ip, b, :n])))
    return out


def _computed_branches(study, zeta0: float, p: float):
    """The stage's branches of the cell without seeds, its first orbit from the study's sweep integrated
    here from the grid's first speed up to the points the stage reads from the store (the same bits:
    the sweep does not depend on its segmentation; for an s-range that starts high on the grid, that
    is most of the cell's sweep)."""
    ctx = orbits_context(study)
    idx = first_orbit_indices(ctx)
    states = None
    if idx is not None:
        start = Continuation(tuple(float(x) for x in study.initial_state), False)
        r = sweep_points(study.model.params, study.numerics, start, study.s[:idx[-1] + 1], zeta0, p,
                         study.initial_state)
        states = first_orbit_states(ctx, idx, r.final_state, r.status)
    return [(ob.period, ob.steps_per_rev, ob.branch.s, np.array([pt.state for pt in ob.branch.points]))
            for ob in compute_cell(ctx, zeta0, p, sweep_states=states).branches]


def _guesses(s_pts: np.ndarray, s: float) -> list[int]:
    """Index of the point nearest s on each stretch of the branch that crosses s (once each)."""
    out: list[int] = [0] if len(s_pts) == 1 and s_pts[0] == s else []
    for i in range(len(s_pts) - 1):
        a, b = s_pts[i] - s, s_pts[i + 1] - s
        k = i if abs(a) <= abs(b) else i + 1
        if a * b <= 0 and k not in out:
            out.append(k)
    return out


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Two orbit states (model layout) are one orbit: positions, velocities and eps agree (phi follows)."""
    return float(np.max(np.abs(a[:9] - b[:9]))) < SAME_ORBIT


def _orbit_row(orbit) -> dict:
    mu = orbit.multipliers
    return {"period": orbit.period, "stable": bool(np.max(np.abs(mu)) < 1.0),
            "max_abs_multiplier": float(np.max(np.abs(mu))), "multipliers": [[float(m.real), float(m.imag)] for m in mu],
            "state": [float(x) for x in orbit.state], "converged": bool(orbit.converged),
            "steps_per_rev": int(orbit.steps_per_rev)}


def cell_orbits(study, zeta0: float, p: float, s: float, store: Path | None = None) -> CellOrbits:
    """The orbits at (zeta0, p, s): see the module docstring."""
    if study.orbits is None:
        raise UserError("--orbits needs a study with an orbits section (orbits: {periods: [1, 2]})")
    iz, ip = on_grid("zeta0", zeta0, study.zeta0), on_grid("p", p, study.p)
    lo, hi = study.orbits.cell_range(study.s)
    if not lo <= s <= hi:
        raise UserError(f"--s {s:g} is outside the orbits' s range [{lo:g}, {hi:g}]")
    branches = _stored_branches(Path(store), study, iz, ip) if store is not None else None
    source = "store" if branches is not None else "computed"
    if branches is None:
        branches = _computed_branches(study, study.zeta0[iz], study.p[ip])
    found: list = []
    for period, steps, s_pts, states in branches:
        for i in _guesses(s_pts, s):
            orbit = periodic_orbit(states[i], s, study.zeta0[iz], study.p[ip], study.model.params, period=period,
                                   steps_per_rev=steps, max_steps_per_rev=max(steps, study.orbits.max_steps_per_rev))
            if not any(o.period == orbit.period and _same(o.state, orbit.state) for o in found):
                found.append(orbit)
    return CellOrbits(float(study.zeta0[iz]), float(study.p[ip]), float(s), source,
                      tuple(_orbit_row(o) for o in found))
