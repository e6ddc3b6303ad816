"""The orbits stage of ``rotorpipe run``: per cell its branches of periodic orbits and their bifurcations.

One task per cell (zeta0, p), after the sweep (and, in a study with a census, after the census):
:func:`rotorkernel.branches.cell_branches`, then the branches of the cell's seeds
(:func:`rotorkernel.seeds.seed_branches`): first the sweep's periodic points off those branches
(origin "seed"), then the stable periodic orbits the census identified off every branch found so
far (origin "census"), then the cell's chunks of the store's ``orbits`` group, then its done flag.
One task per cell rather than per cell and branch: a cell's period-2 branches are switched onto
at its period-1 branch's doublings, a doubling already reached by an earlier period-2 branch (a
closed loop joining two doublings) is skipped, and a seed is followed only if no branch found
before it passes through it, so the branches of a cell depend on one another in order. The task
reads the cell's stored sweep (section, final state, status, Lyapunov exponent, steps), its stored census
attractors and the study only, so its result does not depend on the worker count or the
segmentation (the sweep's and the census's stored arrays do not).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rotorkernel import DIVERGED, NOT_RUN, ModelParams
from rotorkernel.branches import START_STEP, START_TRIES, cell_branches, continuation_settings
from rotorkernel.orbit_shape import branch_shapes
from rotorkernel.classify import ClassifySettings, Label, classify_cell
from rotorkernel.kinds import KIND_ORBIT
from rotorkernel.shooting import SMOOTH_P
from rotorkernel.seeds import Seed, orbit_seed, seed_branches

from ..plan.sweep import Cell, cells
from ..store.census import census_group
from ..store.layout import open_store
from ..store.orbits import MAX_BRANCHES, ORBITS_SEGMENTS, orbits_group, write_cell
from ..study.grid import EDGE_RTOL, grid_index
from ..study.orbits import Orbits
from .base import Pending, PlanRows, Task

#: Wall seconds per cell and per unit of s of the continued range, for the estimate: the paper's
#: 20 cells over s 0.05 to 6 took 224.9 s of tasks in all on a quiet 2-core AMD EPYC with AVX2,
#: numba's cache empty (docs/orbits.md, "Measured"), i.e. 1.9 s per unit s; 2.2 for the code before
#: (258.5 s), and up to 3.1 in a loaded hour.
SECONDS_PER_CELL_PER_S = 1.9


@dataclass(frozen=True)
class OrbitsContext:
    """What every orbit task of a study needs besides its cell."""

    model: ModelParams
    orbits: Orbits
    s_range: tuple[float, float]
    classify: ClassifySettings
    s: tuple[float, ...]
    #: The step count the census solved its orbits at first (the study's numerics), the one their
    #: cycles are integrated at; None: the study has no census, so no census seeds.
    census_steps_per_rev: int | None = None


@dataclass(frozen=True)
class CensusSeeds:
    """What a cell's census orbits gave: how many there were (attractors of kind period-k, k in the
    section's periods, at grid points inside the s-range: one orbit reached at two points counts
    twice), the branches they started, how many lay on a branch found before them, how many Newton
    did not solve and how many were left for want of branch slots."""

    orbits: int = 0
    branches: int = 0
    on_branch: int = 0
    not_solved: int = 0
    left: int = 0

    def describe(self) -> str:
        """The run's words for it (``census: 3 stable orbits, 2 already on a branch, ...``)."""
        return (f"census: {self.orbits} stable orbits, {self.on_branch} already on a branch, {self.branches} branches "
                f"from the others" + (f", {self.not_solved} not solved" if self.not_solved else "")
                + (f", {self.left} left unfollowed (the store's branch slots are full)" if self.left else ""))


@dataclass(frozen=True)
class CellOrbits:
    """A cell's branches (low-s, doublings, sweep seeds', census seeds', in that order) and what the
    seeds gave: branches from the sweep's seeds, sweep seeds left for want of slots, the census's
    (None without a census), sweep seeds off every branch that Newton did not solve."""

    branches: list
    seed_branches: int
    seeds_left: int
    census: CensusSeeds | None = None
    seeds_not_solved: int = 0


