"""A cell's stored branches and bifurcations as plain arrays, for the figures and the comparison.

Reads one cell's chunks of the store's ``orbits`` group (:mod:`pipeline.store.orbits`);
nothing is integrated. A cell without the group, or whose orbits are not done, has none.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import zarr

from ..errors import StoreError
from ..store.orbits import BIFURCATION_TYPES, GROUP

#: The arrays the figures and the comparison read (``point_section``, ``point_size``: the orbits'
#: section points and sizes, stored since the orbits stage integrates its orbits once).
READ = ("branch_period", "branch_n_points", "point_s", "point_stable", "point_multipliers", "point_section",
        "point_size", "bif_s", "bif_type", "bif_branch")


@dataclass(frozen=True)
class StoredBranch:
    """One branch of a cell, in continuation order.

    slot : its slot in the store. period : revolutions. s : (n,). section : (n, period, 10) the
    orbits' points on the section. size : (n, 2) peak-to-peak of x2, y2 over the period.
    stable : (n,) bool. max_mu : (n,) largest Floquet multiplier modulus.
    """

    slot: int
    period: int
    s: np.ndarray
    section: np.ndarray
    size: np.ndarray
    stable: np.ndarray
    max_mu: np.ndarray


@dataclass(frozen=True)
class StoredBifurcation:
    """A located bifurcation: s, type (:data:`pipeline.store.orbits.BIFURCATION_TYPES`), branch slot."""

    s: float
    type: str
    branch: int


@dataclass(frozen=True)
class CellOrbits:
    """A cell's branches and bifurcations."""

    branches: tuple[StoredBranch, ...]
    bifurcations: tuple[StoredBifurcation, ...]

    def on_branch(self, slot: int) -> tuple[StoredBifurcation, ...]:
        return tuple(b for b in self.bifurcations if b.branch == slot)


def _require_arrays(o: zarr.Group) -> None:
    missing = [n for n in READ if n not in o]
    if missing:
        raise StoreError(f"the store's orbits group has no {', '.join(missing)} (written before the orbits' "
                         "section points were stored): add them with scripts/add_orbit_shapes.py STUDY STORE, "
                         "or run with --overwrite")


def cell_orbits(group: zarr.Group, iz: int, ip: int) -> CellOrbits | None:
    """The stored orbits of cell (iz, ip); None without an orbits group or before the cell is done."""
    if GROUP not in group:
        return None
    o = group[GROUP]
    if not int(o["done"][iz, ip]):
        return None
    _require_arrays(o)
    a = {n: np.asarray(o[n][iz, ip]) for n in READ}
    branches = []
    for k in np.flatnonzero(a["branch_period"] >= 1):
        n, period = int(a["branch_n_points"][k]), int(a["branch_period"][k])
        mu = a["point_multipliers"][k, :n]
        branches.append(StoredBranch(int(k), period, a["point_s"][k, :n], a["point_section"][k, :n, :period],
                                     a["point_size"][k, :n], a["point_stable"][k, :n] == 1,
                                     np.hypot(mu[:, 0], mu[:, 1]).max(axis=1)))
    bifs = tuple(StoredBifurcation(float(a["bif_s"][i]), BIFURCATION_TYPES[int(a["bif_type"][i])],
                                   int(a["bif_branch"][i])) for i in np.flatnonzero(a["bif_type"] >= 0))
    return CellOrbits(tuple(branches), bifs)
