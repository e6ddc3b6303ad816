"""Detail trajectories for the orbit/spectrum and force figures, kept in the store.

Each detail point is integrated by :func:`rotorkernel.trajectory` from the state
the sweep reached at that (zeta0, p, s) (its ``final_state``, on the section
tau = 0 mod 2 pi), so the figures show the attractor of the bifurcation diagram.
The trajectories live in the store's ``detail`` group so ``rotorpipe report``
can redraw every figure without integrating. :class:`DetailStage` is the stage of
``rotorpipe run`` that computes them (one task, after the sweep).

A point the sweep refined is integrated at the steps per revolution it used
(a power-of-two multiple of the study's), and every stored row is still one
study step ``2 pi / steps_per_rev`` apart: the refined path is subsampled, so
the figures show the motion the sweep computed instead of a divergence of the
coarser step.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr

from rotorkernel import trajectory

from ..errors import StoreError
from ..store.detail import DETAIL_GROUP, detail_row, detail_rows, detail_trajectory, write_details
from ..store.layout import open_store
from ..study.study import Study
from .base import Pending, PlanRows, Task


@dataclass(frozen=True)
class DetailPoint:
    """One detail trajectory: which figure family and which grid point."""

    kind: str  # "orbit" (six-panel figures) or "forces"
    zeta0: float
    p: float
    s: float

    @property
    def key(self) -> tuple[str, float, float, float]:
        """(kind, zeta0, p, s): how the store's detail group names this point."""
        return (self.kind, self.zeta0, self.p, self.s)


def detail_points(study: Study) -> tuple[DetailPoint, ...]:
    """The detail figures' points, in figure order: orbit figures, then one force figure per p."""
    d, f = study.figures.detail, study.figures.forces
    return tuple([DetailPoint("orbit", d.zeta0, d.p, s) for s in d.s]
                 + [DetailPoint("forces", f.zeta0, q, f.s) for q in study.p])


def _index(study: Study, pt: DetailPoint) -> tuple[int, int, int]:
    return study.zeta0.index(pt.zeta0), study.p.index(pt.p), study.s.index(pt.s)


