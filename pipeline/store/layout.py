"""The study's zarr (format 3) store: layout, identity, creation and every writer.

Layout of ``<output>/store.zarr`` (dimension names in brackets; every array has
``dimension_names`` so ``xarray.open_zarr`` gives a labelled Dataset):

- coordinates ``zeta0``, ``p``, ``s``, ``revolution`` (1..record_revs), ``var``
  (STATE_VARS), ``segment`` (segment number) and ``segment_start`` (first s
  index of each segment);
- ``section[zeta0, p, s, revolution, var]``: state at the end of each recorded
  revolution; ``final_state`` and ``start_state[zeta0, p, s, var]``;
  ``status[zeta0, p, s]`` (rotorkernel.status, -1 = not run); ``lyapunov``;
  the numerics each point used: ``steps_per_rev``, ``error_estimate`` and
  ``refined`` (:data:`POINT_NUMERICS`);
- ``done[zeta0, p, segment]`` (1 once a segment's data are written) and
  ``kernel_seconds[zeta0, p, segment]``;
- the classification stage's :data:`LABEL_ARRAYS` (:func:`write_labels`) and the
  ``detail`` group of trajectories for the figures (``pipeline.store.detail``).

Floats default to NaN where nothing was written. Chunks along s are exactly the
plan's segments, so one task writes whole chunks of its own and nothing else.
The group attributes hold the study (canonical JSON), its identity hash and the
versions of the software that created the store. :func:`require_identity` is the
one check that a store belongs to a study: :func:`write_segment` and every command
that opens an existing store for a study call it before anything is read or written.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from rotorkernel import N_STATE, STATE_VARS, SweepResult
from rotorkernel.status import NOT_RUN, STATUS_NAMES

from .census import create_census
from .chart import create_chart
from .orbits import create_orbits, MAX_POINTS
from .checksums import create_checked_array, for_writing
from ..errors import CorruptStore, StoreError
from ..plan.sweep import Plan, SegmentTask
from .segments import SegmentFlags
from .meta import (DIMENSIONLESS, STATE_ARRAY_UNITS, consolidate, drop_consolidated,
                         global_attributes, state_units)
from ..study.study import Study
from ..versions import versions

#: Name of the store directory inside a study's output directory.
STORE_NAME = "store.zarr"
#: Layout version of the store; bump when arrays or their meaning change.
#: 2: per-point refinement numerics (steps_per_rev, error_estimate, refined), no checksums.
#: 3: every chunk carries a CRC32C (pipeline.store.checksums) and every written chunk is on disk.
STORE_FORMAT = 3
#: The formats before chunk checksums: refused, since their data cannot be verified.
UNCHECKED_FORMATS = (1, 2)
#: Attribute key under which rotorpipe keeps its metadata.
ATTR = "rotorpipe"
#: The arrays a segment task writes: its own chunks of each (its cell, its segment's s-range).
SWEEP_ARRAYS = ("section", "final_state", "start_state", "status", "lyapunov", "steps_per_rev", "error_estimate",
                "refined", "done", "kernel_seconds")
#: The sweep's done flags and the arrays they cover (what verification checks and repair withdraws).
SWEEP_SEGMENTS = SegmentFlags("done", lambda node: node in SWEEP_ARRAYS and node != "done", "segment",
                              required=SWEEP_ARRAYS)

#: Per-point numerics of the refinement (rotorkernel.refine), (dtype, fill, attributes):
#: the SweepResult field of the same name is written into each.
POINT_NUMERICS = {
    "steps_per_rev": (np.int32, 0, {
        "long_name": "RK4 steps per revolution used (for a diverged point: the last tried)",
        "units": "1/revolution"}),
    "error_estimate": (np.float64, np.nan, {
        "long_name": "one revolution at n and 2n steps from the final state: max abs difference "
                     "of x0, y0, x2, y2, eps (NaN: diverged, inf: the check diverged)",
        "units": "clearance"}),
    "refined": (np.bool_, False, {
        "long_name": "the point needed more than the study's steps_per_rev",
        "flag_values": [0, 1], "flag_meanings": "base_step refined"}),
}


def store_path(output: Path | str) -> Path:
    """The store directory of an output directory."""
    return Path(output) / STORE_NAME


def _array(group: zarr.Group, name: str, shape, chunks, dtype, fill, dims, **attrs: Any) -> zarr.Array:
    return create_checked_array(group, name, shape=shape, chunks=chunks, dtype=dtype, fill_value=fill,
                                dimension_names=dims, attributes=attrs)


def _coord(group: zarr.Group, name: str, values: np.ndarray, **attrs: Any) -> None:
    dtype = str if values.dtype.kind == "U" else values.dtype
    a = _array(group, name, values.shape, values.shape, dtype, None, [name], **attrs)
    a[:] = values


#: Attributes of the arrays that hold whole states: one unit per variable, in the coordinate var_units.
STATE_ATTRS = {"units": STATE_ARRAY_UNITS, "coordinates": "var_units"}


def var_units_array(group: zarr.Group) -> None:
    a = create_checked_array(group, "var_units", shape=(len(STATE_VARS),), dtype=str, dimension_names=["var"],
                             attributes={"long_name": "unit of each state variable"})
    a[:] = np.array(state_units(), dtype=str)


def _create(path: Path, study: Study, plan: Plan) -> None:
    g = zarr.open_group(str(path), mode="w-", zarr_format=3)
    nz, np_, ns = len(study.zeta0), len(study.p), len(study.s)
    rr, sp, nseg = study.numerics.record_revs, study.segment_points, len(plan.segments)
    _coord(g, "zeta0", np.array(study.zeta0), long_name="suspension damping coefficient zeta0",
           units=DIMENSIONLESS)
    _coord(g, "p", np.array(study.p), long_name="damping exponent p", units=DIMENSIONLESS)
    _coord(g, "s", np.array(study.s), long_name="speed ratio s = omega/omega_n", units=DIMENSIONLESS)
    _coord(g, "revolution", np.arange(1, rr + 1, dtype=np.int32), long_name="recorded revolution n")
    _coord(g, "var", np.array(STATE_VARS, dtype=str), long_name="state variable")
    var_units_array(g)
    _coord(g, "segment", np.arange(nseg, dtype=np.int32), long_name="segment number along s")
    seg = _array(g, "segment_start", (nseg,), (nseg,), np.int32, None, ["segment"],
                 long_name="index of the first s of each segment")
    seg[:] = [x.start for x in plan.segments]
    _array(g, "section", (nz, np_, ns, rr, N_STATE), (1, 1, sp, rr, N_STATE), np.float64, np.nan,
           ["zeta0", "p", "s", "revolution", "var"],
           long_name="stroboscopic section: state at tau = 2 pi n after the transient", **STATE_ATTRS)
    for name, meaning in (("final_state", "state at the end of the record"),
                          ("start_state", "state the point started from")):
        _array(g, name, (nz, np_, ns, N_STATE), (1, 1, sp, N_STATE), np.float64, np.nan,
               ["zeta0", "p", "s", "var"], long_name=meaning, **STATE_ATTRS)
    _array(g, "status", (nz, np_, ns), (1, 1, sp), np.int8, NOT_RUN, ["zeta0", "p", "s"],
           long_name="integration status", flag_values=list(STATUS_NAMES),
           flag_meanings=" ".join(STATUS_NAMES.values()))
    _array(g, "lyapunov", (nz, np_, ns), (1, 1, sp), np.float64, np.nan, ["zeta0", "p", "s"],
           long_name="largest Lyapunov exponent of the stroboscopic map", units="1/revolution")
    for name, (dtype, fill, attrs) in POINT_NUMERICS.items():
        _array(g, name, (nz, np_, ns), (1, 1, sp), dtype, fill, ["zeta0", "p", "s"], **attrs)
    done = _array(g, "done", (nz, np_, nseg), (1, 1, 1), np.uint8, 0, ["zeta0", "p", "segment"],
                  long_name="1 once the segment's data are written")
    done[...] = 0  # every flag on disk from the start, so a deleted one is detectable
    _array(g, "kernel_seconds", (nz, np_, nseg), (1, 1, 1), np.float64, np.nan,
           ["zeta0", "p", "segment"], long_name="time spent in the kernel", units="s")
    g.attrs.update(global_attributes(study.name, versions()["rotorpipe"]))
    if study.census is not None:
        create_census(g, study, study.census, nseg)
    if study.orbits is not None:
        create_orbits(g, study, MAX_POINTS)
        if study.orbits.chart is not None:
            create_chart(g, study)
    g.attrs[ATTR] = {
        "format": STORE_FORMAT,
        "study": study.canonical(),
        "identity_hash": study.identity_hash(),
        "versions": versions(),
    }


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else k))
        return out
    return {prefix: d}


def _short(v: Any) -> str:
    text = json.dumps(v)
    return text if len(text) <= 40 else text[:37] + "..."


def identity_differences(stored: dict[str, Any], study: Study) -> list[str]:
    """Human-readable differences between a stored study identity and ``study``'s."""
    mine = _flatten(study.identity())
    theirs = _flatten({k: stored.get(k) for k in study.identity()})
    return [f"{k}: store has {_short(theirs.get(k))}, study has {_short(mine[k])}"
            for k in mine if theirs.get(k) != mine[k]]


