"""Self-description of the store: units, CF global attributes and consolidated metadata.

Positions are in units of the bearing's radial clearance delta, velocities are
d/dtau (delta per radian of the rotor angle tau), ``eps`` is dimensionless and
``phi`` an angle (docs/model.md). Arrays that hold whole states (``section``,
``final_state``, ``start_state``, ``detail/trajectory``) have one unit per state
variable: their ``units`` attribute says so and the coordinate ``var_units``
along ``var`` gives them.
"""

from __future__ import annotations

import warnings
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import zarr

from rotorkernel import STATE_VARS

#: Unit of every position: the radial clearance of the bearings.
CLEARANCE = "delta"
#: Unit of each state variable (STATE_VARS order): positions, their d/dtau, eps, phi.
STATE_UNITS = {"x0": CLEARANCE, "vx0": "delta/rad", "y0": CLEARANCE, "vy0": "delta/rad",
               "x2": CLEARANCE, "vx2": "delta/rad", "y2": CLEARANCE, "vy2": "delta/rad",
               "eps": "1", "phi": "rad"}
#: ``units`` of the arrays that hold whole states.
STATE_ARRAY_UNITS = "per state variable: see var_units"
#: Oil-film force on one journal, in units of k2 * delta (stiffness of the damper spring times clearance).
FORCE_UNITS = "k2*delta"
#: Dimensionless quantities (zeta0, p, s, ratios).
DIMENSIONLESS = "1"
#: The CF conventions version whose global attributes the store carries.
CONVENTIONS = "CF-1.11"
#: The warning zarr gives for consolidated metadata in format 3 (readers still use it).
_CONSOLIDATED_WARNING = "Consolidated metadata is currently not part in the Zarr format 3 specification"

assert tuple(STATE_UNITS) == tuple(STATE_VARS), "STATE_UNITS must follow STATE_VARS"


def state_units() -> list[str]:
    """Units of the state variables in STATE_VARS order (the ``var_units`` coordinate)."""
    return [STATE_UNITS[v] for v in STATE_VARS]


def global_attributes(study_name: str, version: str) -> dict[str, Any]:
    """CF global attributes of a new store: title, Conventions, history (creation time), source."""
    created = datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")
    return {
        "title": f"rotorpipe study {study_name}: stroboscopic sweeps of a flexible rotor in short journal "
                 "bearings on power-law dampers",
        "Conventions": CONVENTIONS,
        "history": f"{created} created by rotorpipe {version} (rotorpipe run)",
        "source": f"rotorpipe {version}: fixed-step RK4 with continuation in s (numba kernels, dask tasks)",
    }


def consolidate(path: Path | str) -> None:
    """Write the consolidated metadata of the whole store (root, arrays, the detail group)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_CONSOLIDATED_WARNING)
        zarr.consolidate_metadata(str(path), zarr_format=3)


def drop_consolidated(group: zarr.Group) -> None:
    """Remove the consolidated metadata before the store changes, so none is ever stale.

    ``group`` must be opened with ``use_consolidated=False``: rewriting its attributes then
    writes the root ``zarr.json`` without the consolidated copy.
    """
    group.attrs.update(dict(group.attrs))


def creation_time(attrs) -> str | None:
    """When the store was created (the run's start), as the ISO time its CF ``history`` records.

    ``attrs`` are the store's root attributes; None when the store has no such history (stores
    written before the CF attributes existed). The report shows this, never the time it runs,
    so a report of the same store gives the same bytes.
    """
    history = attrs.get("history")
    if not isinstance(history, str) or " created by " not in history:
        return None
    stamp = history.split(" ", 1)[0]
    try:
        datetime.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ")
    except ValueError:
        return None
    return stamp
