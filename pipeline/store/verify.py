"""Verification of a store: every metadata document parsed, every chunk read and its checksum checked.

What counts as bad:

- a ``zarr.json`` that is not valid JSON (truncated, overwritten);
- a chunk whose CRC32C does not match (:mod:`pipeline.store.checksums`), or that
  does not decode;
- a chunk file that is missing although it was written: every chunk of a
  segment marked done, every done flag (all are written when the store is
  created), every chunk of any other array. zarr itself reads the
  fill value for a missing chunk without a word, so presence is checked
  against the done mask; every array is written with ``write_empty_chunks``,
  so a written chunk is always on disk.

An array written without the checksum codec cannot be verified and is listed
as unchecked. Chunks of the sweep arrays map to the (zeta0, p) cell and the
segment they hold (chunks along s are exactly the plan's segments), so a
repair knows which segments to compute again.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from .checksums import has_checksum
from .census import DONE_FLAGS as CENSUS_DONE_FLAGS
from .census import GROUP as CENSUS_GROUP
from .census import done_flag_of
from .orbits import GROUP as ORBITS_GROUP
from .layout import SWEEP_ARRAYS

#: Name of a zarr v3 node's metadata document.
METADATA = "zarr.json"
#: Directory of a node's chunks under the default chunk key encoding ("c/i/j/...").
CHUNK_DIR = "c"
#: Start of the message of the ValueError zarr's Crc32cCodec raises on a mismatch
#: (zarr/codecs/crc32c_.py, zarr 3.0 to 3.1.6).
CHECKSUM_MISMATCH = "Stored and computed checksum do not match"
#: The done flags: written (0) for every segment when the store is created, so each chunk must exist.
DONE = "done"
#: Nodes of the census group (pipeline.store.census) start with this.
CENSUS_PREFIX = CENSUS_GROUP + "/"
#: Nodes of the orbits group (pipeline.store.orbits) start with this; its done flags, one per cell.
ORBITS_PREFIX = ORBITS_GROUP + "/"
ORBITS_DONE = ORBITS_PREFIX + "done"
#: Leading dimensions of sweep arrays whose third chunk index is the segment.
SEGMENT_DIMS = (("zeta0", "p", "s"), ("zeta0", "p", "segment"))


@dataclass(frozen=True)
class BadChunk:
    """One damaged metadata document or chunk.

    node : the array or group, as a path inside the store ("" for the root group).
    key : the damaged file, relative to the store ("section/c/0/1/2/0/0", "section/zarr.json").
    problem : what is wrong, a short phrase.
    index : (iz, ip, segment) for a chunk of a sweep or census array, else None.
    cell : the (zeta0, p) values of ``index`` where the store's coordinates are readable.
    """

    node: str
    key: str
    problem: str
    index: tuple[int, int, int] | None = None
    cell: tuple[float, float] | None = None

    def describe(self) -> str:
        """One line: the file, where it belongs and what is wrong with it."""
        where = ""
        if self.index is not None:
            cell = f"zeta0 = {self.cell[0]:g}, p = {self.cell[1]:g}" if self.cell else \
                f"cell {self.index[0]},{self.index[1]}"
            where = f" ({cell}, segment {self.index[2]})"
        return f"{self.key}{where}: {self.problem}"


@dataclass(frozen=True)
class Verification:
    """The outcome of :func:`verify_store`.

    nodes : metadata documents read; chunks : chunk files read and checked.
    bad : every damaged document or chunk; unchecked : arrays written without checksums.
    """

    store: Path
    nodes: int
    chunks: int
    bad: tuple[BadChunk, ...]
    unchecked: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """Nothing damaged and every array checksummed."""
        return not self.bad and not self.unchecked

    @property
    def bad_segments(self) -> tuple[tuple[int, int, int], ...]:
        """(iz, ip, segment) of every upward segment with a bad chunk, sorted, each once."""
        return tuple(sorted({b.index for b in self.bad if b.index is not None and not is_census(b.node)
                             and not is_orbits(b.node)}))

    @property
    def bad_orbit_cells(self) -> tuple[tuple[int, int], ...]:
        """(iz, ip) of every orbits cell with a bad chunk (its done flag's own chunks aside)."""
        return tuple(sorted({b.index[:2] for b in self.bad if b.index is not None and is_orbits(b.node)
                             and b.node != ORBITS_DONE}))

    def bad_census_segments(self, flag: str) -> tuple[tuple[int, int, int], ...]:
        """(iz, ip, segment) of every census segment under done flag ``flag`` with a bad chunk."""
        return tuple(sorted({b.index for b in self.bad if b.index is not None and is_census(b.node)
                             and b.node != f"{CENSUS_PREFIX}{flag}" and census_flag(b.node) == flag}))

    @property
    def root_damaged(self) -> bool:
        """True if the root group's metadata (the study, its identity) is unreadable."""
        return any(b.node == "" for b in self.bad)


def _metadata_files(store: Path) -> Iterator[Path]:
    """Every node's zarr.json under ``store`` (chunk directories skipped), parents first."""
    if (store / METADATA).exists():
        yield store / METADATA
    for child in sorted(p for p in store.iterdir() if p.is_dir() and p.name != CHUNK_DIR):
        yield from _metadata_files(child)


def _read_metadata(path: Path) -> dict[str, Any] | str:
    """The parsed document, or a phrase saying why it cannot be parsed."""
    try:
        meta = json.loads(path.read_bytes())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        return f"metadata is not valid JSON ({type(exc).__name__} at byte {getattr(exc, 'pos', '?')})"
    if not isinstance(meta, dict) or meta.get("node_type") not in ("group", "array"):
        return "metadata is not a zarr v3 group or array document"
    return meta


def is_census(node: str) -> bool:
    """Whether ``node`` (a path in the store) belongs to the census group."""
    return node.startswith(CENSUS_PREFIX)


def is_orbits(node: str) -> bool:
    """Whether ``node`` (a path in the store) belongs to the orbits group."""
    return node.startswith(ORBITS_PREFIX)


def census_flag(node: str) -> str:
    """The census done flag (``down_done``/``ensemble_done``) that covers census array ``node``."""
    return done_flag_of(node.removeprefix(CENSUS_PREFIX))


def _segment_of(name: str, meta: dict[str, Any], idx: tuple[int, ...]) -> tuple[int, int, int] | None:
    dims = tuple(meta.get("dimension_names") or ())
    if (name in SWEEP_ARRAYS or is_census(name)) and dims[:3] in SEGMENT_DIMS:
        return int(idx[0]), int(idx[1]), int(idx[2])
    if is_orbits(name) and dims[:2] == ("zeta0", "p"):
        return int(idx[0]), int(idx[1]), 0  # an orbits cell is its stage's one segment
    return None


def _expected(node: str, segment: tuple[int, int, int] | None, done: dict[str, np.ndarray | None]) -> bool:
    """Whether a chunk of ``node`` holding ``segment`` must be on disk: every chunk of a done flag
    (all are written when the store is created), of a segment whose flag is set, of any other array."""
    if is_orbits(node):
        mask = done.get(ORBITS_DONE)
        return node == ORBITS_DONE or mask is None or segment is None or bool(mask[segment[:2]])
    if node == DONE or (is_census(node) and node.removeprefix(CENSUS_PREFIX) in CENSUS_DONE_FLAGS):
        return True
    mask = done.get(census_flag(node) if is_census(node) else DONE)
    return mask is None or segment is None or bool(mask[segment])


def _chunk_problem(array: zarr.Array, idx: tuple[int, ...]) -> str | None:
    try:
        array.blocks[idx]
    except Exception as exc:  # any decoder failure (checksum, zstd frame, vlen string) is a damaged chunk
        text = str(exc)
        if isinstance(exc, ValueError) and text.startswith(CHECKSUM_MISMATCH):
            return "checksum mismatch"
        return f"cannot be decoded ({type(exc).__name__}: {text.splitlines()[0] if text else 'no message'})"
    return None


@dataclass(frozen=True)
class _ArrayCheck:
    chunks: int
    bad: list[BadChunk]


def _check_array(store: Path, node: str, meta: dict[str, Any], done: dict[str, np.ndarray | None]) -> _ArrayCheck:
    array = zarr.open_array(str(store / node), mode="r", zarr_format=3)
    grid = array.cdata_shape
    bad, read = [], 0
    for idx in itertools.product(*(range(n) for n in grid)):
        key = f"{node}/{array.metadata.encode_chunk_key(idx)}"
        segment = _segment_of(node, meta, idx)
        if not (store / key).is_file():
            if _expected(node, segment, done):
                bad.append(BadChunk(node, key, "missing (written, now gone)", segment))
            continue
        read += 1
        problem = _chunk_problem(array, idx)
        if problem:
            bad.append(BadChunk(node, key, problem, segment))
    return _ArrayCheck(read, bad)


def _done_mask(store: Path, docs: dict[str, dict[str, Any] | str], node: str = DONE) -> np.ndarray | None:
    """The done flags at ``node``, with False where a done chunk is damaged or missing; None if unreadable."""
    meta = docs.get(node)
    if not isinstance(meta, dict):
        return None
    array = zarr.open_array(str(store / node), mode="r", zarr_format=3)
    mask = np.zeros(array.shape, dtype=bool)
    for idx in itertools.product(*(range(n) for n in array.cdata_shape)):
        if (store / node / array.metadata.encode_chunk_key(idx)).is_file() and _chunk_problem(array, idx) is None:
            sel = tuple(slice(i * c, (i + 1) * c) for i, c in zip(idx, array.chunks, strict=True))
            mask[sel] = np.asarray(array.blocks[idx]).astype(bool)
    return mask


def _coordinate(store: Path, name: str, bad: list[BadChunk], docs) -> np.ndarray | None:
    if not isinstance(docs.get(name), dict) or any(b.node == name for b in bad):
        return None
    return np.asarray(zarr.open_array(str(store / name), mode="r", zarr_format=3)[...])


def _with_cells(bad: list[BadChunk], zeta0: np.ndarray | None, p: np.ndarray | None) -> list[BadChunk]:
    if zeta0 is None or p is None:
        return bad
    return [BadChunk(b.node, b.key, b.problem, b.index, (float(zeta0[b.index[0]]), float(p[b.index[1]])))
            if b.index is not None else b for b in bad]


def verify_store(store: Path | str) -> Verification:
    """Parse every metadata document and read every chunk of the store at ``store``."""
    store = Path(store)
    docs: dict[str, dict[str, Any] | str] = {}
    for path in _metadata_files(store):
        docs[path.parent.relative_to(store).as_posix().removeprefix(".")] = _read_metadata(path)
    bad = [BadChunk(node, f"{node}/{METADATA}".lstrip("/"), doc) for node, doc in docs.items() if isinstance(doc, str)]
    done = {DONE: _done_mask(store, docs)}
    done.update({flag: _done_mask(store, docs, CENSUS_PREFIX + flag) for flag in CENSUS_DONE_FLAGS})
    done[ORBITS_DONE] = _done_mask(store, docs, ORBITS_DONE)
    unchecked, chunks = [], 0
    for node, meta in docs.items():
        if not isinstance(meta, dict) or meta["node_type"] != "array":
            continue
        if not has_checksum(meta.get("codecs", [])):
            unchecked.append(node)
        check = _check_array(store, node, meta, done)
        chunks += check.chunks
        bad.extend(check.bad)
    bad.extend(BadChunk(name, f"{name}/{METADATA}", "missing (written, now gone)")
               for name in SWEEP_ARRAYS if name not in docs)
    cells = _with_cells(bad, _coordinate(store, "zeta0", bad, docs), _coordinate(store, "p", bad, docs))
    return Verification(store, len(docs), chunks, tuple(cells), tuple(unchecked))
