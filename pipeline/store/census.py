"""The census group of a study's store: downward sweeps, ensembles and attractors per point.

Layout of ``<output>/store.zarr/census`` (dimension names in brackets; chunks along s are the
plan's segments, as in the main group):

- ``down_section[zeta0, p, s, revolution, var]``, ``down_final_state``, ``down_start_state``
  ``[zeta0, p, s, var]``, ``down_status`` and ``down_lyapunov[zeta0, p, s]``: the downward sweep,
  as the main group's arrays for the upward one; ``down_done[zeta0, p, segment]``;
- ``member_attractor[zeta0, p, s, member]``: which attractor (slot) each ensemble start reached,
  -1 if it diverged, -2 where not computed (a start that sequential sampling did not need, or
  a point not computed yet); ``member_status`` (rotorkernel.status; NOT_RUN for a start not needed);
- ``n_attractors[zeta0, p, s]`` (-1 where not computed) and ``n_diverged`` (starts that diverged);
- per attractor slot ``[zeta0, p, s, attractor]``: ``attractor_kind`` (rotorkernel.identify
  kind codes: 0 periodic orbit, 1 torus, 2 chaotic, 3 transient; -1 in unused slots),
  ``attractor_label`` and ``attractor_period`` (the representative record's rotorkernel.classify
  code and period), ``attractor_orbit_period`` (the least period of its orbit; the band count of a
  torus around an unstable period-k orbit; else 0), ``attractor_lyapunov``, ``attractor_size`` (clearances),
  ``attractor_starts`` (ensemble starts that reached it) and ``attractor_share`` (their fraction of
  the ensemble), ``attractor_reached`` (bit mask: 1 up, 2 down, 4 ensemble),
  ``attractor_continued`` (revolutions its group was continued to decide merges),
  ``attractor_orbit[..., var]`` (a point of its periodic orbit) and
  ``attractor_multipliers[..., multiplier, part]`` (the orbit's Floquet multipliers, largest
  modulus first, real and imaginary part; for a torus around an unstable period-k orbit that
  orbit's; NaN otherwise), and
  ``attractor_section[..., revolution, var]`` (the section of its representative);
- ``ensemble_done[zeta0, p, segment]`` and ``ensemble_seconds``.

Every chunk of a segment is written, fill-valued or not (as in the main group), so a chunk
missing from a segment whose done flag is set is damage: ``down_*`` chunks belong to
``down_done``, the others to ``ensemble_done`` (:func:`done_flag_of`, used by pipeline.store.verify).

Slots hold at most one attractor per start: ``ensemble_size + len(directions)`` of them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import zarr

from rotorkernel import N_STATE, NOT_RUN
from rotorkernel.attractors import SOURCES
from rotorkernel.identify import PointIdentified

from ..study.census import Census
from ..plan.census import DownTask, EnsembleTask
from .checksums import create_checked_array, for_writing
from .segments import SegmentFlags

#: Name of the census subgroup of the store.
GROUP = "census"
#: Bit of each source in ``attractor_reached``.
REACHED_BITS = {name: 1 << i for i, name in enumerate(SOURCES)}
#: ``member_attractor`` of a start that diverged / that was not computed.
MEMBER_DIVERGED = -1
MEMBER_NOT_COMPUTED = -2


#: The done flags of the census group, each written (0) for every segment when the store is created.
DONE_FLAGS = ("down_done", "ensemble_done")


def done_flag_of(name: str) -> str:
    """The done flag that says whether the segment chunks of census array ``name`` are written."""
    return "down_done" if name.startswith("down_") else "ensemble_done"


def _covered_by(flag: str):
    def covers(node: str) -> bool:
        name = node.removeprefix(GROUP + "/")
        return node.startswith(GROUP + "/") and name not in DONE_FLAGS and done_flag_of(name) == flag
    return covers


#: The census's done flags and the arrays each covers (what verification checks and repair withdraws).
CENSUS_SEGMENTS = tuple(SegmentFlags(f"{GROUP}/{flag}", _covered_by(flag), "census segment") for flag in DONE_FLAGS)


def n_slots(census: Census) -> int:
    """Attractor slots per point: one per start at most."""
    return census.ensemble_size + len(census.directions)


def _array(g: zarr.Group, name: str, shape, chunks, dtype, fill, dims, meaning: str) -> None:
    create_checked_array(g, name, shape=shape, chunks=chunks, dtype=dtype, fill_value=fill, dimension_names=dims,
                         attributes={"long_name": meaning})


def create_census(root: zarr.Group, study, census: Census, n_segments: int) -> None:
    """Create the empty census group in a new store (the caller builds the store)."""
    g = root.create_group(GROUP)
    nz, np_, ns = len(study.zeta0), len(study.p), len(study.s)
    rr, sp, m, a = study.numerics.record_revs, study.segment_points, max(census.ensemble_size, 1), n_slots(census)
    pts = (nz, np_, ns)
    dims = ["zeta0", "p", "s"]
    _array(g, "down_section", (*pts, rr, N_STATE), (1, 1, sp, rr, N_STATE), np.float64, np.nan,
           dims + ["revolution", "var"], "downward sweep: state at tau = 2 pi n after the transient")
    for name in ("down_final_state", "down_start_state"):
        _array(g, name, (*pts, N_STATE), (1, 1, sp, N_STATE), np.float64, np.nan, dims + ["var"],
               f"downward sweep: {name[5:].replace('_', ' ')}")
    _array(g, "down_status", pts, (1, 1, sp), np.int8, NOT_RUN, dims, "downward sweep: integration status")
    _array(g, "down_lyapunov", pts, (1, 1, sp), np.float64, np.nan, dims, "downward sweep: largest Lyapunov exponent")
    for name in DONE_FLAGS:
        _array(g, name, (nz, np_, n_segments), (1, 1, 1), np.uint8, 0, ["zeta0", "p", "segment"],
               "1 once the segment's data are written")
        for_writing(g[name])[...] = 0  # every flag on disk from the start, so a deleted one is detectable
    _array(g, "ensemble_seconds", (nz, np_, n_segments), (1, 1, 1), np.float64, np.nan,
           ["zeta0", "p", "segment"], "time spent in the kernel and the grouping")
    _array(g, "member_attractor", (*pts, m), (1, 1, sp, m), np.int16, MEMBER_NOT_COMPUTED, dims + ["member"],
           "attractor slot each ensemble start reached (-1 diverged, -2 not computed)")
    _array(g, "member_status", (*pts, m), (1, 1, sp, m), np.int8, NOT_RUN, dims + ["member"],
           "integration status of each ensemble start")
    _array(g, "n_attractors", pts, (1, 1, sp), np.int16, -1, dims, "number of distinct attractors")
    _array(g, "n_diverged", pts, (1, 1, sp), np.int16, -1, dims, "starts that diverged")
    slot = (1, 1, sp, a)
    for name, dtype, fill, meaning in (
            ("attractor_kind", np.int8, -1, "kind: 0 periodic orbit, 1 torus, 2 chaotic, 3 transient"),
            ("attractor_label", np.int8, -1, "label code of the attractor's representative record"),
            ("attractor_period", np.int16, -1, "period of its representative record (0 if not periodic)"),
            ("attractor_orbit_period", np.int16, -1, "least period of its orbit, bands of a torus around an "
                                                     "unstable orbit, else 0"),
            ("attractor_starts", np.int16, -1, "ensemble starts that reached it"),
            ("attractor_continued", np.int32, -1, "revolutions its group was continued to decide merges"),
            ("attractor_lyapunov", np.float64, np.nan, "largest Lyapunov exponent (1/revolution)"),
            ("attractor_size", np.float64, np.nan, "attractor size (clearances)"),
            ("attractor_share", np.float64, np.nan, "fraction of the ensemble's starts that reached it"),
            ("attractor_reached", np.uint8, 0, "bit mask of the sources that reached it: 1 up, 2 down, 4 ensemble")):
        _array(g, name, (*pts, a), slot, dtype, fill, dims + ["attractor"], meaning)
    _array(g, "attractor_orbit", (*pts, a, N_STATE), (1, 1, sp, a, N_STATE), np.float64, np.nan,
           dims + ["attractor", "var"], "a point of the attractor's periodic orbit (NaN unless one)")
    _array(g, "attractor_multipliers", (*pts, a, N_STATE, 2), (1, 1, sp, a, N_STATE, 2), np.float64, np.nan,
           dims + ["attractor", "multiplier", "part"], "Floquet multipliers of its orbit, largest modulus first "
                                                       "(real, imaginary; NaN unless a periodic orbit)")
    _array(g, "attractor_section", (*pts, a, rr, N_STATE), (1, 1, sp, 1, rr, N_STATE), np.float64, np.nan,
           dims + ["attractor", "revolution", "var"], "section of the attractor's representative")


def census_group(path: Path | str, mode: str = "r") -> zarr.Group:
    return zarr.open_group(str(path), mode=mode, zarr_format=3)[GROUP]


class _Writer:
    """The census group's arrays opened for writes that keep every chunk on disk (``for_writing``),
    so that a chunk missing from a done segment is damage (pipeline.store.verify)."""

    def __init__(self, path: Path | str):
        self._g = census_group(path, "r+")

    def __getitem__(self, name: str) -> zarr.Array:
        return for_writing(self._g[name])


def write_down_segment(path: Path | str, task: DownTask, result) -> None:
    """Write one downward segment (points in descending s), then its done flag."""
    g = _Writer(path)
    iz, ip, a, b = task.cell.iz, task.cell.ip, task.segment.start, task.segment.stop
    g["down_section"][iz, ip, a:b] = result.section[::-1]
    g["down_final_state"][iz, ip, a:b] = result.final_state[::-1]
    g["down_start_state"][iz, ip, a:b] = result.start_state[::-1]
    g["down_status"][iz, ip, a:b] = result.status[::-1]
    g["down_lyapunov"][iz, ip, a:b] = result.lyapunov[::-1]
    g["down_done"][iz, ip, task.segment.index] = 1


def _slot_arrays(found: PointIdentified, slots: int, record_revs: int) -> dict:
    out = {"attractor_kind": np.full(slots, -1, np.int8), "attractor_label": np.full(slots, -1, np.int8),
           "attractor_period": np.full(slots, -1, np.int16),
           "attractor_orbit_period": np.full(slots, -1, np.int16), "attractor_starts": np.full(slots, -1, np.int16),
           "attractor_continued": np.full(slots, -1, np.int32),
           "attractor_lyapunov": np.full(slots, np.nan), "attractor_size": np.full(slots, np.nan),
           "attractor_share": np.full(slots, np.nan), "attractor_reached": np.zeros(slots, np.uint8),
           "attractor_orbit": np.full((slots, N_STATE), np.nan),
           "attractor_multipliers": np.full((slots, N_STATE, 2), np.nan),
           "attractor_section": np.full((slots, record_revs, N_STATE), np.nan)}
    for k, att in enumerate(found.attractors):
        out["attractor_kind"][k], out["attractor_label"][k], out["attractor_period"][k] = att.kind, att.code, \
            att.record_period
        out["attractor_orbit_period"][k] = att.period
        out["attractor_starts"][k], out["attractor_continued"][k] = att.starts, att.continued_revs
        out["attractor_lyapunov"][k], out["attractor_size"][k] = att.lyapunov, att.size
        out["attractor_share"][k] = att.starts / found.n_ensemble if found.n_ensemble > 0 else np.nan
        out["attractor_reached"][k] = sum(REACHED_BITS[s] for s in att.reached_by)
        out["attractor_orbit"][k] = att.orbit
        out["attractor_multipliers"][k, :, 0], out["attractor_multipliers"][k, :, 1] = att.multipliers.real, \
            att.multipliers.imag
        out["attractor_section"][k] = att.section
    return out


def member_slots(found: PointIdentified, first_member: int, n_members: int) -> np.ndarray:
    """Slot of each ensemble member (records ``first_member`` .. in the grouped list), -1 if diverged."""
    slot = np.full(n_members, MEMBER_DIVERGED, np.int16)
    for k, att in enumerate(found.attractors):
        for m in att.members:
            if m >= first_member:
                slot[m - first_member] = k
    return slot


def write_ensemble_segment(path: Path | str, task: EnsembleTask, census: Census, points, seconds: float) -> None:
    """Write the census of each point of one segment, then its done flag.

    ``points``: per point of the segment (ascending s), ``(PointIdentified, member_status,
    first_member)`` where ``first_member`` is the index of the first ensemble record.
    """
    g = _Writer(path)
    iz, ip, a, b = task.cell.iz, task.cell.ip, task.segment.start, task.segment.stop
    rr = g["attractor_section"].shape[-2]
    slots = n_slots(census)
    rows = [_slot_arrays(found, slots, rr) for found, _, _ in points]
    for name in rows[0]:
        g[name][iz, ip, a:b] = np.stack([r[name] for r in rows])
    g["n_attractors"][iz, ip, a:b] = [found.count for found, _, _ in points]
    g["n_diverged"][iz, ip, a:b] = [len(found.diverged) for found, _, _ in points]
    g["member_status"][iz, ip, a:b] = np.stack([st for _, st, _ in points])
    g["member_attractor"][iz, ip, a:b] = np.stack([np.where(st == NOT_RUN, MEMBER_NOT_COMPUTED,
                                                            member_slots(f, first, census.ensemble_size))
                                                   for f, st, first in points])
    g["ensemble_seconds"][iz, ip, task.segment.index] = seconds
    g["ensemble_done"][iz, ip, task.segment.index] = 1
