"""The orbits stage of ``rotorpipe run``: per cell its branches of periodic orbits and their bifurcations.

One task per cell (zeta0, p), after the sweep: :func:`rotorkernel.branches.cell_branches`, then
the branches of the cell's seeds (the sweep's periodic points off those branches,
:func:`rotorkernel.seeds.seed_branches`), then the cell's chunks of the store's ``orbits`` group,
then its done flag. One task per cell rather than per cell and branch: a cell's period-2 branches
are switched onto at its period-1 branch's doublings, a doubling already reached by an earlier
period-2 branch (a closed loop joining two doublings) is skipped, and a seed is followed only if
no branch found before it passes through it, so the branches of a cell depend on one another in
order. The task reads the cell's stored sweep (section, status, Lyapunov exponent, steps) and
the study only, so its result does not depend on the worker count or the segmentation (the
sweep's stored arrays do not).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rotorkernel import ModelParams
from rotorkernel.branch_data import ContinuationSettings
from rotorkernel.branches import cell_branches
from rotorkernel.orbit_shape import branch_shapes
from rotorkernel.classify import ClassifySettings, Label, classify_cell
from rotorkernel.seeds import Seed, seed_branches

from ..plan.sweep import Cell, cells
from ..store.layout import open_store
from ..store.orbits import MAX_BRANCHES, ORBITS_SEGMENTS, orbits_group, write_cell
from ..study.orbits import Orbits
from .base import Pending, PlanRows, Task

#: Wall seconds per cell and per unit of s of the continued range, for the estimate: the paper's
#: 20 cells over s 0.05 to 6 took 9 to 163 s per cell, 989 s of tasks in all, on this 2-core
#: machine at load 6 to 9 (docs/orbits.md, "Measured"), i.e. about 8.3 s per unit s.
SECONDS_PER_CELL_PER_S = 8.3


@dataclass(frozen=True)
class OrbitsContext:
    """What every orbit task of a study needs besides its cell."""

    model: ModelParams
    orbits: Orbits
    s_range: tuple[float, float]
    classify: ClassifySettings
    s: tuple[float, ...]


@dataclass(frozen=True)
class OrbitsResult:
    """What a finished orbit task reports back (its arrays are in the store)."""

    name: str
    kernel_seconds: float
    n_branches: int
    n_bifurcations: int
    n_seed_branches: int
    n_seeds_left: int


@dataclass(frozen=True)
class OrbitsStats:
    """What the orbits stage did: cells computed, branches and bifurcations found, seconds."""

    cells: int
    branches: int
    bifurcations: int
    wall_seconds: float
    kernel_seconds: float
    seed_branches: int
    seeds_left: int


def orbits_context(study) -> OrbitsContext:
    """The orbit tasks' context of ``study`` (which has an orbits section)."""
    return OrbitsContext(study.model.params, study.orbits, study.orbits.cell_range(study.s), study.classify.settings,
                         tuple(study.s))


def cell_name(cell: Cell) -> str:
    """The cell's name in task keys and messages (``z0-p1``)."""
    return f"z{cell.iz}-p{cell.ip}"


def compute_cell(ctx: OrbitsContext, zeta0: float, p: float,
                 seeds: tuple[Seed, ...] = ()) -> tuple[list, int, int]:
    """The cell's branches (:func:`rotorkernel.branches.cell_branches` with the study's settings), then
    those of its ``seeds`` (:func:`rotorkernel.seeds.seed_branches`, up to the store's MAX_BRANCHES);
    how many came from seeds; how many seeds off every branch were left for want of slots."""
    o = ctx.orbits
    branches = cell_branches(zeta0, p, ctx.model, s_start=ctx.s_range[0], s_end=ctx.s_range[1], periods=o.periods,
                             steps_per_rev=o.steps_per_rev, max_steps_per_rev=o.max_steps_per_rev)
    if not seeds:
        return branches, 0, 0
    seeded = seed_branches(seeds, branches, zeta0, p, ctx.model,
                           settings=ContinuationSettings(s_min=ctx.s_range[0], s_max=ctx.s_range[1]),
                           steps_per_rev=o.steps_per_rev, max_steps_per_rev=o.max_steps_per_rev,
                           max_branches=MAX_BRANCHES - len(branches))
    return branches + list(seeded.branches), len(seeded.branches), seeded.left


