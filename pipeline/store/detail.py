"""The store's ``detail`` group: the detail figures' trajectories and forces, written and read back."""

from __future__ import annotations

from typing import Any

import numpy as np
import zarr

from rotorkernel import N_STATE, STATE_VARS, bearing_force

from .checksums import create_checked_array
from .layout import ATTR, STATE_ATTRS, var_units_array
from .meta import DIMENSIONLESS, FORCE_UNITS, drop_consolidated


#: Name of the store's sub-group holding the detail trajectories.
DETAIL_GROUP = "detail"


#: The detail group's coordinates along ``point`` and ``step``, named by each data array's ``coordinates``.
DETAIL_COORDS = "kind point_zeta0 point_p point_s tau var_units"
#: Meaning and unit of the point coordinates.
_POINT_ATTRS = {"kind": {"long_name": "figure family: orbit or forces"},
                "point_zeta0": {"long_name": "zeta0 of the point", "units": DIMENSIONLESS},
                "point_p": {"long_name": "p of the point", "units": DIMENSIONLESS},
                "point_s": {"long_name": "s of the point", "units": DIMENSIONLESS}}


def _vector(group: zarr.Group, name: str, values: np.ndarray, dim: str, **attrs: Any) -> None:
    a = create_checked_array(group, name, shape=values.shape,
                             dtype=str if values.dtype.kind == "U" else values.dtype, dimension_names=[dim],
                             attributes=attrs)
    a[:] = values


def write_details(group: zarr.Group, keys: list[tuple[str, float, float, float]], steps_per_rev: int,
                  revs: int, trajectories: list[np.ndarray | None]) -> None:
    """(Re)write the ``detail`` group: one trajectory (rows, var) per key (kind, zeta0, p, s).

    Beside each trajectory its bearing force (rows, component). A trajectory of None
    (its sweep point diverged) is written as NaN.
    """
    rows = revs * steps_per_rev + 1
    drop_consolidated(group)  # until record_study consolidates again
    if DETAIL_GROUP in group:
        del group[DETAIL_GROUP]
    d = group.create_group(DETAIL_GROUP)
    d.attrs[ATTR] = {"steps_per_rev": steps_per_rev, "revs": revs}
    _vector(d, "point", np.arange(len(keys), dtype=np.int32), "point")
    _vector(d, "step", np.arange(rows, dtype=np.int32), "step", long_name="RK4 step from the section")
    _vector(d, "tau", np.arange(rows) * (2.0 * np.pi / steps_per_rev), "step",
            long_name="rotor angle tau since the start of the trajectory", units="rad")
    _vector(d, "var", np.array(STATE_VARS, dtype=str), "var", long_name="state variable")
    var_units_array(d)
    _vector(d, "component", np.array(["fx", "fy"], dtype=str), "component", long_name="force component")
    for col, name in enumerate(("kind", "point_zeta0", "point_p", "point_s")):
        values = np.array([k[col] for k in keys], dtype=str if col == 0 else np.float64)
        _vector(d, name, values, "point", **_POINT_ATTRS[name])
    traj = create_checked_array(d, "trajectory", shape=(len(keys), rows, N_STATE), chunks=(1, rows, N_STATE),
                                dtype=np.float64, fill_value=np.nan, dimension_names=["point", "step", "var"],
                                attributes={"long_name": "state at every RK4 step from the sweep's final state",
                                            **STATE_ATTRS, "coordinates": DETAIL_COORDS})
    force = create_checked_array(d, "force", shape=(len(keys), rows, 2), chunks=(1, rows, 2), dtype=np.float64,
                                 fill_value=np.nan, dimension_names=["point", "step", "component"],
                                 attributes={"long_name": "oil-film force on one journal", "units": FORCE_UNITS,
                                             "coordinates": "kind point_zeta0 point_p point_s tau"})
    for k, values in enumerate(trajectories):
        # a diverged point's NaN rows are written too, so every chunk is on disk for verification
        if values is None:
            traj[k] = np.full((rows, N_STATE), np.nan)
            force[k] = np.full((rows, 2), np.nan)
        else:
            traj[k] = values
            force[k] = bearing_force(values)


def detail_rows(group: zarr.Group, steps_per_rev: int, revs: int) -> dict[tuple[str, float, float, float], int]:
    """Row of every key (kind, zeta0, p, s) in the detail group; empty when the store lacks it or holds
    trajectories of other settings."""
    if DETAIL_GROUP not in group:
        return {}
    d = group[DETAIL_GROUP]
    if d.attrs.get(ATTR, {}) != {"steps_per_rev": steps_per_rev, "revs": revs}:
        return {}
    keys = zip(np.asarray(d["kind"][:]), d["point_zeta0"][:], d["point_p"][:], d["point_s"][:], strict=True)
    rows: dict[tuple[str, float, float, float], int] = {}
    for row, key in enumerate(keys):
        rows.setdefault(key, row)  # the first row of a key, as list.index gives
    return rows


def detail_row(group: zarr.Group, key: tuple[str, float, float, float], steps_per_rev: int, revs: int) -> int | None:
    """Row of ``key`` (kind, zeta0, p, s) in the detail group, or None when the store lacks it."""
    return detail_rows(group, steps_per_rev, revs).get(key)


def detail_trajectory(group: zarr.Group, row: int) -> np.ndarray:
    """The stored detail trajectory of row ``row`` (rows, var)."""
    return np.asarray(group[DETAIL_GROUP]["trajectory"][row])