def open_store(path: Path | str, mode: str = "r") -> zarr.Group:
    """Open an existing rotorpipe store; :class:`StoreError` if it is not one."""
    path = Path(path)
    if not (path / "zarr.json").is_file():
        raise StoreError(f"{path} is not a zarr store (no zarr.json); run `rotorpipe run` first")
    try:
        json.loads((path / "zarr.json").read_bytes())
    except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError: a damaged root document
        raise CorruptStore(f"{path}/zarr.json is damaged ({type(exc).__name__}): the store's study cannot be "
                           f"read, so its data cannot be trusted to belong to one; move {path} away, or run "
                           "with --overwrite to compute everything again") from None
    try:
        # the store's own metadata, never its consolidated copy (which may predate a resume)
        g = zarr.open_group(str(path), mode=mode, zarr_format=3, use_consolidated=False)
    except Exception as exc:  # zarr raises several types for a damaged store
        raise StoreError(f"{path} cannot be opened as a zarr store: {exc}") from None
    meta = g.attrs.get(ATTR)
    if isinstance(meta, dict) and meta.get("format") in UNCHECKED_FORMATS:
        raise StoreError(f"{path} was written before rotorpipe checksummed its chunks (store format "
                         f"{meta.get('format')}), so corruption in it cannot be detected; run with --overwrite "
                         f"to compute it again with checksums (or use another --out)")
    if not isinstance(meta, dict) or meta.get("format") != STORE_FORMAT:
        raise StoreError(f"{path} was not made by this version of rotorpipe (store format {STORE_FORMAT})")
    return g


