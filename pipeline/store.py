"""The study's zarr (format 3) store: layout, creation, per-segment writes, resume.

Layout of ``<output>/store.zarr`` (dimension names in brackets; every array has
``dimension_names`` so ``xarray.open_zarr`` gives a labelled Dataset):

- coordinates ``zeta0``, ``p``, ``s``, ``revolution`` (1..record_revs), ``var``
  (STATE_VARS), ``segment`` (segment number) and ``segment_start`` (first s
  index of each segment);
- ``section[zeta0, p, s, revolution, var]``: state at the end of each recorded
  revolution; ``final_state`` and ``start_state[zeta0, p, s, var]``;
  ``status[zeta0, p, s]`` (rotorkernel.status, -1 = not run); ``lyapunov``;
- ``done[zeta0, p, segment]`` (1 once a segment's data are written) and
  ``kernel_seconds[zeta0, p, segment]``.

Floats default to NaN where nothing was written. Chunks along s are exactly the
plan's segments, so one task writes whole chunks of its own and nothing else.
The group attributes hold the study (canonical JSON), its identity hash and the
versions of the software that created the store.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from rotorkernel import DIVERGED, N_STATE, NOT_RUN, STATE_VARS, SweepResult

from .errors import StoreError
from .plan import Plan, SegmentTask
from .study import Study
from .versions import versions

#: Name of the store directory inside a study's output directory.
STORE_NAME = "store.zarr"
#: Layout version of the store; bump when arrays or their meaning change.
STORE_FORMAT = 1
#: Attribute key under which rotorpipe keeps its metadata.
ATTR = "rotorpipe"

SWEEP_ARRAYS = ("section", "final_state", "start_state", "status", "lyapunov", "done", "kernel_seconds")


@dataclass(frozen=True)
class SegmentStart:
    """Where a segment starts: the state, and whether continuation was broken before it."""

    state: tuple[float, ...]
    restarted: bool = False


@dataclass(frozen=True)
class SegmentResult:
    """What a finished segment task reports back (its arrays are in the store).

    end : the start of the next segment of the chain.
    kernel_seconds : time spent inside the kernel.
    steps : RK4 steps integrated (requested; diverged points stop early).
    n_diverged : points of this segment that diverged.
    """

    name: str
    end: SegmentStart
    kernel_seconds: float
    steps: int
    n_points: int
    n_diverged: int


def store_path(output: Path | str) -> Path:
    """The store directory of an output directory."""
    return Path(output) / STORE_NAME


def _array(group: zarr.Group, name: str, shape, chunks, dtype, fill, dims, **attrs: Any) -> zarr.Array:
    return group.create_array(name, shape=shape, chunks=chunks, dtype=dtype, fill_value=fill,
                              dimension_names=dims, attributes=attrs)


def _coord(group: zarr.Group, name: str, values: np.ndarray, **attrs: Any) -> None:
    dtype = str if values.dtype.kind == "U" else values.dtype
    a = _array(group, name, values.shape, values.shape, dtype, None, [name], **attrs)
    a[:] = values


def _create(path: Path, study: Study, plan: Plan) -> None:
    g = zarr.open_group(str(path), mode="w-", zarr_format=3)
    nz, np_, ns = len(study.zeta0), len(study.p), len(study.s)
    rr, sp, nseg = study.numerics.record_revs, study.segment_points, len(plan.segments)
    _coord(g, "zeta0", np.array(study.zeta0), long_name="suspension damping coefficient zeta0")
    _coord(g, "p", np.array(study.p), long_name="damping exponent p")
    _coord(g, "s", np.array(study.s), long_name="speed ratio s = omega/omega_n")
    _coord(g, "revolution", np.arange(1, rr + 1, dtype=np.int32), long_name="recorded revolution n")
    _coord(g, "var", np.array(STATE_VARS, dtype=str), long_name="state variable")
    _coord(g, "segment", np.arange(nseg, dtype=np.int32), long_name="segment number along s")
    seg = _array(g, "segment_start", (nseg,), (nseg,), np.int32, None, ["segment"],
                 long_name="index of the first s of each segment")
    seg[:] = [x.start for x in plan.segments]
    _array(g, "section", (nz, np_, ns, rr, N_STATE), (1, 1, sp, rr, N_STATE), np.float64, np.nan,
           ["zeta0", "p", "s", "revolution", "var"],
           long_name="stroboscopic section: state at tau = 2 pi n after the transient")
    for name, meaning in (("final_state", "state at the end of the record"),
                          ("start_state", "state the point started from")):
        _array(g, name, (nz, np_, ns, N_STATE), (1, 1, sp, N_STATE), np.float64, np.nan,
               ["zeta0", "p", "s", "var"], long_name=meaning)
    _array(g, "status", (nz, np_, ns), (1, 1, sp), np.int8, NOT_RUN, ["zeta0", "p", "s"],
           long_name="integration status", flag_values=[-1, 0, 1, 2],
           flag_meanings="not_run ok diverged restarted")
    _array(g, "lyapunov", (nz, np_, ns), (1, 1, sp), np.float64, np.nan, ["zeta0", "p", "s"],
           long_name="largest Lyapunov exponent of the stroboscopic map", units="1/revolution")
    _array(g, "done", (nz, np_, nseg), (1, 1, 1), np.uint8, 0, ["zeta0", "p", "segment"],
           long_name="1 once the segment's data are written")
    _array(g, "kernel_seconds", (nz, np_, nseg), (1, 1, 1), np.float64, np.nan,
           ["zeta0", "p", "segment"], long_name="time spent in the kernel", units="s")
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
        g = zarr.open_group(str(path), mode=mode, zarr_format=3)
    except Exception as exc:  # zarr raises several types for a damaged store
        raise StoreError(f"{path} cannot be opened as a zarr store: {exc}") from None
    meta = g.attrs.get(ATTR)
    if not isinstance(meta, dict) or meta.get("format") != STORE_FORMAT:
        raise StoreError(f"{path} was not made by this version of rotorpipe (store format {STORE_FORMAT})")
    return g


def stored_study(group: zarr.Group) -> dict[str, Any]:
    """The canonical study a store was made for."""
    return group.attrs[ATTR]["study"]


def record_study(group: zarr.Group, study: Study) -> None:
    """Record ``study``'s settings (same identity: classify, report, figures may differ) in the store."""
    meta = dict(group.attrs[ATTR])
    if meta["identity_hash"] != study.identity_hash():
        raise StoreError("the store was made for a different computation; its study cannot be replaced")
    meta["study"] = study.canonical()
    group.attrs[ATTR] = meta


