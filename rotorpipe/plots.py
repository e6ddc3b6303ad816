"""The report's figures, drawn from an :func:`~rotorpipe.open_results` Dataset.

Each function selects the data of one cell or point and calls the same builder the
report uses, with the same title, so a figure saved with :func:`save_figure` has the
bytes of the report's file. They return a :class:`matplotlib.figure.Figure` on the Agg
canvas, not registered with pyplot: a notebook shows it as a cell's last expression,
``fig.savefig(...)`` writes it anywhere.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from pipeline.report import figures as fg

from .results import detail_trajectory, grid_value


def _cell(ds: xr.Dataset, zeta0: float, p: float) -> tuple[float, float, np.ndarray, np.ndarray]:
    z, q = grid_value(ds, "zeta0", zeta0), grid_value(ds, "p", p)
    cell = ds.sel(zeta0=z, p=q)
    section = np.asarray(cell["section"].transpose("s", "revolution", "var").values)
    return z, q, section, np.asarray(cell["status_code"].values)


def _point_title(ds: xr.Dataset, zeta0: float, p: float, s: float) -> str:
    motion = str(ds["motion"].sel(zeta0=zeta0, p=p, s=s).values)
    return f"{fg.param_title(zeta0=zeta0, p=p, s=s)}: {motion}"


def bifurcation_figure(ds: xr.Dataset, zeta0: float, p: float,
                       vars: Sequence[str] = ("x0", "y0", "x2", "y2")) -> Figure:
    """Bifurcation diagrams of cell (zeta0, p), one panel per variable of ``vars`` (Fig. 3).

    Every section sample against s; diverged points are red crosses, restarted points
    dotted lines. ``vars`` are state names or ``x1``/``y1`` (journal centre).
    """
    z, q, section, status = _cell(ds, zeta0, p)
    return fg.bifurcation_figure(ds.s.values, section, status, tuple(vars),
                                 f"Bifurcation diagrams, {fg.param_title(zeta0=z, p=q)}")


def bifurcation_grid_figure(ds: xr.Dataset, zeta0: float, var: str = "y2") -> Figure:
    """Bifurcation diagrams of ``var`` against s for every p of the grid at ``zeta0`` (Figs. 9-13)."""
    z = grid_value(ds, "zeta0", zeta0)
    cells = [_cell(ds, z, float(q)) for q in ds.p.values]
    return fg.bifurcation_grid_figure(ds.s.values, [c[2] for c in cells], [c[3] for c in cells],
                                      [c[1] for c in cells], var,
                                      f"Bifurcation diagrams of {var}, {fg.param_title(zeta0=z)}")


def detail_figure(ds: xr.Dataset, zeta0: float, p: float, s: float, f_max: float = 5.0) -> Figure:
    """Six panels of the attractor at (zeta0, p, s) (Figs. 4-8).

    Rotor orbit, two phase portraits, Poincaré map and the amplitude spectra of x2 and y2
    up to ``f_max`` (in units of the rotation frequency), from the stored detail trajectory.
    """
    traj = detail_trajectory(ds, zeta0, p, s)
    z, q, x = (float(traj[k].values) for k in ("point_zeta0", "point_p", "point_s"))
    return fg.detail_figure(traj.transpose("step", "var").values, traj.attrs["steps_per_rev"],
                            _point_title(ds, z, q, x), f_max)


def force_figure(ds: xr.Dataset, zeta0: float, p: float, s: float) -> Figure:
    """Bearing force (in units of k2 delta), journal orbit and rotor orbit at (zeta0, p, s) (Figs. 14-17)."""
    traj = detail_trajectory(ds, zeta0, p, s)
    z, q, x = (float(traj[k].values) for k in ("point_zeta0", "point_p", "point_s"))
    return fg.force_figure(traj.transpose("step", "var").values, _point_title(ds, z, q, x))


def save_figure(fig: Figure, stem: str | os.PathLike) -> list[Path]:
    """Write ``<stem>.png`` and ``<stem>.svg`` with the report's deterministic settings; closes ``fig``.

    Returns the two paths.
    """
    return fg.save_figure(fig, Path(stem))