@dataclass(frozen=True)
class OrbitsResult:
    """What a finished orbit task reports back (its arrays are in the store)."""

    name: str
    kernel_seconds: float
    n_branches: int
    n_bifurcations: int
    n_seed_branches: int
    n_seeds_left: int
    census: CensusSeeds | None = None
    n_seeds_not_solved: int = 0


@dataclass(frozen=True)
class OrbitsStats:
    """What the orbits stage did: cells computed, branches and bifurcations found, seconds; with a
    census, what its orbits gave (summed over the cells; None without a census)."""

    cells: int
    branches: int
    bifurcations: int
    wall_seconds: float
    kernel_seconds: float
    seed_branches: int
    seeds_left: int
    census: CensusSeeds | None = None
    seeds_not_solved: int = 0


def orbits_context(study) -> OrbitsContext:
    """The orbit tasks' context of ``study`` (which has an orbits section)."""
    census = study.numerics.steps_per_rev if study.census is not None else None
    return OrbitsContext(study.model.params, study.orbits, study.orbits.cell_range(study.s), study.classify.settings,
                         tuple(study.s), census)


def longest_first(cell: Cell) -> tuple:
    """Sort key of the orbit tasks: the cells expected to take longest first, so that the last task
    to start is a short one (the stage's wall time is at least its longest task; tasks start in the
    order submitted). Exponents below SMOOTH_P first (their lowest speeds are refined up to 76800
    steps), then higher p, then larger zeta0: the per-cell seconds of the paper run
    (docs/orbits.md, "Measured") fall in that order but for a few cells of similar cost. The cells'
    results do not depend on the order."""
    return (cell.p >= SMOOTH_P, -cell.p, -cell.zeta0)


def cell_name(cell: Cell) -> str:
    """The cell's name in task keys and messages (``z0-p1``)."""
    return f"z{cell.iz}-p{cell.ip}"


def compute_cell(ctx: OrbitsContext, zeta0: float, p: float, seeds: tuple[Seed, ...] = (),
                 census: tuple[Seed, ...] | None = None, sweep_states=None) -> CellOrbits:
    """The cell's branches (:func:`rotorkernel.branches.cell_branches` with the study's settings, its
    first orbit from ``sweep_states``, :func:`cell_sweep_states`), then
    those of its sweep ``seeds``, then those of its ``census`` seeds off every branch found before
    them (:func:`rotorkernel.seeds.seed_branches`, origins "seed" and "census", up to the store's
    MAX_BRANCHES). ``census`` None: the study has none (the result's ``census`` is None)."""
    o = ctx.orbits
    branches = cell_branches(zeta0, p, ctx.model, s_start=ctx.s_range[0], s_end=ctx.s_range[1], periods=o.periods,
                             steps_per_rev=o.steps_per_rev, max_steps_per_rev=o.max_steps_per_rev,
                             sweep_states=sweep_states)
    settings = continuation_settings(p, ctx.s_range[0], ctx.s_range[1])

    def seeded(these, followed, origin):
        return seed_branches(these, followed, zeta0, p, ctx.model, settings=settings, steps_per_rev=o.steps_per_rev,
                             max_steps_per_rev=o.max_steps_per_rev, max_branches=MAX_BRANCHES - len(followed),
                             origin=origin)

    sweep = seeded(seeds, branches, "seed")
    branches = branches + list(sweep.branches)
    if census is None:
        return CellOrbits(branches, len(sweep.branches), sweep.left, seeds_not_solved=sweep.not_solved)
    got = seeded(census, branches, "census")
    return CellOrbits(branches + list(got.branches), len(sweep.branches), sweep.left,
                      CensusSeeds(len(census), len(got.branches), got.on_branch, got.not_solved, got.left),
                      sweep.not_solved)


