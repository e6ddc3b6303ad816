"""The orbits group of a study's store: per cell its branches of periodic orbits and their bifurcations.

Layout of ``<output>/store.zarr/orbits`` (one chunk per cell in every array, so a cell's task
writes whole chunks of its own):

- ``branch_period``, ``branch_steps_per_rev``, ``branch_n_points``, ``branch_converged`` (points
  that passed the n/2n check), ``branch_origin`` (:data:`BRANCH_ORIGINS` index) ``[zeta0, p, branch]``
  (-1 / 0 in unused slots);
- ``stable_from``, ``stable_to[zeta0, p, branch, interval]``: the branch's stable stretches (NaN unused);
- per branch point ``[zeta0, p, branch, point]``: ``point_s``, ``point_stable`` (1 stable, 0 not,
  -1 unused), ``point_converged``, ``point_steps_per_rev`` (the steps it was solved at: more than
  the branch's on a locally refined stretch, -1 unused); ``point_state[..., var]`` (the model's layout) and
  ``point_multipliers[..., 2, multiplier]`` (real and imaginary parts, largest modulus first);
  ``point_section[..., revolution, var]``, the orbit's points on the section (the state at
  tau = 2 pi r for r below the branch's period, NaN beyond) and ``point_size[..., size_var]``,
  the peak-to-peak of x2 and y2 over the period (:mod:`rotorkernel.orbit_shape`), so the report
  draws and measures the orbits without integrating;
- per bifurcation ``[zeta0, p, bifurcation]``: ``bif_s``, ``bif_type`` (:data:`BIFURCATION_TYPES`
  index, -1 unused), ``bif_period``, ``bif_multiplier[..., 2]``, ``bif_rotation_number`` (NaN
  unless a Neimark-Sacker point), ``bif_branch`` (the slot of its branch);
- ``done[zeta0, p]`` (written 0 for every cell with the store, 1 once the cell's data are written)
  and ``seconds[zeta0, p]``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import zarr

from rotorkernel import N_STATE
from rotorkernel.bifurcations import FOLD, NEIMARK_SACKER, PERIOD_DOUBLING
from rotorkernel.branch_data import ContinuationSettings
from rotorkernel.orbit_shape import SIZE_VARS

from ..study.orbits import PERIODS

from .checksums import create_checked_array, for_writing
from .segments import SegmentFlags

#: Name of the orbits subgroup of the store.
GROUP = "orbits"
#: Path of the group's done flags, one per cell.
DONE = f"{GROUP}/done"


def _covered(node: str) -> bool:
    """Every array of the group but its flags: a cell's chunks, recomputed when one is damaged."""
    return node.startswith(f"{GROUP}/") and node != DONE


#: The orbits stage's done flags for verification and repair (pipeline.store.segments).
ORBITS_SEGMENTS = (SegmentFlags(DONE, _covered, "orbit cell", per_cell=True),)
#: Where a branch started, in the order of its ``branch_origin`` code (rotorkernel.branches.OrbitBranch.origin).
BRANCH_ORIGINS = ("low-s", "doubling", "seed", "census")
#: Bifurcation types in the order of their ``bif_type`` code (the names rotorkernel.bifurcations uses).
BIFURCATION_TYPES = (PERIOD_DOUBLING, NEIMARK_SACKER, FOLD)
#: Slots per cell: branches (the period-1 one and its doublings' period-2 ones), stable stretches
#: per branch, bifurcations. Generous for the paper's cells (at most 1 + 2 branches, 6 bifurcations).
MAX_BRANCHES = 16
MAX_INTERVALS = 16
MAX_BIFURCATIONS = 128
#: Point slots per branch: the continuation's cap on a branch's points (ContinuationSettings.max_points).
MAX_POINTS = ContinuationSettings.__dataclass_fields__["max_points"].default
#: Multipliers per orbit (the state's dimension).
N_MULTIPLIERS = N_STATE
#: Section points per orbit: one per revolution of the longest period a study may ask for.
MAX_PERIOD = max(PERIODS)


def _array(g, name, shape, dtype, fill, dims, meaning: str) -> None:
    chunks = (1, 1) + tuple(shape[2:])
    create_checked_array(g, name, shape=shape, chunks=chunks, dtype=dtype, fill_value=fill,
                         dimension_names=dims, attributes={"long_name": meaning})


