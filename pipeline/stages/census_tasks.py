"""The census tasks: plain functions a dask worker runs (they know nothing of dask).

``run_down_segment`` integrates one segment of a downward chain and writes it;
``run_ensemble_segment`` integrates the random starts of one segment's points, groups every
record of each point into attractors and writes them. Both are idempotent.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import zarr

from rotorkernel import DIVERGED, NOT_RUN, ModelParams, ensemble
from rotorkernel.attractors import group_attractors
from rotorkernel.identify import PointIdentified, PointModel, identify_attractors
from rotorkernel.classify import ClassifySettings, classify_section
from rotorkernel.starts import ensemble_starts

from ..study.census import Census
from ..plan.census import DownTask, EnsembleTask
from ..store.census import census_group, write_down_segment, write_ensemble_segment
from .chain import Continuation, SegmentResult, continuation_after
from ..study.schema import Numerics
from .sweep import sweep_points


@dataclass(frozen=True)
class CensusContext:
    """What every census task of a study needs besides its own points."""

    model: ModelParams
    numerics: Numerics
    classify: ClassifySettings
    restart_state: tuple[float, ...]
    census: Census


def census_context(study) -> CensusContext:
    """The census tasks' context of ``study`` (which has a census section)."""
    return CensusContext(study.model.params, study.numerics, study.classify.settings, study.initial_state,
                         study.census)


@dataclass(frozen=True)
class EnsembleResult:
    """What a finished ensemble task reports back (its arrays are in the store)."""

    name: str
    kernel_seconds: float
    steps: int
    n_points: int
    max_attractors: int


def _sweep(ctx: CensusContext, u0, s_values, zeta0: float, p: float, restarted: bool = False):
    """The study's own sweep call (as the upward chain makes it, step refinement included)."""
    start = Continuation(tuple(float(x) for x in u0), restarted)
    return sweep_points(ctx.model, ctx.numerics, start, s_values, zeta0, p, ctx.restart_state)


def run_down_segment(store: str, ctx: CensusContext, task: DownTask, start) -> SegmentResult:
    """Compute and store one downward segment; ``start`` is a Continuation or the previous result."""
    begin = start.end if isinstance(start, SegmentResult) else start
    t0 = time.perf_counter()
    result = _sweep(ctx, begin.state, task.s, task.cell.zeta0, task.cell.p, begin.follows_divergence)
    seconds = time.perf_counter() - t0
    write_down_segment(store, task, result)
    end = continuation_after(ctx.numerics, ctx.restart_state, result.status[-1], result.start_state[-1],
                             result.final_state[-1])
    return SegmentResult(task.name, end, seconds, result.steps, len(task.s), int(np.sum(result.status == DIVERGED)))


def stored_record(g, prefix: str, iz: int, ip: int, i: int) -> tuple[np.ndarray, np.ndarray, int, float]:
    """(section, final state, status, lyapunov) of point ``i`` of cell (iz, ip) in a sweep's arrays
    (``prefix`` "" for the upward sweep in the root group, "down_" in the census group)."""
    return (np.asarray(g[f"{prefix}section"][iz, ip, i]), np.asarray(g[f"{prefix}final_state"][iz, ip, i]),
            int(g[f"{prefix}status"][iz, ip, i]), float(g[f"{prefix}lyapunov"][iz, ip, i]))


def point_inputs(ctx: CensusContext, root, down, iz: int, ip: int, i: int):
    """(records, ensemble starts) of point ``i`` of cell (iz, ip): the upward record from the store's
    ``root`` group, the downward one from the census group ``down`` (None without a coast-down), and
    the seeded starts around the point's upward start state."""
    records = [("up", *stored_record(root, "", iz, ip, i))]
    if down is not None:
        records.append(("down", *stored_record(down, "down_", iz, ip, i)))
    start = np.asarray(root["start_state"][iz, ip, i])
    starts = ensemble_starts(ctx.census.ensemble_size, ctx.census.seed, (iz, ip, i), continuation=start,
                             box=ctx.census.box.start_box)
    return records, starts


def _members(ctx: CensusContext, starts: np.ndarray, s: float, zeta0: float, p: float):
    """The ensemble starts of one point, all at once in SIMD lanes (:func:`rotorkernel.ensemble`).

    Numerics as the upward chain's sweep (:func:`pipeline.stages.sweep.sweep_points`): the study's step
    refinement (``max_steps_per_rev``, ``tolerance``), per lane.
    """
    n = ctx.numerics
    return ensemble(np.asarray(starts, dtype=np.float64), s, zeta0, p, ctx.model, steps_per_rev=n.steps_per_rev,
                    transient_revs=n.transient_revs, record_revs=n.record_revs, lyapunov=n.lyapunov,
                    max_steps_per_rev=n.max_steps_per_rev or n.steps_per_rev, tolerance=n.tolerance)


