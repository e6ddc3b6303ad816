"""Checksummed chunks and store verification on real zarr stores: a flipped byte, a deleted chunk,
a truncated zarr.json, each named with its cell and segment; a clean store verifies clean."""

from __future__ import annotations

import shutil
import struct

import google_crc32c
import numpy as np
import pytest
import zarr
from numcodecs import Zstd

from conftest import TINY, study_data, sweep_only, write_study
from pipeline.store.checksums import checksum_holds, for_writing
from pipeline.execute.cluster import connect
from pipeline.plan.sweep import plan
from pipeline.store.layout import SWEEP_ARRAYS
from pipeline.study.study import load_study
from pipeline.stages.registry import segment_flags
from pipeline.store.verify import verify_store

#: Seed of the random choice of the byte to flip.
SEED = 20261214
#: The tiny study with half its segments undone: segment-done chunks must exist, the others need not.
PARTIAL_SEGMENTS = 3


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """The tiny study swept once (no report): (Study, its store)."""
    root = tmp_path_factory.mktemp("verify")
    study = load_study(write_study(root / "tiny.yaml", study_data(TINY)))
    with connect(study, workers=2) as conn:
        store = sweep_only(study, root / "out", conn)
    return study, store


@pytest.fixture
def store(swept, tmp_path):
    """A private copy of the swept store, to damage."""
    copy = tmp_path / "store.zarr"
    shutil.copytree(swept[1], copy)
    return copy


def _chunk(store, name: str, *idx: int):
    array = zarr.open_array(str(store / name), mode="r", zarr_format=3)
    full = idx + (0,) * (array.ndim - len(idx))
    return store / name / array.metadata.encode_chunk_key(full)


def test_a_clean_store_verifies_clean_and_every_chunk_is_read(store):
    result = verify_store(store, segment_flags())
    assert result.ok, [b.describe() for b in result.bad] + list(result.unchecked)
    files = [p for p in store.rglob("*") if p.is_file() and p.name != "zarr.json"]
    assert result.chunks == len(files)  # every chunk file on disk was read
    assert result.nodes == len(list(store.rglob("zarr.json")))


def test_each_chunk_is_the_zstd_frame_followed_by_its_crc32c(store):
    """The codec independently: the last 4 bytes are the CRC32C of the rest, which is plain zstd of the values."""
    path = _chunk(store, "section", 0, 1, 2)
    raw = path.read_bytes()
    body, stored = raw[:-4], struct.unpack("<I", raw[-4:])[0]
    assert stored == google_crc32c.value(body)
    values = np.frombuffer(Zstd().decode(body), dtype="<f8")
    want = np.asarray(zarr.open_array(str(store / "section"), mode="r")[0, 1, 6:9]).ravel()
    assert values.tobytes() == want.tobytes()


def test_the_checksum_on_the_stored_bytes_agrees_with_a_read_through_zarr(store):
    """checksum_holds (the verification's check, no decoding) against zarr's own read of the chunk: intact,
    a byte flipped at random places, truncated, empty."""
    rng = np.random.default_rng(SEED)
    path = _chunk(store, "final_state", 0, 1, 1)
    intact = path.read_bytes()
    variants = [intact, b"", intact[:3], intact[:-1], intact[:-7]]
    for pos in rng.integers(0, len(intact), 6):
        flipped = bytearray(intact)
        flipped[int(pos)] ^= 1 << int(rng.integers(0, 8))
        variants.append(bytes(flipped))
    for k, data in enumerate(variants):
        path.write_bytes(data)
        try:
            zarr.open_array(str(store / "final_state"), mode="r").blocks[0, 1, 1]
            reads = True
        except Exception:
            reads = False
        assert checksum_holds(path) == reads == (k == 0), k