def prepare_store(path: Path | str, study: Study, plan: Plan, *, overwrite: bool = False) -> bool:
    """Create the store, or check that an existing one was made for ``study``.

    Returns True if a new store was created. A store made for a different study
    is refused (:class:`StoreError` listing what differs) unless ``overwrite``.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        g = open_store(path, mode="r")
        if g.attrs[ATTR]["identity_hash"] != study.identity_hash():
            diff = identity_differences(stored_study(g), study)
            raise StoreError(
                f"{path} was made for a different study ({'; '.join(diff[:3])}"
                f"{'; ...' if len(diff) > 3 else ''}); use another --out or pass --overwrite to replace it"
            )
        return False
    path.parent.mkdir(parents=True, exist_ok=True)
    # the caller holds the output lock: leftovers of interrupted creations are stale
    for stale in path.parent.glob(f"{path.name}.partial-*"):
        shutil.rmtree(stale, ignore_errors=True)
    # build the empty store beside its final place and rename it in one step, so an
    # interruption never leaves a half-made store that a later run would refuse
    tmp = path.with_name(f"{path.name}.partial-{os.getpid()}")
    _create(tmp, study, plan)
    if path.exists():
        old = path.with_name(f"{path.name}.partial-{os.getpid()}-replaced")
        os.rename(path, old)  # out of the way in one step, then deleted at leisure
        os.rename(tmp, path)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.rename(tmp, path)
    return True


def write_segment(path: Path | str, task: SegmentTask, result: SweepResult, kernel_seconds: float) -> None:
    """Write one segment's arrays, then its done flag (so a crash never leaves a false done)."""
    g = zarr.open_group(str(path), mode="r+", zarr_format=3)
    if g.attrs[ATTR]["identity_hash"] != task.identity_hash:
        # a task left running by a dead client must not write into a store replaced since
        raise StoreError(f"{path} now belongs to another study; segment {task.name} not written")
    iz, ip = task.cell.iz, task.cell.ip
    a, b = task.segment.start, task.segment.stop
    g["section"][iz, ip, a:b] = result.section
    g["final_state"][iz, ip, a:b] = result.final_state
    g["start_state"][iz, ip, a:b] = result.start_state
    g["status"][iz, ip, a:b] = result.status
    g["lyapunov"][iz, ip, a:b] = result.lyapunov
    g["kernel_seconds"][iz, ip, task.segment.index] = kernel_seconds
    g["done"][iz, ip, task.segment.index] = 1


def done_mask(group: zarr.Group) -> np.ndarray:
    """(zeta0, p, segment) bool: which segments are complete."""
    return np.asarray(group["done"][...]).astype(bool)


def start_after(restart_state: tuple[float, ...], status: int, final_state) -> SegmentStart:
    """Where a chain continues after a point that ended with ``status`` and ``final_state``.

    After a divergence the next point restarts from the study's initial state
    (flagged), otherwise it continues from the final state.
    """
    if int(status) == DIVERGED:
        return SegmentStart(restart_state, True)
    return SegmentStart(tuple(float(x) for x in final_state), False)


def segment_start(group: zarr.Group, task: SegmentTask) -> SegmentStart:
    """The start of ``task`` from the stored end of the previous segment of its chain."""
    if task.segment.start == 0:
        return SegmentStart(task.restart_state, False)
    iz, ip, last = task.cell.iz, task.cell.ip, task.segment.start - 1
    return start_after(task.restart_state, group["status"][iz, ip, last],
                       np.asarray(group["final_state"][iz, ip, last]))
