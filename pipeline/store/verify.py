"""Verification of a store: every metadata document parsed, every chunk read and its checksum checked.

What counts as bad:

- a ``zarr.json`` that is not valid JSON (truncated, overwritten);
- a chunk whose CRC32C does not match (:mod:`pipeline.store.checksums`), checked on its
  stored bytes; a chunk of an array without the checksum that does not decode. A chunk that
  zarr wrote with its checksum is as it was written when the checksum holds, so it is not
  decoded as well (which would find only a chunk written bad, or a valid chunk of another
  array copied over it);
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
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from .checksums import checksum_holds, has_checksum
from .segments import SEGMENT_DIMS, SegmentFlags, owner_of

#: Name of a zarr v3 node's metadata document.
METADATA = "zarr.json"
#: Directory of a node's chunks under the default chunk key encoding ("c/i/j/...").
CHUNK_DIR = "c"
#: Start of the message of the ValueError zarr's Crc32cCodec raises on a mismatch
#: (zarr/codecs/crc32c_.py, zarr 3.0 to 3.1.6).
CHECKSUM_MISMATCH = "Stored and computed checksum do not match"


@dataclass(frozen=True)
class BadChunk:
    """One damaged metadata document or chunk.

    node : the array or group, as a path inside the store ("" for the root group).
    key : the damaged file, relative to the store ("section/c/0/1/2/0/0", "section/zarr.json").
    problem : what is wrong, a short phrase.
    index : (iz, ip, segment) for a chunk of an array under a stage's done flags ((iz, ip) per cell,
        (ip,) per p), else None.
    cell : the (zeta0, p) values of ``index`` where the store's coordinates are readable ((NaN, p) per p).
    """

    node: str
    key: str
    problem: str
    index: tuple[int, int, int] | None = None
    cell: tuple[float, float] | None = None

    def describe(self) -> str:
        """One line: the file, where it belongs and what is wrong with it."""
        where = ""
        if self.index is not None and len(self.index) == 1:
            where = f" (p = {self.cell[1]:g})" if self.cell else f" (p index {self.index[0]})"
        elif self.index is not None:
            cell = f"zeta0 = {self.cell[0]:g}, p = {self.cell[1]:g}" if self.cell else \
                f"cell {self.index[0]},{self.index[1]}"
            where = f" ({cell}, segment {self.index[2]})" if len(self.index) > 2 else f" ({cell})"
        return f"{self.key}{where}: {self.problem}"


@dataclass(frozen=True)
class Verification:
    """The outcome of :func:`verify_store`.

    nodes : metadata documents read; chunks : chunk files read and checked.
    bad : every damaged document or chunk; unchecked : arrays written without checksums.
    owners : the stages' done-flag declarations it checked against, in stage order.
    """

    store: Path
    nodes: int
    chunks: int
    bad: tuple[BadChunk, ...]
    unchecked: tuple[str, ...]
    owners: tuple[SegmentFlags, ...] = ()

    @property
    def ok(self) -> bool:
        """Nothing damaged and every array checksummed."""
        return not self.bad and not self.unchecked

    def bad_segments_of(self, owner: SegmentFlags) -> tuple[tuple[int, int, int], ...]:
        """(iz, ip, segment) of every segment under ``owner``'s flag with a bad chunk (of the flag too), sorted."""
        return tuple(sorted({b.index for b in self.bad if b.index is not None and owner.owns(b.node)}))

    @property
    def bad_segments(self) -> tuple[tuple[int, int, int], ...]:
        """(iz, ip, segment) of every segment of the first declaration (the sweep's) with a bad chunk."""
        return self.bad_segments_of(self.owners[0]) if self.owners else ()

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


def _segment_of(owner: SegmentFlags | None, meta: dict[str, Any], idx: tuple[int, ...]) -> tuple[int, ...] | None:
    """The index of the flag covering chunk ``idx``: (iz, ip, segment), (iz, ip) for a per-cell flag, (ip,) per p."""
    dims = tuple(meta.get("dimension_names") or ())
    if owner is not None and owner.per_cell and dims[:2] == ("zeta0", "p"):
        return int(idx[0]), int(idx[1])
    if owner is not None and owner.per_p and dims[:1] == ("p",):
        return (int(idx[0]),)
    if owner is not None and dims[:3] in SEGMENT_DIMS:
        return int(idx[0]), int(idx[1]), int(idx[2])
    return None


def _expected(node: str, owner: SegmentFlags | None, segment: tuple[int, int, int] | None,
              done: dict[str, np.ndarray | None]) -> bool:
    """Whether a chunk of ``node`` holding ``segment`` must be on disk: every chunk of a done flag
    (all are written when the store is created), of a segment whose flag is set, of any other array."""
    if owner is None or node == owner.flag:
        return True
    mask = done.get(owner.flag)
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


def _decodes(array: zarr.Array) -> bool:
    """Whether every chunk on disk decodes (its checksum included), read a first-axis row of chunks at a
    time: zarr reads the chunks of one call together, far faster than one call per chunk."""
    try:
        for i in range(array.cdata_shape[0]):
            array.blocks[i]
    except Exception:  # any decoder failure: the chunks are then read one by one to name the bad ones
        return False
    return True