def cell_seeds(store: str, ctx: OrbitsContext, cell: Cell) -> tuple[Seed, ...]:
    """The cell's sweep points labelled period-k (k in the section's periods) inside the s-range, in s order.

    Labels from :func:`rotorkernel.classify.classify_cell` on the stored section, status and
    Lyapunov exponent under the study's classify settings (what the report's labels are); each seed
    carries the last k section points of its record and the steps per revolution they were
    computed at. Only the stored sweep is read, so the seeds do
    not depend on the segmentation or the worker count.
    """
    g = open_store(store)
    section = np.asarray(g["section"][cell.iz, cell.ip])
    labels = classify_cell(section, np.asarray(g["lyapunov"][cell.iz, cell.ip]),
                           np.asarray(g["status"][cell.iz, cell.ip]), ctx.classify)
    lo, hi = ctx.s_range
    steps = np.asarray(g["steps_per_rev"][cell.iz, cell.ip])
    return tuple(Seed(float(s), int(k), section[i, -int(k):].copy(), int(steps[i])) for i, (s, code, k) in
                 enumerate(zip(ctx.s, labels.code, labels.period))
                 if code == Label.PERIODIC and int(k) in ctx.orbits.periods and lo <= s <= hi)


def run_orbit_cell(store: str, ctx: OrbitsContext, cell: Cell) -> OrbitsResult:
    """Compute and store one cell's orbits, seeded by the stored sweep (idempotent: the same chunks each time)."""
    t0 = time.perf_counter()
    branches, n_seeded, n_left = compute_cell(ctx, cell.zeta0, cell.p, cell_seeds(store, ctx, cell))
    shapes = branch_shapes(branches, ctx.model)
    seconds = time.perf_counter() - t0
    write_cell(store, cell.iz, cell.ip, branches, seconds, shapes)
    return OrbitsResult(cell_name(cell), seconds, len(branches), sum(len(b.branch.bifurcations) for b in branches),
                        n_seeded, n_left)


class OrbitsStage:
    """Periodic orbits continued in s and their bifurcations: one task per cell (module docstring)."""

    name = "orbits"
    needs: tuple[str, ...] = ("sweep",)
    summary = "orbits"
    display = "lines"
    segments = ORBITS_SEGMENTS

    def applies(self, study) -> bool:
        return study.orbits is not None

    def pending(self, study, store: Path) -> Pending:
        done = np.asarray(orbits_group(store)["done"][...]).astype(bool)
        all_cells = cells(study)
        todo = [c for c in all_cells if not done[c.iz, c.ip]]
        return Pending(todo, len(todo), len(all_cells))

    def tasks(self, study, store: Path, pending: Pending) -> list[Task]:
        ctx = orbits_context(study)
        return [Task(f"orbits-{cell_name(c)}", run_orbit_cell, (str(store), ctx, c),
                     f"orbits {cell_name(c)} (zeta0 = {c.zeta0:g}, p = {c.p:g}, s = {ctx.s_range[0]:g} to "
                     f"{ctx.s_range[1]:g})") for c in pending.work]

    def seconds(self, study, pending: Pending, ns_per_step: float, workers: int) -> float:
        """Pending cells at :data:`SECONDS_PER_CELL_PER_S`, one per worker at a time."""
        a, b = study.orbits.cell_range(study.s)
        per_cell = SECONDS_PER_CELL_PER_S * (b - a)
        return per_cell * -(-pending.n_pending // max(workers, 1))

    def stats(self, results: list, wall_seconds: float, workers: int, requested: int) -> OrbitsStats:
        return OrbitsStats(len(results), sum(r.n_branches for r in results), sum(r.n_bifurcations for r in results),
                           wall_seconds, sum(r.kernel_seconds for r in results), sum(r.n_seed_branches for r in results),
                           sum(r.n_seeds_left for r in results))

    def plan_rows(self, study, ns_per_step: float, workers: int) -> PlanRows:
        """Its tasks (one per cell) and its wall time at :data:`SECONDS_PER_CELL_PER_S`."""
        all_cells = cells(study)
        seconds = self.seconds(study, Pending(all_cells, len(all_cells), len(all_cells)), ns_per_step, workers)
        a, b = study.orbits.cell_range(study.s)
        work = (("orbit tasks", f"{len(all_cells)} (one per cell; periods {list(study.orbits.periods)}, s {a:g} to {b:g})"),)
        timing = (("orbits wall time", f"about {seconds:.0f} s on {workers} workers (measured seconds per cell)"),)
        return PlanRows(work, timing, seconds)