def test_a_flipped_byte_is_named_with_its_cell_and_segment(swept, store):
    rng = np.random.default_rng(SEED)
    path = _chunk(store, "section", 0, 1, 2)
    data = bytearray(path.read_bytes())
    pos = int(rng.integers(0, len(data)))
    data[pos] ^= 0x01
    path.write_bytes(bytes(data))
    result = verify_store(store, segment_flags())
    assert len(result.bad) == 1, [b.describe() for b in result.bad]
    bad = result.bad[0]
    assert bad.key == path.relative_to(store).as_posix() and bad.problem == "checksum mismatch"
    assert bad.index == (0, 1, 2) and bad.cell == (0.05, 3.0)
    assert result.bad_segments == ((0, 1, 2),)
    assert "zeta0 = 0.05, p = 3, segment 2" in bad.describe()
    with pytest.raises(ValueError, match="checksum"):  # zarr itself refuses to decode it
        zarr.open_array(str(store / "section"), mode="r")[0, 1]


def test_a_truncated_chunk_is_a_checksum_mismatch(store):
    path = _chunk(store, "lyapunov", 0, 0, 1)
    path.write_bytes(path.read_bytes()[:-7])
    result = verify_store(store, segment_flags())
    assert [(b.node, b.index, b.problem) for b in result.bad] == [("lyapunov", (0, 0, 1), "checksum mismatch")]


@pytest.mark.parametrize("name", [n for n in SWEEP_ARRAYS])
def test_a_deleted_chunk_of_a_done_segment_is_missing(store, name):
    path = _chunk(store, name, 0, 0, 1)
    path.unlink()
    # zarr reads the fill value for it without a word: only the done mask tells it was written
    zarr.open_array(str(store / name), mode="r")[0, 0]
    result = verify_store(store, segment_flags())
    assert [(b.node, b.index) for b in result.bad] == [(name, (0, 0, 1))]
    assert result.bad[0].problem.startswith("missing")


def test_chunks_of_segments_not_done_may_be_absent(swept, store):
    """A segment not marked done (a crash before its flag) has no obligation to have chunks."""
    study = swept[0]
    n_seg = len(plan(study).segments)
    done = for_writing(zarr.open_array(str(store / "done"), mode="r+"))  # as the pipeline writes flags
    done[0, 1, n_seg - PARTIAL_SEGMENTS + 1:] = 0
    for k in range(n_seg - PARTIAL_SEGMENTS + 1, n_seg):
        _chunk(store, "section", 0, 1, k).unlink()
        _chunk(store, "status", 0, 1, k).unlink()
    result = verify_store(store, segment_flags())
    assert result.ok, [b.describe() for b in result.bad]


def test_a_truncated_array_zarr_json_is_named(store):
    meta = store / "status" / "zarr.json"
    meta.write_bytes(meta.read_bytes()[:100])
    result = verify_store(store, segment_flags())
    assert [(b.key, b.index) for b in result.bad] == [("status/zarr.json", None)]
    assert "not valid JSON" in result.bad[0].problem
    assert not result.root_damaged


def test_a_truncated_root_zarr_json_is_root_damage(store):
    meta = store / "zarr.json"
    meta.write_bytes(meta.read_bytes()[:50])
    result = verify_store(store, segment_flags())
    assert result.root_damaged and [b.key for b in result.bad] == ["zarr.json"]


def test_a_damaged_coordinate_leaves_cells_unnamed_but_segments_known(store):
    for name, idx in (("p", (0,)), ("section", (0, 1, 0))):
        path = _chunk(store, name, *idx)
        data = bytearray(path.read_bytes())
        data[len(data) // 2] ^= 0xFF
        path.write_bytes(bytes(data))
    result = verify_store(store, segment_flags())
    assert {b.node for b in result.bad} == {"p", "section"}
    section = next(b for b in result.bad if b.node == "section")
    assert section.index == (0, 1, 0) and section.cell is None
    assert "cell 0,1, segment 0" in section.describe()


def test_verification_reads_without_changing_a_byte(store):
    before = {p: p.read_bytes() for p in store.rglob("*") if p.is_file()}
    path = _chunk(store, "final_state", 0, 0, 0)
    path.write_bytes(path.read_bytes()[::-1])
    before[path] = path.read_bytes()
    assert not verify_store(store, segment_flags()).ok
    assert {p: p.read_bytes() for p in store.rglob("*") if p.is_file()} == before