def first_orbit_indices(ctx: OrbitsContext) -> list[int] | None:
    """Grid indices where a cell's first orbit is looked for in the study's sweep: the grid speeds of
    the integrated search's span, s_start to s_start + (START_TRIES - 1) START_STEP, inside the
    s-range (the paper's grid: the same 10 speeds). None where the s-range does not start at a grid
    speed (the sweep has no point there): the first orbit is then integrated from the static state
    at the range's start and above it (:func:`rotorkernel.branches.first_orbit`)."""
    lo, hi = ctx.s_range
    first = grid_index(ctx.s, lo)
    if first is None:
        return None
    last = min(hi, lo + (START_TRIES - 1) * START_STEP) * (1.0 + EDGE_RTOL)
    return [i for i in range(first, len(ctx.s)) if i == first or ctx.s[i] <= last]


def first_orbit_states(ctx: OrbitsContext, idx: list[int], final_state: np.ndarray, status: np.ndarray) -> tuple:
    """``(s, final state)`` at the grid indices ``idx`` (:func:`first_orbit_indices`) from a cell's sweep
    (``final_state`` (n, 10) and ``status`` (n,) over the grid's first n > max(idx) points), the
    state None where the point diverged or is not finite (:func:`rotorkernel.branches.first_orbit`)."""
    return tuple((float(ctx.s[i]), None if status[i] == DIVERGED or not np.all(np.isfinite(final_state[i]))
                  else np.array(final_state[i], dtype=np.float64)) for i in idx)


def cell_sweep_states(store: str, ctx: OrbitsContext, cell: Cell) -> tuple | None:
    """:func:`first_orbit_states` of the cell's stored sweep: where its first orbit is looked for (None:
    integrated, :func:`first_orbit_indices`). The stored sweep is the study's own (its initial state,
    its continuation in s, its refinement), so the first orbit is the attractor the study reached,
    and nothing is integrated again."""
    idx = first_orbit_indices(ctx)
    if idx is None:
        return None
    g, n = open_store(store), idx[-1] + 1
    status = np.asarray(g["status"][cell.iz, cell.ip, :n])
    if np.any(status[idx] == NOT_RUN):
        raise RuntimeError(f"orbits {cell_name(cell)}: the sweep of zeta0 = {cell.zeta0:g}, p = {cell.p:g} is not "
                           f"in the store up to s = {ctx.s[idx[-1]]:g} (the sweep stage runs before the orbits stage)")
    return first_orbit_states(ctx, idx, np.asarray(g["final_state"][cell.iz, cell.ip, :n]), status)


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


def census_seeds(store: str, ctx: OrbitsContext, cell: Cell) -> tuple[Seed, ...] | None:
    """The cell's stable periodic orbits the census identified (kind period-k, k in the section's
    periods) at grid points inside the s-range, in s order and, at one point, in the census's slot
    order; None if the study has no census.

    Each is the cycle through the stored orbit point (``attractor_orbit``: model layout, on the
    section) integrated at the census's first step count (:func:`rotorkernel.seeds.orbit_seed`), so
    a period-2 orbit is compared with a branch in both of its phases. Only the stored census is
    read; a cell whose census is not complete is refused (the census stage runs first).
    """
    if ctx.census_steps_per_rev is None:
        return None
    g = census_group(store)
    if not np.all(np.asarray(g["ensemble_done"][cell.iz, cell.ip])):
        raise RuntimeError(f"orbits {cell_name(cell)}: the census of zeta0 = {cell.zeta0:g}, p = {cell.p:g} is not "
                           "complete in the store (the census stage runs before the orbits stage)")
    kind = np.asarray(g["attractor_kind"][cell.iz, cell.ip])
    period = np.asarray(g["attractor_orbit_period"][cell.iz, cell.ip])
    orbit = np.asarray(g["attractor_orbit"][cell.iz, cell.ip])
    lo, hi = ctx.s_range
    out = []
    for i, s in enumerate(ctx.s):
        if not lo <= s <= hi:
            continue
        for a in np.flatnonzero((kind[i] == KIND_ORBIT) & np.isin(period[i], ctx.orbits.periods)):
            seed = orbit_seed(orbit[i, a], float(s), int(period[i, a]), cell.zeta0, cell.p, ctx.model,
                              steps_per_rev=ctx.census_steps_per_rev)
            if seed is None:
                raise RuntimeError(f"orbits {cell_name(cell)}: the census's period-{int(period[i, a])} orbit at "
                                   f"s = {s:g} (slot {a}) cannot be integrated")
            out.append(seed)
    return tuple(out)