def stored_study(group: zarr.Group) -> dict[str, Any]:
    """The canonical study a store was made for."""
    return group.attrs[ATTR]["study"]


def differences_text(group: zarr.Group, study: Study, limit: int = 3) -> str:
    """The first ``limit`` differences between the store's identity and ``study``'s, on one line."""
    diff = identity_differences(stored_study(group), study)
    return "; ".join(diff[:limit]) + ("; ..." if len(diff) > limit else "")


def require_identity(group: zarr.Group, expected: Study | str, *, where: Path | str, remedy: str) -> None:
    """Refuse a store made for another computation than ``expected`` (a Study or its identity hash).

    The one identity check of rotorpipe: :class:`StoreError` "``where`` was made
    for a different study (what differs); ``remedy``". Every reader and writer
    that must not mix two computations calls it.
    """
    want = expected.identity_hash() if isinstance(expected, Study) else expected
    if group.attrs[ATTR]["identity_hash"] == want:
        return
    diff = f" ({differences_text(group, expected)})" if isinstance(expected, Study) else ""
    raise StoreError(f"{where} was made for a different study{diff}; {remedy}")


def record_study(group: zarr.Group, study: Study) -> None:
    """Record ``study``'s settings (same identity: classify, report, figures may differ) in the store.

    The last write of a run or a report: it also consolidates the store's metadata, so
    ``xarray.open_zarr(path)`` opens it in one read and without a warning.
    """
    require_identity(group, study, where="the store", remedy="its study cannot be replaced")
    meta = dict(group.attrs[ATTR])
    meta["study"] = study.canonical()
    group.attrs[ATTR] = meta
    consolidate(group.store)


def require_study_store(path: Path | str, study: Study) -> zarr.Group:
    """Open the existing store at ``path`` for reading, refusing one made for another study."""
    group = open_store(path, mode="r")
    require_identity(group, study, where=path, remedy="use another --out or pass --overwrite to replace it")
    return group


