"""``rotorpipe cell``: rerun one cell, or some of its points, in-process, for debugging.

With a store, each point starts from the state the sweep used for it (its
stored ``start_state``, i.e. the previous grid point's final state), so the rerun
reproduces the stored section bit for bit, and says whether it did. Without a
store, the cell's sweep runs by continuation from the study's initial state up
to the last requested point.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from rotorkernel import CONTINUED, DIVERGED, NOT_RUN, RESTARTED, STATUS_NAMES, SweepResult, trajectory
from rotorkernel.bands import band_label, k_band
from rotorkernel.classify import classify_section, section_features
from rotorkernel.params import IEPS

from ..report import figures as fg
from ..report.census_cell import plot_attractors, point_attractors
from ..stages.chain import Continuation
from ..errors import StoreError, UserError
from ..store.layout import open_store, require_identity, store_path
from ..study.grid import grid_index, nearest_text
from ..study.study import Study
from ..stages.sweep import sweep_points

#: Feature columns (of rotorkernel.classify.section_features) that are positions.
POSITION_FEATURES = slice(0, 4)


@dataclass(frozen=True)
class PointReport:
    """What ``cell`` reports for one s-point.

    spread : largest peak-to-peak of x0, y0, x2, y2 over the section (clearance units).
    eps_min, eps_max : range of the eccentricity ratio over the section.
    steps_per_rev : RK4 steps per revolution the point used (refinement).
    error_estimate : its one-revolution error estimate, clearance units (None: the point
        or its error check diverged).
    refined : it needed more than the study's steps_per_rev.
    bitwise : the rerun equals the stored point bit for bit (None without a store,
        or when numerics were overridden).
    attractors : the attractors the store's census found at the point (None without one).
    """

    zeta0: float
    p: float
    s: float
    status: str
    label: str
    period: int
    creeping: bool
    lyapunov: float | None
    spread: float | None
    eps_min: float | None
    eps_max: float | None
    steps_per_rev: int
    error_estimate: float | None
    refined: bool
    bitwise: bool | None
    attractors: tuple[dict, ...] | None = None

    def as_json(self) -> dict:
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        if self.attractors is None:
            del out["attractors"]
        else:
            out["attractors"] = list(self.attractors)
        return out


def on_grid(name: str, value: float, grid: tuple[float, ...]) -> int:
    """Index of ``value`` in ``grid``; :class:`UserError` naming the nearest values otherwise."""
    i = grid_index(grid, value)
    if i is None:
        raise UserError(f"--{name} {value:g} is not on the study grid; nearest: {nearest_text(grid, value)}")
    return i


def requested_indices(study: Study, s: float | None, s_range: tuple[float, float] | None) -> list[int]:
    """Indices of the requested s-points (all of the cell when neither is given)."""
    if s is not None and s_range is not None:
        raise UserError("--s and --s-range were both given: choose one")
    if s is not None:
        return [on_grid("s", s, study.s)]
    if s_range is not None:
        a, b = s_range
        if b < a:
            raise UserError(f"--s-range {a:g} {b:g}: the first value must be <= the second")
        ia, ib = on_grid("s-range", a, study.s), on_grid("s-range", b, study.s)
        return list(range(ia, ib + 1))
    return list(range(len(study.s)))


def _sweep(study: Study, u0, s_values, zeta0: float, p: float, follows_divergence: bool) -> SweepResult:
    start = Continuation(tuple(float(x) for x in u0), follows_divergence)
    return sweep_points(study.model.params, study.numerics, start, s_values, zeta0, p, study.initial_state)


def _report(study: Study, zeta0: float, p: float, s: float, r: SweepResult, i: int,
            bitwise: bool | None) -> PointReport:
    section, status, lyap = r.section[i], int(r.status[i]), float(r.lyapunov[i])
    err = float(r.error_estimate[i])
    c = classify_section(section, lyap, study.classify.settings, diverged=status == DIVERGED)
    finite = status != DIVERGED and bool(np.all(np.isfinite(section)))
    feats = section_features(section) if finite else None
    band = k_band(feats, c, study.classify.bands) if finite else None
    return PointReport(
        zeta0, p, s, STATUS_NAMES[status], band_label(band) if band else c.label, int(c.period), bool(c.creeping),
        float(lyap) if np.isfinite(lyap) else None,
        float(np.max(np.ptp(feats[:, POSITION_FEATURES], axis=0))) if finite else None,
        float(np.min(section[:, IEPS])) if finite else None,
        float(np.max(section[:, IEPS])) if finite else None,
        int(r.steps_per_rev[i]), None if not np.isfinite(err) else err, bool(r.refined[i]),
        bitwise,
    )


@dataclass(frozen=True)
class CellRun:
    """The reports of the requested points and their final states (for plots)."""

    points: tuple[PointReport, ...]
    final_states: tuple[np.ndarray, ...]


def _from_store(study: Study, store: Path, iz: int, ip: int, idx: list[int],
                changes: dict[str, int]) -> CellRun:
    path = store if (store / "zarr.json").is_file() else store_path(store)
    g = open_store(path)
    # the store must hold this study's grid, overrides or not: its indices are the study's
    require_identity(g, study, where=path, remedy="pass the study file the store was made with")
    compare = not changes
    study = study.with_numerics(**changes) if changes else study
    status = np.asarray(g["status"][iz, ip])
    reports, finals = [], []
    for i in idx:
        if int(status[i]) == NOT_RUN:
            raise StoreError(f"s = {study.s[i]:g} is not run in the store {path} yet; "
                             "run `rotorpipe run` to compute it, or leave out --store")
        start = np.asarray(g["start_state"][iz, ip, i])
        flagged = int(status[i]) in (RESTARTED, CONTINUED)
        r = _sweep(study, start, [study.s[i]], study.zeta0[iz], study.p[ip], flagged)
        bitwise = None
        if compare:
            bitwise = bool(
                np.array_equal(r.section[0], np.asarray(g["section"][iz, ip, i]), equal_nan=True)
                and int(r.steps_per_rev[0]) == int(g["steps_per_rev"][iz, ip, i])
                and np.array_equal(r.error_estimate[:1], np.asarray(g["error_estimate"][iz, ip, i:i + 1]),
                                   equal_nan=True)
                and np.array_equal(r.final_state[0], np.asarray(g["final_state"][iz, ip, i]), equal_nan=True)
                and int(r.status[0]) == int(status[i])
                and np.array_equal(r.lyapunov[:1], np.asarray(g["lyapunov"][iz, ip, i:i + 1]), equal_nan=True)
            )
        found = point_attractors(g, iz, ip, i, study.classify.bands)
        reports.append(replace(_report(study, study.zeta0[iz], study.p[ip], study.s[i], r, 0, bitwise),
                               attractors=None if found is None else tuple(found)))
        finals.append(r.final_state[0])
    return CellRun(tuple(reports), tuple(finals))


def _from_initial_state(study: Study, iz: int, ip: int, idx: list[int]) -> CellRun:
    r = _sweep(study, study.initial_state, study.s[:max(idx) + 1], study.zeta0[iz], study.p[ip], False)
    reports = tuple(_report(study, study.zeta0[iz], study.p[ip], study.s[i], r, i, None) for i in idx)
    return CellRun(reports, tuple(r.final_state[i] for i in idx))


def run_cell(study: Study, zeta0: float, p: float, *, s: float | None = None,
             s_range: tuple[float, float] | None = None, store: Path | None = None,
             changes: dict[str, int] | None = None) -> CellRun:
    """Rerun the requested points of cell (zeta0, p); see the module docstring.

    ``changes`` overrides numerics (``transient_revs``, ``record_revs``,
    ``steps_per_rev``) for an experiment: the rerun is then not compared with the
    store. A ``steps_per_rev`` above the study's ``max_steps_per_rev`` raises that
    cap to it (refinement starts at the override).
    """
    changes = dict(changes or {})
    if changes.get("steps_per_rev", 0) > study.numerics.max_steps_per_rev:
        changes["max_steps_per_rev"] = changes["steps_per_rev"]
    iz = on_grid("zeta0", zeta0, study.zeta0)
    ip = on_grid("p", p, study.p)
    idx = requested_indices(study, s, s_range)
    if store is not None:
        return _from_store(study, Path(store), iz, ip, idx, changes)
    return _from_initial_state(study.with_numerics(**changes) if changes else study, iz, ip, idx)


def write_plots(study: Study, run: CellRun, plot_dir: Path, store: Path | None = None) -> list[Path]:
    """Six-panel detail figure and force figure of each point, from the state the rerun reached,
    and, where the store has a census, a figure of every attractor found at the point."""
    paths: list[Path] = []
    group = open_store(store if (Path(store) / "zarr.json").is_file() else store_path(store)) if store else None
    revs = study.figures.detail_revs
    for pt, u in zip(run.points, run.final_states):
        stem = f"cell_z{pt.zeta0:g}_p{pt.p:g}_s{pt.s:g}"
        title = f"{fg.param_title(zeta0=pt.zeta0, p=pt.p, s=pt.s)}: {pt.label}"
        if np.all(np.isfinite(u)):
            n = pt.steps_per_rev  # the step the point itself needed (refinement), so a refined point is drawn
            traj = trajectory(u, pt.s, pt.zeta0, pt.p, study.model.params, steps_per_rev=n, revs=revs).states
        else:
            n = study.numerics.steps_per_rev
            traj = np.full((revs * n + 1, len(u)), np.nan)
        paths += fg.save_figure(fg.detail_figure(traj, n, title), Path(plot_dir) / f"{stem}_detail")
        paths += fg.save_figure(fg.force_figure(traj, title), Path(plot_dir) / f"{stem}_forces")
        if group is not None and pt.attractors:
            idx = (study.zeta0.index(pt.zeta0), study.p.index(pt.p), study.s.index(pt.s))
            paths += plot_attractors(group, *idx, (pt.zeta0, pt.p, pt.s), list(pt.attractors),
                                     Path(plot_dir) / f"{stem}_attractors")
    return paths
