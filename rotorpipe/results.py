"""A run's results as one labelled :class:`xarray.Dataset`, and selections from it.

:func:`open_results` reads ``<output>/store.zarr`` (the sweep, the classification
and the detail trajectories) and adds what the raw store keeps as codes or leaves
to the report: labels as text, the Table 1 layers, and the detail trajectories
indexed by the grid point they belong to.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np
import xarray as xr

from rotorkernel import STATE_VARS, journal_position
from rotorkernel.bands import Band, band_label
from rotorkernel.classify import label_text

from pipeline.errors import UserError
from pipeline.store.layout import open_store, store_path
from pipeline.study.grid import grid_index, nearest_text
from pipeline.report.table import periodic_intervals, table1

#: Name of the store's sub-group with the detail trajectories (see ``pipeline.stages.detail``).
DETAIL_GROUP = "detail"
#: Levels of the ``point`` index of the detail trajectories.
POINT_LEVELS = ("kind", "point_zeta0", "point_p", "point_s")
#: Variables a section selection can give: the state, and the journal centre x1, y1.
SECTION_VARS = tuple(STATE_VARS) + ("x1", "y1")
#: Label name of a periodic point (one of the store's ``label`` flag_meanings).
PERIODIC_NAME = "periodic"


def _store(path: str | os.PathLike) -> Path:
    path = Path(path)
    return path if path.suffix == ".zarr" else store_path(path)


def _decoded(codes: xr.DataArray, what: str) -> xr.DataArray:
    """Codes -> names, from the array's own ``flag_values`` / ``flag_meanings``."""
    table = dict(zip(codes.attrs["flag_values"], codes.attrs["flag_meanings"].split(), strict=True))
    raw = np.asarray(codes.values)
    unique, inverse = np.unique(raw, return_inverse=True)
    unknown = [int(c) for c in unique if int(c) not in table]
    if unknown:
        raise UserError(f"the store's {what} has codes {unknown} outside its flag_values {list(table)}")
    names = np.array([table[int(c)] for c in unique], dtype=str)[inverse].reshape(raw.shape)
    return xr.DataArray(names, dims=codes.dims, coords=codes.coords,
                        attrs={"long_name": f"{codes.attrs.get('long_name', what)}, as text"})


def _motion(label: xr.DataArray, period: xr.DataArray, creeping: xr.DataArray, band_k: xr.DataArray) -> xr.DataArray:
    """The report's label text of every point: ``period-2``, ``2-band quasi-periodic``, ... (``(creeping)``)."""
    code, per, creep, band = (np.asarray(a.values) for a in (label, period, creeping, band_k))
    text = np.empty(code.shape, dtype=object)
    for idx in np.ndindex(code.shape):
        name = band_label(Band(int(band[idx]), math.nan)) if band[idx] > 0 else label_text(int(code[idx]), int(per[idx]))
        text[idx] = name + (" (creeping)" if creep[idx] else "")
    return xr.DataArray(text.astype(str), dims=label.dims, coords=label.coords,
                        attrs={"long_name": "motion as the report writes it"})


def _table1_layers(ds: xr.Dataset, window: tuple[float, float]) -> dict[str, xr.DataArray]:
    s, zeta0, p = ds.s.values, ds.zeta0.values, ds.p.values
    periodic = np.asarray(ds.label.values == PERIODIC_NAME)
    tab = table1(s, zeta0, p, periodic, window)
    cells = np.array([[tab.cell(i, j) for j in range(len(p))] for i in range(len(zeta0))], dtype=str)
    member = np.zeros(periodic.shape, dtype=bool)
    for i, j in np.ndindex(len(zeta0), len(p)):
        for a, b in periodic_intervals(s, periodic[i, j], window):
            member[i, j] |= (s >= a) & (s <= b)
    attrs = {"s_window": list(window)}
    return {
        "periodic": xr.DataArray(periodic, dims=("zeta0", "p", "s"),
                                 attrs={"long_name": "label is periodic (period <= k_max)"}),
        "table1_periodic": xr.DataArray(member, dims=("zeta0", "p", "s"), attrs={
            "long_name": "periodic point inside the s-window: the points of Table 1's intervals", **attrs}),
        "table1": xr.DataArray(cells, dims=("zeta0", "p"), attrs={
            "long_name": "Table 1 cell: periodic ranges of s, as in table1.md", **attrs}),
    }


def _detail(store: Path) -> xr.DataArray:
    d = xr.open_zarr(store, group=DETAIL_GROUP, consolidated=False)
    meta = d.attrs["rotorpipe"]
    # plain str and float64 index levels (zarr gives numpy's variable-width StringDType for text)
    d = d.assign_coords({name: ("point", np.array(d[name].values.tolist(), dtype=str if name == "kind" else float))
                         for name in POINT_LEVELS})
    d = d.drop_vars("point").set_index(point=list(POINT_LEVELS))
    spr = int(meta["steps_per_rev"])
    tau = d.step.values * (2.0 * math.pi / spr)
    traj = d["trajectory"].assign_coords(tau=("step", tau, {"long_name": "rotor angle tau since the start",
                                                            "units": "rad"}))
    traj.attrs.update(steps_per_rev=spr, revs=int(meta["revs"]))
    return traj