def run_orbit_cell(store: str, ctx: OrbitsContext, cell: Cell) -> OrbitsResult:
    """Compute and store one cell's orbits, seeded by the stored sweep and census (idempotent: the
    same chunks each time)."""
    t0 = time.perf_counter()
    got = compute_cell(ctx, cell.zeta0, cell.p, cell_seeds(store, ctx, cell), census_seeds(store, ctx, cell),
                       cell_sweep_states(store, ctx, cell))
    shapes = branch_shapes(got.branches, ctx.model)
    seconds = time.perf_counter() - t0
    write_cell(store, cell.iz, cell.ip, got.branches, seconds, shapes)
    return OrbitsResult(cell_name(cell), seconds, len(got.branches),
                        sum(len(b.branch.bifurcations) for b in got.branches), got.seed_branches, got.seeds_left,
                        got.census, got.seeds_not_solved)


class OrbitsStage:
    """Periodic orbits continued in s and their bifurcations: one task per cell (module docstring)."""

    name = "orbits"
    needs: tuple[str, ...] = ("sweep",)
    #: A study with a census seeds from its identified orbits (census_seeds), so the census runs first.
    uses: tuple[str, ...] = ("census",)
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
        """One task per pending cell, the costliest first (:func:`longest_first`)."""
        ctx = orbits_context(study)
        return [Task(f"orbits-{cell_name(c)}", run_orbit_cell, (str(store), ctx, c),
                     f"orbits {cell_name(c)} (zeta0 = {c.zeta0:g}, p = {c.p:g}, s = {ctx.s_range[0]:g} to "
                     f"{ctx.s_range[1]:g})") for c in sorted(pending.work, key=longest_first)]

    def seconds(self, study, pending: Pending, ns_per_step: float, workers: int) -> float:
        """Pending cells at :data:`SECONDS_PER_CELL_PER_S`, one per worker at a time."""
        a, b = study.orbits.cell_range(study.s)
        per_cell = SECONDS_PER_CELL_PER_S * (b - a)
        return per_cell * -(-pending.n_pending // max(workers, 1))

    def stats(self, results: list, wall_seconds: float, workers: int, requested: int) -> OrbitsStats:
        censused = [r.census for r in results if r.census is not None]
        census = CensusSeeds(*(sum(getattr(c, f) for c in censused) for f in CensusSeeds.__dataclass_fields__)) \
            if censused else None
        return OrbitsStats(len(results), sum(r.n_branches for r in results), sum(r.n_bifurcations for r in results),
                           wall_seconds, sum(r.kernel_seconds for r in results), sum(r.n_seed_branches for r in results),
                           sum(r.n_seeds_left for r in results), census, sum(r.n_seeds_not_solved for r in results))

    def plan_rows(self, study, ns_per_step: float, workers: int) -> PlanRows:
        """Its tasks (one per cell) and its wall time at :data:`SECONDS_PER_CELL_PER_S`."""
        all_cells = cells(study)
        seconds = self.seconds(study, Pending(all_cells, len(all_cells), len(all_cells)), ns_per_step, workers)
        a, b = study.orbits.cell_range(study.s)
        work = (("orbit tasks", f"{len(all_cells)} (one per cell; periods {list(study.orbits.periods)}, s {a:g} to {b:g})"),)
        timing = (("orbits wall time", f"about {seconds:.0f} s on {workers} workers (measured seconds per cell)"),)
        return PlanRows(work, timing, seconds)