def create_store(path: Path | str, study: Study, plan: Plan) -> None:
    """Create the empty store of ``study`` at ``path``, replacing any store there in one step.

    The caller holds the output lock. The store is built beside its final place
    and renamed into it, so an interruption never leaves a half-made store.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for stale in path.parent.glob(f"{path.name}.partial-*"):  # leftovers of interrupted creations
        shutil.rmtree(stale, ignore_errors=True)
    tmp = path.with_name(f"{path.name}.partial-{os.getpid()}")
    _create(tmp, study, plan)
    if path.exists():
        old = path.with_name(f"{path.name}.partial-{os.getpid()}-replaced")
        os.rename(path, old)  # out of the way in one step, then deleted at leisure
        os.rename(tmp, path)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.rename(tmp, path)


def prepare_store(path: Path | str, study: Study, plan: Plan, *, overwrite: bool = False) -> bool:
    """Create the store, or check that an existing one was made for ``study``.

    Returns True if a new store was created. A store made for a different study
    is refused (:class:`StoreError` listing what differs) unless ``overwrite``.
    """
    if Path(path).exists() and not overwrite:
        require_study_store(path, study)
        return False
    create_store(path, study, plan)
    return True


def write_segment(path: Path | str, task: SegmentTask, result: SweepResult, kernel_seconds: float) -> None:
    """Write one segment's arrays, then its done flag (so a crash never leaves a false done)."""
    g = zarr.open_group(str(path), mode="r+", zarr_format=3, use_consolidated=False)
    # a task left running by a dead client must not write into a store replaced since
    require_identity(g, task.identity_hash, where=path,
                     remedy=f"it was replaced since the task started; segment {task.name} not written")
    iz, ip = task.cell.iz, task.cell.ip
    a, b = task.segment.start, task.segment.stop
    for_writing(g["section"])[iz, ip, a:b] = result.section
    for_writing(g["final_state"])[iz, ip, a:b] = result.final_state
    for_writing(g["start_state"])[iz, ip, a:b] = result.start_state
    for_writing(g["status"])[iz, ip, a:b] = result.status
    for_writing(g["lyapunov"])[iz, ip, a:b] = result.lyapunov
    for name in POINT_NUMERICS:
        for_writing(g[name])[iz, ip, a:b] = getattr(result, name)
    for_writing(g["kernel_seconds"])[iz, ip, task.segment.index] = kernel_seconds
    for_writing(g["done"])[iz, ip, task.segment.index] = 1


def done_mask(group: zarr.Group) -> np.ndarray:
    """(zeta0, p, segment) bool: which segments are complete."""
    return np.asarray(group["done"][...]).astype(bool)


# ------------------------------------------------------------------------ labels

#: Arrays the classification stage writes into the store: (dtype, fill value, meaning).
LABEL_ARRAYS = {
    "label": (np.int8, -1, "motion class (flag_values / flag_meanings)"),
    "period": (np.int16, 0, "period in revolutions (0 = not periodic)"),
    "creeping": (np.bool_, False, "periodic, still creeping towards its cycle"),
    "spread": (np.float64, np.nan, "attractor size used for the recurrence tolerance"),
    "recurrence": (np.float64, np.nan, "max k-step distance over the record / spread"),
    "band_k": (np.int16, 0, "k of a k-band quasi-periodic record (0: not k-band)"),
    "band_width": (np.float64, np.nan, "k-step return distance of a k-band record / its size"),
}


def write_labels(group: zarr.Group, arrays: dict[str, np.ndarray], label_attrs: dict[str, Any]) -> None:
    """(Re)write the :data:`LABEL_ARRAYS`, each (zeta0, p, s); ``label_attrs`` go on ``label``."""
    drop_consolidated(group)  # until record_study consolidates again
    for name, (dtype, fill, meaning) in LABEL_ARRAYS.items():
        attrs = {"long_name": meaning, **(label_attrs if name == "label" else {})}
        if name in group:
            del group[name]
        values = arrays[name]
        a = create_checked_array(group, name, shape=values.shape, chunks=(1, 1, values.shape[2]), dtype=dtype,
                                 fill_value=fill, dimension_names=["zeta0", "p", "s"], attributes=attrs)
        a[...] = values


# ---------------------------------------------------------- detail trajectories