def open_results(path: str | os.PathLike) -> xr.Dataset:
    """Open a run's results (its output directory, or the ``store.zarr`` in it) as one Dataset.

    Beside the store's own arrays (``section``, ``status``, ``lyapunov``, ``final_state``, ...,
    lazily loaded), the Dataset has:

    - ``label`` (zeta0, p, s): the motion class as text (``periodic``, ``quasi_periodic``,
      ``chaotic``, ``nonperiodic``, ``undetermined``, ``diverged``, ``not_computed``), with the
      stored codes kept in ``label_code``; ``motion``: the report's text (``period-2``, ...);
    - ``status`` (zeta0, p, s) as text (``ok``, ``diverged``, ``restarted``, ``not_run``), codes in
      ``status_code``;
    - the Table 1 layers: ``periodic`` (zeta0, p, s), ``table1_periodic`` (zeta0, p, s; the points
      inside the report's s-window that make up Table 1's intervals) and ``table1`` (zeta0, p; the
      cell texts of ``table1.md``), all with the attribute ``s_window``;
    - ``trajectory`` (point, step, var): the detail trajectories, where ``point`` is indexed by
      ``kind`` ("orbit" or "forces"), ``point_zeta0``, ``point_p`` and ``point_s``, so
      ``ds.trajectory.sel(point_p=3.0, point_s=4.4)`` works, and ``step`` has the rotor angle
      ``tau`` (rad) beside it. Before saving the Dataset to a file, ``reset_index("point")``.

    Raises :class:`UserError` if ``path`` holds no rotorpipe store or the store has not been
    classified yet (an interrupted run: run it again, or ``rotorpipe report``).
    """
    store = _store(path)
    group = open_store(store, mode="r")
    if "label" not in group or DETAIL_GROUP not in group:
        raise UserError(f"{store} has no classification or detail trajectories yet: finish the run "
                        f"(run the same study again) or run `rotorpipe report {store.parent}`")
    window = tuple(float(x) for x in group.attrs["rotorpipe"]["study"]["report"]["s_window"])
    ds = xr.open_zarr(store, consolidated=False)
    ds = ds.rename({"label": "label_code", "status": "status_code"})
    ds["label"] = _decoded(ds.label_code, "label")
    ds["status"] = _decoded(ds.status_code, "status")
    ds["motion"] = _motion(ds.label_code, ds.period, ds.creeping, ds.band_k)
    ds = ds.assign(_table1_layers(ds, window))
    return ds.assign(trajectory=_detail(store))


def grid_value(ds: xr.Dataset, axis: str, value: float) -> float:
    """The value of the grid axis ``axis`` (zeta0, p or s) equal to ``value`` up to round-off.

    Raises :class:`UserError` naming the nearest grid values when there is none.
    """
    grid = tuple(float(v) for v in ds[axis].values)
    i = grid_index(grid, float(value))
    if i is None:
        raise UserError(f"{axis} = {value!r}: not on the grid's {axis} values; nearest: {nearest_text(grid, value)}")
    return grid[i]


def detail_trajectory(ds: xr.Dataset, zeta0: float, p: float, s: float) -> xr.DataArray:
    """The stored detail trajectory at (zeta0, p, s): DataArray (step, var), state at every RK4 step.

    It starts on the section from the sweep's final state at that point. Both figure
    families ("orbit" and "forces") are integrated the same way, so either serves.
    Raises :class:`UserError` listing the stored points when the run computed none there.
    """
    key = (grid_value(ds, "zeta0", zeta0), grid_value(ds, "p", p), grid_value(ds, "s", s))
    traj = ds["trajectory"]
    points = list(zip(*(traj[level].values for level in POINT_LEVELS[1:]), strict=True))
    if key not in points:
        stored = ", ".join(sorted({f"({z:g}, {q:g}, {x:g})" for z, q, x in points}))
        raise UserError(f"(zeta0, p, s) = ({zeta0:g}, {p:g}, {s:g}): no detail trajectory stored; stored points: "
                        f"{stored} (add the point to the study's figures and run it again)")
    return traj.isel(point=points.index(key))


class SectionPoints(NamedTuple):
    """Finite section samples of one cell, flattened for a scatter plot."""

    s: np.ndarray  #: speed ratio of each sample
    value: np.ndarray  #: the variable's value at tau = 2 pi n


def section_points(ds: xr.Dataset, zeta0: float, p: float, var: str) -> SectionPoints:
    """Every finite section sample of ``var`` in cell (zeta0, p), as ``(s, value)`` arrays.

    ``var`` is a state name or ``x1``/``y1`` (journal centre). Plot them with matplotlib,
    ``ax.plot(pts.s, pts.value, ",k")``: xarray's ``.plot.scatter(x="s")`` hands keywords such as
    ``s=`` to matplotlib, where ``s`` is the marker size, not the coordinate.
    """
    if var not in SECTION_VARS:
        raise UserError(f"var = {var!r}: must be one of {', '.join(SECTION_VARS)}")
    cell = ds["section"].sel(zeta0=grid_value(ds, "zeta0", zeta0), p=grid_value(ds, "p", p))
    states = np.asarray(cell.transpose("s", "revolution", "var").values)
    if var in STATE_VARS:
        values = states[..., list(STATE_VARS).index(var)]
    else:
        values = journal_position(states)[..., ("x1", "y1").index(var)]
    s = np.broadcast_to(cell.s.values[:, None], values.shape)
    ok = np.isfinite(values)
    return SectionPoints(s[ok].copy(), values[ok])