def detail_states(u0: np.ndarray, pt: DetailPoint, study: Study, point_steps_per_rev: int) -> np.ndarray:
    """States every study step over ``figures.detail_revs`` revolutions from ``u0``.

    Integrated at ``point_steps_per_rev`` (the steps the sweep used at this point,
    a multiple of the study's ``steps_per_rev``), returned at the study's step:
    an array (detail_revs * steps_per_rev + 1, 10), NaN rows after a divergence
    and everywhere when ``u0`` is not finite.
    """
    n = study.numerics.steps_per_rev
    revs = study.figures.detail_revs
    if not np.all(np.isfinite(u0)):
        return np.full((revs * n + 1, len(u0)), np.nan)
    fine = max(int(point_steps_per_rev), n)
    if fine % n:
        raise ValueError(f"steps_per_rev {fine} of the point is not a multiple of the study's {n}")
    states = trajectory(u0, pt.s, pt.zeta0, pt.p, study.model.params, steps_per_rev=fine, revs=revs).states
    return states[:: fine // n]


def compute_details(group: zarr.Group, study: Study) -> int:
    """Integrate every detail point from its stored final state and write the ``detail`` group.

    Returns the number of trajectories written. Points whose sweep diverged get NaN rows.
    """
    pts = detail_points(study)
    n = study.numerics.steps_per_rev
    revs = study.figures.detail_revs
    final = group["final_state"]
    used = group["steps_per_rev"]
    trajectories = []
    for pt in pts:
        iz, ip, i_s = _index(study, pt)
        u0 = np.asarray(final[iz, ip, i_s])
        finite = bool(np.all(np.isfinite(u0)))
        trajectories.append(detail_states(u0, pt, study, int(used[iz, ip, i_s])) if finite else None)
    write_details(group, [pt.key for pt in pts], n, revs, trajectories)
    return len(pts)


def _not_stored(point: DetailPoint) -> StoreError:
    return StoreError(
        f"the store's detail trajectories do not match the study's figures settings ({point.kind} "
        f"zeta0={point.zeta0:g} p={point.p:g} s={point.s:g}); run `rotorpipe run` with this study to "
        "compute them"
    )


def _no_details() -> StoreError:
    return StoreError("the store has no detail trajectories; run `rotorpipe run` on the study first")


def _stored_index(group: zarr.Group, study: Study, point: DetailPoint) -> int:
    """Row of ``point`` in the store's detail group; :class:`StoreError` if the run did not compute it."""
    if DETAIL_GROUP not in group:
        raise _no_details()
    row = detail_row(group, point.key, study.numerics.steps_per_rev, study.figures.detail_revs)
    if row is None:
        raise _not_stored(point)
    return row


def check_details(group: zarr.Group, study: Study) -> dict[tuple, int]:
    """Refuse (before anything is written) a study whose detail figures the store cannot draw; else
    the store's row of every detail point (by :attr:`DetailPoint.key`), its keys read once."""
    if DETAIL_GROUP not in group:
        raise _no_details()
    rows = detail_rows(group, study.numerics.steps_per_rev, study.figures.detail_revs)
    for point in detail_points(study):
        if point.key not in rows:
            raise _not_stored(point)
    return {point.key: rows[point.key] for point in detail_points(study)}


def stored_detail(group: zarr.Group, study: Study, point: DetailPoint) -> np.ndarray:
    """The stored trajectory of ``point``; :class:`StoreError` if the run did not compute it."""
    return detail_trajectory(group, _stored_index(group, study, point))


@dataclass(frozen=True)
class DetailResult:
    """What the detail task reports back: its name, kernel seconds and the trajectories written."""

    name: str
    kernel_seconds: float
    trajectories: int


def run_details(store: str, study: Study) -> DetailResult:
    """The detail task: integrate and (re)write every detail trajectory of ``study`` into ``store``."""
    t0 = time.perf_counter()
    n = compute_details(open_store(Path(store), mode="r+"), study)
    return DetailResult("detail", time.perf_counter() - t0, n)


def details_stored(group: zarr.Group, study: Study) -> bool:
    """Whether the store holds a trajectory of every detail point of ``study`` (at its settings)."""
    if DETAIL_GROUP not in group:
        return False
    n, revs = study.numerics.steps_per_rev, study.figures.detail_revs
    return all(detail_row(group, pt.key, n, revs) is not None for pt in detail_points(study))


def detail_seconds(study: Study, ns_per_step: float) -> float:
    """The detail trajectories' seconds at the study's step (a refined point takes more)."""
    return len(detail_points(study)) * study.figures.detail_revs * study.numerics.steps_per_rev * ns_per_step * 1e-9


class DetailStage:
    """The detail trajectories of the figures: one task, after the sweep, that writes the ``detail`` group.

    The group is derived data (repair removes it when damaged; it has no done flags): it is
    pending whenever it lacks a point of the study's figures settings.
    """

    name = "detail"
    needs = ("sweep",)
    uses: tuple[str, ...] = ()
    summary = "detail"
    display = "lines"
    segments = ()

    def applies(self, study) -> bool:
        return True

    def pending(self, study, store: Path) -> Pending:
        done = details_stored(open_store(store, mode="r"), study)
        return Pending((), 0 if done else 1, 1)

    def tasks(self, study, store: Path, pending: Pending) -> list[Task]:
        return [Task("detail", run_details, (str(store), study), "the detail trajectories")] if pending else []

    def seconds(self, study, pending: Pending, ns_per_step: float, workers: int) -> float:
        return detail_seconds(study, ns_per_step) if pending else 0.0

    def stats(self, results: list, wall_seconds: float, workers: int, requested: int) -> DetailResult | None:
        return results[0] if results else None

    def plan_rows(self, study, ns_per_step: float, workers: int) -> PlanRows:
        return PlanRows((), (), detail_seconds(study, ns_per_step))