def create_orbits(root: zarr.Group, study, max_points: int) -> None:
    """Create the empty orbits group in a new store; ``max_points`` per branch (the continuation's cap)."""
    g = root.create_group(GROUP)
    cell, cd = (len(study.zeta0), len(study.p)), ["zeta0", "p"]
    b, bd = (*cell, MAX_BRANCHES), cd + ["branch"]
    pt, ptd = (*b, max_points), bd + ["point"]
    for name, dtype, fill, meaning in (
            ("branch_period", np.int16, -1, "orbit period of the branch (revolutions), -1 unused"),
            ("branch_steps_per_rev", np.int32, -1, "RK4 steps per revolution the branch was continued at"),
            ("branch_n_points", np.int32, 0, "points on the branch"),
            ("branch_converged", np.int32, 0, "points that agree with their solve at twice the steps"),
            ("branch_origin", np.int8, -1, "0 the cell's low-s orbit, 1 a period doubling, 2 a sweep seed, 3 a census orbit")):
        _array(g, name, b, dtype, fill, bd, meaning)
    for name in ("stable_from", "stable_to"):
        _array(g, name, (*b, MAX_INTERVALS), np.float64, np.nan, bd + ["interval"], f"stable stretch: {name[7:]} s")
    _array(g, "point_s", pt, np.float64, np.nan, ptd, "speed ratio of the branch point")
    _array(g, "point_stable", pt, np.int8, -1, ptd, "1 if every multiplier lies inside the unit circle")
    _array(g, "point_converged", pt, np.int8, -1, ptd, "1 if the point passed the n/2n step check")
    _array(g, "point_steps_per_rev", pt, np.int32, -1, ptd, "RK4 steps per revolution the point was solved at")
    _array(g, "point_state", (*pt, N_STATE), np.float64, np.nan, ptd + ["var"], "orbit state at tau = 0")
    _array(g, "point_multipliers", (*pt, 2, N_MULTIPLIERS), np.float64, np.nan, ptd + ["part", "multiplier"],
           "Floquet multipliers (real, imaginary), largest modulus first")
    create_shape_arrays(g, max_points)
    bf, bfd = (*cell, MAX_BIFURCATIONS), cd + ["bifurcation"]
    _array(g, "bif_s", bf, np.float64, np.nan, bfd, "speed ratio of the bifurcation")
    _array(g, "bif_type", bf, np.int8, -1, bfd, "0 period-doubling, 1 neimark-sacker, 2 fold, -1 unused")
    _array(g, "bif_period", bf, np.int16, -1, bfd, "period of the branch it lies on")
    _array(g, "bif_branch", bf, np.int16, -1, bfd, "branch slot it lies on")
    _array(g, "bif_multiplier", (*bf, 2), np.float64, np.nan, bfd + ["part"], "critical multiplier (re, im)")
    _array(g, "bif_rotation_number", bf, np.float64, np.nan, bfd, "arg(mu) / 2 pi of a Neimark-Sacker point")
    _array(g, "done", cell, np.uint8, 0, cd, "1 once the cell's orbits are written")
    for_writing(g["done"])[...] = 0  # every flag on disk from the start, so a deleted one is detectable
    _array(g, "seconds", cell, np.float64, np.nan, cd, "wall seconds of the cell's task")


def create_shape_arrays(g: zarr.Group, max_points: int) -> None:
    """Create ``point_section`` and ``point_size`` in the orbits group ``g`` (empty, NaN)."""
    pt = (*g["point_s"].shape[:3], max_points)
    ptd = ["zeta0", "p", "branch", "point"]
    _array(g, "point_section", (*pt, MAX_PERIOD, N_STATE), np.float64, np.nan, ptd + ["revolution", "var"],
           "orbit state at tau = 2 pi r for each revolution r of its period (NaN beyond)")
    _array(g, "point_size", (*pt, len(SIZE_VARS)), np.float64, np.nan, ptd + ["size_var"],
           "peak-to-peak of x2 and y2 over the orbit's period")


def orbits_group(path: Path | str, mode: str = "r") -> zarr.Group:
    return zarr.open_group(str(path), mode=mode, zarr_format=3)[GROUP]