def _intact(store: Path, array: zarr.Array, meta: dict[str, Any], found: list) -> bool:
    """Whether every chunk on disk of a checksummed array passes its CRC32C, checked on the stored
    bytes (:func:`checksums.checksum_holds`: a quarter of the time of decoding the paper store's
    chunks, 0.6-0.8 against 2.4 s); an array without the checksum must decode (:func:`_decodes`).
    A chunk that fails is then read through zarr, which names its problem."""
    if not has_checksum(meta.get("codecs", [])):
        return _decodes(array)
    return all(checksum_holds(store / key) for _, key, _ in found)


def _check_array(store: Path, node: str, meta: dict[str, Any], done: dict[str, np.ndarray | None],
                 owners: tuple[SegmentFlags, ...]) -> _ArrayCheck:
    array = zarr.open_array(str(store / node), mode="r", zarr_format=3)
    owner = owner_of(node, owners)
    grid = array.cdata_shape
    found: list[tuple[tuple[int, ...], str, tuple[int, ...] | None]] = []  # (index, key, segment) on disk
    bad: dict[tuple[int, ...], BadChunk] = {}
    for idx in itertools.product(*(range(n) for n in grid)):
        key = f"{node}/{array.metadata.encode_chunk_key(idx)}"
        segment = _segment_of(owner, meta, idx)
        if (store / key).is_file():
            found.append((idx, key, segment))
        elif _expected(node, owner, segment, done):
            bad[idx] = BadChunk(node, key, "missing (written, now gone)", segment)
    if found and not (array.ndim and _intact(store, array, meta, found)):
        for idx, key, segment in found:
            problem = _chunk_problem(array, idx)
            if problem:
                bad[idx] = BadChunk(node, key, problem, segment)
    return _ArrayCheck(len(found), [bad[idx] for idx in sorted(bad)])


def _done_mask(store: Path, docs: dict[str, dict[str, Any] | str], node: str) -> np.ndarray | None:
    """The done flags at ``node``, with False where a done chunk is damaged or missing; None if unreadable."""
    meta = docs.get(node)
    if not isinstance(meta, dict):
        return None
    array = zarr.open_array(str(store / node), mode="r", zarr_format=3)
    mask = np.zeros(array.shape, dtype=bool)
    whole = np.asarray(array[...]).astype(bool) if array.ndim and _decodes(array) else None
    for idx in itertools.product(*(range(n) for n in array.cdata_shape)):
        if not (store / node / array.metadata.encode_chunk_key(idx)).is_file():
            continue
        sel = tuple(slice(i * c, (i + 1) * c) for i, c in zip(idx, array.chunks, strict=True))
        if whole is not None:
            mask[sel] = whole[sel]
        elif _chunk_problem(array, idx) is None:
            mask[sel] = np.asarray(array.blocks[idx]).astype(bool)
    return mask


def _coordinate(store: Path, name: str, bad: list[BadChunk], docs) -> np.ndarray | None:
    if not isinstance(docs.get(name), dict) or any(b.node == name for b in bad):
        return None
    return np.asarray(zarr.open_array(str(store / name), mode="r", zarr_format=3)[...])


def _with_cells(bad: list[BadChunk], zeta0: np.ndarray | None, p: np.ndarray | None) -> list[BadChunk]:
    if zeta0 is None or p is None:
        return bad
    return [BadChunk(b.node, b.key, b.problem, b.index, _cell_of(b.index, zeta0, p)) if b.index is not None else b
            for b in bad]


def _cell_of(index: tuple[int, ...], zeta0: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """(zeta0, p) of a segment's or cell's index; (NaN, p) of a per-p index."""
    if len(index) == 1:
        return math.nan, float(p[index[0]])
    return float(zeta0[index[0]]), float(p[index[1]])


def verify_store(store: Path | str, owners: tuple[SegmentFlags, ...]) -> Verification:
    """Parse every metadata document and read every chunk of the store at ``store``.

    ``owners``: the done-flag declarations of the stages that may have written it
    (:func:`pipeline.stages.registry.segment_flags`), in stage order.
    """
    store = Path(store)
    owners = tuple(owners)
    docs: dict[str, dict[str, Any] | str] = {}
    for path in _metadata_files(store):
        docs[path.parent.relative_to(store).as_posix().removeprefix(".")] = _read_metadata(path)
    bad = [BadChunk(node, f"{node}/{METADATA}".lstrip("/"), doc) for node, doc in docs.items() if isinstance(doc, str)]
    done = {o.flag: _done_mask(store, docs, o.flag) for o in owners}
    unchecked, chunks = [], 0
    for node, meta in docs.items():
        if not isinstance(meta, dict) or meta["node_type"] != "array":
            continue
        if not has_checksum(meta.get("codecs", [])):
            unchecked.append(node)
        check = _check_array(store, node, meta, done, owners)
        chunks += check.chunks
        bad.extend(check.bad)
    bad.extend(BadChunk(name, f"{name}/{METADATA}", "missing (written, now gone)")
               for o in owners for name in o.required if name not in docs)
    cells = _with_cells(bad, _coordinate(store, "zeta0", bad, docs), _coordinate(store, "p", bad, docs))
    return Verification(store, len(docs), chunks, tuple(cells), tuple(unchecked), owners)
