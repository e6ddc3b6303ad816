"""Detail trajectories for the orbit/spectrum and force figures, kept in the store.

Each detail point is integrated by :func:`rotorkernel.trajectory` from the state
the sweep reached at that (zeta0, p, s) (its ``final_state``, on the section
tau = 0 mod 2 pi), so the figures show the attractor of the bifurcation diagram.
The trajectories live in the store's ``detail`` group so ``rotorpipe report``
can redraw every figure without integrating.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import zarr

from rotorkernel import N_STATE, STATE_VARS, trajectory

from .errors import StoreError
from .study import Study

#: Name of the store's sub-group holding the detail trajectories.
DETAIL_GROUP = "detail"


@dataclass(frozen=True)
class DetailPoint:
    """One detail trajectory: which figure family and which grid point."""

    kind: str  # "orbit" (six-panel figures) or "forces"
    zeta0: float
    p: float
    s: float


def detail_points(study: Study) -> tuple[DetailPoint, ...]:
    """The detail figures' points, in figure order: orbit figures, then one force figure per p."""
    z, p, ss = study.figures.detail
    fz, fs = study.figures.forces
    return tuple([DetailPoint("orbit", z, p, s) for s in ss] + [DetailPoint("forces", fz, q, fs) for q in study.p])


def _index(study: Study, pt: DetailPoint) -> tuple[int, int, int]:
    return study.zeta0.index(pt.zeta0), study.p.index(pt.p), study.s.index(pt.s)


def compute_details(group: zarr.Group, study: Study) -> int:
    """Integrate every detail point from its stored final state and write the ``detail`` group.

    Returns the number of trajectories written. Points whose sweep diverged get NaN rows.
    """
    pts = detail_points(study)
    n = study.numerics.steps_per_rev
    revs = study.figures.detail_revs
    rows = revs * n + 1
    if DETAIL_GROUP in group:
        del group[DETAIL_GROUP]
    d = group.create_group(DETAIL_GROUP)
    d.attrs["rotorpipe"] = {"steps_per_rev": n, "revs": revs}
    for name, values in (("point", np.arange(len(pts), dtype=np.int32)),
                         ("step", np.arange(rows, dtype=np.int32)),
                         ("var", np.array(STATE_VARS, dtype=str))):
        a = d.create_array(name, shape=values.shape, dtype=str if values.dtype.kind == "U" else values.dtype,
                           dimension_names=[name])
        a[:] = values
    for name, values in (("kind", np.array([p.kind for p in pts], dtype=str)),
                         ("point_zeta0", np.array([p.zeta0 for p in pts])),
                         ("point_p", np.array([p.p for p in pts])),
                         ("point_s", np.array([p.s for p in pts]))):
        a = d.create_array(name, shape=values.shape, dtype=str if values.dtype.kind == "U" else values.dtype,
                           dimension_names=["point"])
        a[:] = values
    traj = d.create_array("trajectory", shape=(len(pts), rows, N_STATE), chunks=(1, rows, N_STATE),
                          dtype=np.float64, fill_value=np.nan, dimension_names=["point", "step", "var"],
                          attributes={"long_name": "state at every RK4 step from the sweep's final state"})
    final = group["final_state"]
    for k, pt in enumerate(pts):
        iz, ip, i_s = _index(study, pt)
        u0 = np.asarray(final[iz, ip, i_s])
        if np.all(np.isfinite(u0)):
            traj[k] = trajectory(u0, pt.s, pt.zeta0, pt.p, study.model, steps_per_rev=n, revs=revs)
    return len(pts)


def _stored_index(group: zarr.Group, study: Study, point: DetailPoint) -> int:
    """Row of ``point`` in the store's detail group; :class:`StoreError` if the run did not compute it."""
    if DETAIL_GROUP not in group:
        raise StoreError("the store has no detail trajectories; run `rotorpipe run` on the study first")
    d = group[DETAIL_GROUP]
    meta = d.attrs.get("rotorpipe", {})
    want = {"steps_per_rev": study.numerics.steps_per_rev, "revs": study.figures.detail_revs}
    kinds = list(np.asarray(d["kind"][:]))
    keys = list(zip(kinds, d["point_zeta0"][:], d["point_p"][:], d["point_s"][:], strict=True))
    key = (point.kind, point.zeta0, point.p, point.s)
    if meta != want or key not in keys:
        raise StoreError(
            f"the store's detail trajectories do not match the study's figures settings ({point.kind} "
            f"zeta0={point.zeta0:g} p={point.p:g} s={point.s:g}); run `rotorpipe run` with this study to "
            "compute them"
        )
    return keys.index(key)


def check_details(group: zarr.Group, study: Study) -> None:
    """Refuse (before anything is written) a study whose detail figures the store cannot draw."""
    for point in detail_points(study):
        _stored_index(group, study, point)


def stored_detail(group: zarr.Group, study: Study, point: DetailPoint) -> np.ndarray:
    """The stored trajectory of ``point``; :class:`StoreError` if the run did not compute it."""
    return np.asarray(group[DETAIL_GROUP]["trajectory"][_stored_index(group, study, point)])