def _cell_arrays(branches, shapes, max_points: int) -> dict[str, np.ndarray]:
    """The cell's chunks of every array (fill-valued where unused) from its ``OrbitBranch`` list and
    their :class:`rotorkernel.orbit_shape.OrbitShapes` (one per branch, in the same order)."""
    if len(branches) > MAX_BRANCHES:
        raise ValueError(f"{len(branches)} branches: the store holds at most {MAX_BRANCHES} per cell")
    g = {n: np.full(shape, fill, dtype) for n, shape, fill, dtype in (
        ("branch_period", MAX_BRANCHES, -1, np.int16), ("branch_steps_per_rev", MAX_BRANCHES, -1, np.int32),
        ("branch_n_points", MAX_BRANCHES, 0, np.int32), ("branch_converged", MAX_BRANCHES, 0, np.int32),
        ("branch_origin", MAX_BRANCHES, -1, np.int8),
        ("stable_from", (MAX_BRANCHES, MAX_INTERVALS), np.nan, np.float64),
        ("stable_to", (MAX_BRANCHES, MAX_INTERVALS), np.nan, np.float64),
        ("point_s", (MAX_BRANCHES, max_points), np.nan, np.float64),
        ("point_stable", (MAX_BRANCHES, max_points), -1, np.int8),
        ("point_converged", (MAX_BRANCHES, max_points), -1, np.int8),
        ("point_steps_per_rev", (MAX_BRANCHES, max_points), -1, np.int32),
        ("point_state", (MAX_BRANCHES, max_points, N_STATE), np.nan, np.float64),
        ("point_multipliers", (MAX_BRANCHES, max_points, 2, N_MULTIPLIERS), np.nan, np.float64))}
    for k, ob in enumerate(branches):
        pts, stable = ob.branch.points, ob.branch.stable_intervals()
        if len(pts) > max_points or len(stable) > MAX_INTERVALS:
            raise ValueError(f"branch {k}: {len(pts)} points, {len(stable)} stable stretches: the store holds "
                             f"at most {max_points} and {MAX_INTERVALS}")
        g["branch_period"][k], g["branch_steps_per_rev"][k] = ob.period, ob.steps_per_rev
        g["branch_n_points"][k], g["branch_converged"][k] = len(pts), int(ob.converged.sum())
        g["branch_origin"][k] = BRANCH_ORIGINS.index(ob.origin)
        for i, (a, b) in enumerate(stable):
            g["stable_from"][k, i], g["stable_to"][k, i] = a, b
        n = len(pts)
        g["point_s"][k, :n] = [pt.s for pt in pts]
        g["point_stable"][k, :n] = [pt.stable for pt in pts]
        g["point_converged"][k, :n] = ob.converged
        g["point_steps_per_rev"][k, :n] = ob.point_steps
        g["point_state"][k, :n] = [pt.state for pt in pts]
        mu = np.array([pt.multipliers for pt in pts], dtype=np.complex128)
        g["point_multipliers"][k, :n, 0], g["point_multipliers"][k, :n, 1] = mu.real, mu.imag
    g.update(shape_chunks([(ob.period, len(ob.branch.points)) for ob in branches], shapes, max_points))
    g.update(_bifurcation_arrays(branches))
    return g


def shape_chunks(branches: list[tuple[int, int]], shapes, max_points: int) -> dict[str, np.ndarray]:
    """A cell's chunks of ``point_section`` and ``point_size`` from the (period, n_points) of each of its
    branches and their :class:`rotorkernel.orbit_shape.OrbitShapes`, in the same order."""
    if len(shapes) != len(branches):
        raise ValueError(f"{len(branches)} branches and {len(shapes)} orbit shapes: one per branch")
    out = {"point_section": np.full((MAX_BRANCHES, max_points, MAX_PERIOD, N_STATE), np.nan),
           "point_size": np.full((MAX_BRANCHES, max_points, len(SIZE_VARS)), np.nan)}
    for k, ((period, n), shape) in enumerate(zip(branches, shapes)):
        if shape.period != period or period > MAX_PERIOD or shape.size.shape[0] != n:
            raise ValueError(f"branch {k}: shapes of {shape.size.shape[0]} period-{shape.period} orbits for "
                             f"{n} period-{period} points (at most period {MAX_PERIOD})")
        out["point_section"][k, :n, :period] = shape.section
        out["point_size"][k, :n] = shape.size
    return out


def _bifurcation_arrays(branches) -> dict[str, np.ndarray]:
    rows = [(k, b) for k, ob in enumerate(branches) for b in ob.branch.bifurcations]
    if len(rows) > MAX_BIFURCATIONS:
        raise ValueError(f"{len(rows)} bifurcations: the store holds at most {MAX_BIFURCATIONS} per cell")
    out = {"bif_s": np.full(MAX_BIFURCATIONS, np.nan), "bif_type": np.full(MAX_BIFURCATIONS, -1, np.int8),
           "bif_period": np.full(MAX_BIFURCATIONS, -1, np.int16), "bif_branch": np.full(MAX_BIFURCATIONS, -1, np.int16),
           "bif_multiplier": np.full((MAX_BIFURCATIONS, 2), np.nan),
           "bif_rotation_number": np.full(MAX_BIFURCATIONS, np.nan)}
    for i, (k, b) in enumerate(rows):
        out["bif_s"][i], out["bif_type"][i] = b.s, BIFURCATION_TYPES.index(b.type)
        out["bif_period"][i], out["bif_branch"][i] = b.period, k
        out["bif_multiplier"][i] = (b.multiplier.real, b.multiplier.imag)
        out["bif_rotation_number"][i] = b.rotation_number if not math.isnan(b.rotation_number) else np.nan
    return out


def write_cell(path: Path | str, iz: int, ip: int, branches, seconds: float, shapes) -> None:
    """Write one cell's branches, their orbits' shapes and bifurcations (whole chunks), then its done flag."""
    g = orbits_group(path, "r+")
    max_points = g["point_s"].shape[-1]
    for name, values in _cell_arrays(branches, shapes, max_points).items():
        for_writing(g[name])[iz, ip] = values
    for_writing(g["seconds"])[iz, ip] = seconds
    for_writing(g["done"])[iz, ip] = 1