def point_model(ctx: CensusContext, s: float, zeta0: float, p: float) -> PointModel:
    """Where the orbit solves and continuations of one point run: the study's first step count (and
    its refinement cap for the orbits' n/2n check), continuations up to ``extend_revs``."""
    n = ctx.numerics
    return PointModel(float(s), float(zeta0), float(p), ctx.model, n.steps_per_rev,
                      n.max_steps_per_rev or n.steps_per_rev, ctx.census.extend_revs)


#: Random starts integrated first at every point (one AVX-512 register of SIMD lanes, two with
#: AVX2; a fixed number, so a census does not depend on the machine); the others only where these,
#: the run-up and the coast-down do not all reach one group, or one of these diverged (sequential
#: sampling: more starts only where the first ones disagree). The shares and their intervals are
#: over the starts a point had.
FIRST_STARTS = 8


def _add_members(ctx: CensusContext, r, lists) -> None:
    """Append the members of ensemble result ``r`` to ``lists`` = (sources, sections, finals, labels)."""
    sources, sections, finals, labels = lists
    for m in range(r.section.shape[0]):
        sources.append("ensemble")
        sections.append(r.section[m])
        finals.append(r.final_state[m])
        labels.append(classify_section(r.section[m], r.lyapunov[m], ctx.classify, diverged=r.status[m] == DIVERGED))


def point_census(ctx: CensusContext, records, starts, s: float, zeta0: float, p: float, *, members=_members):
    """Integrate ``starts`` at one point and identify its attractors with ``records``
    [(source, section, final, status, lyap)] (:func:`rotorkernel.identify.identify_attractors`).

    The first :data:`FIRST_STARTS` starts run first; the others only where the direct grouping of
    those and the records finds more than one group. ``members`` integrates starts (in SIMD lanes
    by default; a benchmark passes a scalar one with the same signature). Returns
    (PointIdentified, member statuses (NOT_RUN for starts not needed), index of the first member record).
    """
    lists: tuple[list, list, list, list] = ([], [], [], [])
    for source, section, final, status, lyap in records:
        if status == NOT_RUN:
            continue
        lists[0].append(source)
        lists[1].append(section)
        lists[2].append(final)
        lists[3].append(classify_section(section, lyap, ctx.classify, diverged=status == DIVERGED))
    first = len(lists[0])
    member_status = np.full(len(starts), NOT_RUN, dtype=np.int8)
    head = min(FIRST_STARTS, len(starts))
    r = members(ctx, starts[:head], s, zeta0, p)
    member_status[:head] = r.status
    _add_members(ctx, r, lists)
    agree = not np.any(r.status == DIVERGED) and group_attractors(np.stack(lists[1]), lists[3], lists[0]).count == 1
    if head < len(starts) and not agree:
        r = members(ctx, starts[head:], s, zeta0, p)
        member_status[head:] = r.status
        _add_members(ctx, r, lists)
    sources, sections, finals, labels = lists
    found: PointIdentified = identify_attractors(np.stack(sections), np.stack(finals), labels, sources,
                                                 point_model(ctx, s, zeta0, p))
    return found, member_status, first


def run_ensemble_segment(store: str, ctx: CensusContext, task: EnsembleTask, *after) -> EnsembleResult:
    """Census of each point of one segment; ``after``: results of the tasks it waits for (not used)."""
    root = zarr.open_group(store, mode="r", zarr_format=3)
    down = census_group(store) if ctx.census.down else None
    iz, ip = task.cell.iz, task.cell.ip
    t0 = time.perf_counter()
    points = []
    for i, s in zip(range(task.segment.start, task.segment.stop), task.s):
        records, starts = point_inputs(ctx, root, down, iz, ip, i)
        points.append(point_census(ctx, records, starts, s, task.cell.zeta0, task.cell.p))
    seconds = time.perf_counter() - t0
    write_ensemble_segment(store, task, ctx.census, points, seconds)
    steps = len(task.s) * ctx.census.ensemble_size * ctx.numerics.steps_per_point
    return EnsembleResult(task.name, seconds, steps, len(task.s), max(f.count for f, _, _ in points))
