"""The store's corruption through the command line: ``verify`` names each bad chunk, ``report`` refuses
a store that fails verification, ``run`` repairs it by recomputing exactly the damaged segments,
and the repaired store is bitwise equal to a clean run's. A store without checksums is refused."""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
from pathlib import Path

import google_crc32c
import numpy as np
import zarr

from conftest import CLI_TIMEOUT_S, COMPARED_ARRAYS, RESULT_ARRAYS, ROTORPIPE, assert_same_arrays, cli_env, \
    describe, flat, read_arrays, run_cli, tree_digest
from pipeline.execute.faults import DEBUG_ENV, EXIT_FAULT
from pipeline.store.layout import UNCHECKED_FORMATS

#: Seed of the random byte positions flipped.
SEED = 20261215
#: The segment damaged in these tests: cell (zeta0 = 0.05, p = 3), segment 1.
DAMAGED = (0, 1, 1)


def _copy(reference, tmp_path: Path) -> Path:
    out = tmp_path / "out"
    shutil.copytree(reference.out, out)
    return out


def _chunk(store: Path, name: str, idx: tuple[int, ...]) -> Path:
    array = zarr.open_array(str(store / name), mode="r", zarr_format=3)
    return store / name / array.metadata.encode_chunk_key(idx + (0,) * (array.ndim - len(idx)))


def _flip(path: Path, rng: np.random.Generator) -> None:
    data = bytearray(path.read_bytes())
    data[int(rng.integers(0, len(data)))] ^= 1 << int(rng.integers(0, 8))
    path.write_bytes(bytes(data))


def _assert_repaired(out: Path, reference, n_recomputed: int, run) -> None:
    assert run.returncode == 0, describe(run)
    text = flat(run.stdout + run.stderr)
    assert "store damaged (" in text, text
    assert f"recomputing {n_recomputed} segment" in text, text
    n = reference.arrays["done"].size
    assert f"computed {n_recomputed} segments ({n - n_recomputed} already stored)" in text, text
    assert_same_arrays(read_arrays(out / "store.zarr"), reference.arrays, "repaired store: ")
    for name in (*RESULT_ARRAYS, "done"):
        assert tree_digest(out / "store.zarr" / name) == tree_digest(reference.store / name), name
    assert (out / "manifest.json").read_text() == (reference.out / "manifest.json").read_text()
    again = run_cli("verify", out)
    assert again.returncode == 0 and "none damaged" in flat(again.stdout), describe(again)


def test_a_clean_store_verifies(tiny_reference):
    proc = run_cli("verify", tiny_reference.out)
    assert proc.returncode == 0, describe(proc)
    assert "none damaged" in flat(proc.stdout)


def test_a_flipped_byte_is_named_refused_by_report_and_repaired_by_run(tiny_reference, tmp_path):
    out = _copy(tiny_reference, tmp_path)
    chunk = _chunk(out / "store.zarr", "section", DAMAGED)
    _flip(chunk, np.random.default_rng(SEED))
    key = chunk.relative_to(out / "store.zarr").as_posix()

    verify = run_cli("verify", out)
    assert verify.returncode == EXIT_FAULT, describe(verify)
    assert flat(verify.stdout) == f"{key} (zeta0 = 0.05, p = 3, segment 1): checksum mismatch", describe(verify)
    assert "1 bad chunk in" in flat(verify.stderr) and "Traceback" not in verify.stderr

    before = tree_digest(out)
    report = run_cli("report", out)
    assert report.returncode == EXIT_FAULT, describe(report)
    assert len(report.stderr.strip().splitlines()) == 1, describe(report)
    message = flat(report.stderr)
    assert f"fails verification: {key} (zeta0 = 0.05, p = 3, segment 1): checksum mismatch" in message, message
    assert f"`rotorpipe run STUDY.yaml --out {out}` repairs it" in message, message
    assert tree_digest(out) == before, "a refused report must not write anything"

    _assert_repaired(out, tiny_reference, 1, run_cli("run", tiny_reference.yaml, "--out", out, "--workers", "2"))


def test_a_deleted_chunk_is_found_and_its_segment_recomputed(tiny_reference, tmp_path):
    out = _copy(tiny_reference, tmp_path)
    chunk = _chunk(out / "store.zarr", "final_state", DAMAGED)
    chunk.unlink()
    verify = run_cli("verify", out)
    assert verify.returncode == EXIT_FAULT, describe(verify)
    assert "(zeta0 = 0.05, p = 3, segment 1): missing" in flat(verify.stdout), describe(verify)
    _assert_repaired(out, tiny_reference, 1, run_cli("run", tiny_reference.yaml, "--out", out, "--workers", "2"))


def test_damage_in_two_cells_recomputes_exactly_those_segments(tiny_reference, tmp_path):
    """Segment 1 of one cell and segment 0 of the other: the later segments of each chain stay as stored."""
    out = _copy(tiny_reference, tmp_path)
    rng = np.random.default_rng(SEED + 1)
    _flip(_chunk(out / "store.zarr", "status", (0, 0, 0)), rng)
    _flip(_chunk(out / "store.zarr", "lyapunov", DAMAGED), rng)
    later = _chunk(out / "store.zarr", "section", (0, 1, 2))
    mtime = later.stat().st_mtime_ns
    _assert_repaired(out, tiny_reference, 2, run_cli("run", tiny_reference.yaml, "--out", out, "--workers", "2"))
    assert later.stat().st_mtime_ns == mtime, "a segment after the damaged one was computed again"


def test_a_truncated_array_zarr_json_is_restored(tiny_reference, tmp_path):
    out = _copy(tiny_reference, tmp_path)
    meta = out / "store.zarr" / "start_state" / "zarr.json"
    meta.write_bytes(meta.read_bytes()[:120])
    verify = run_cli("verify", out)
    assert verify.returncode == EXIT_FAULT, describe(verify)
    assert "start_state/zarr.json: metadata is not valid JSON" in flat(verify.stdout), describe(verify)
    run = run_cli("run", tiny_reference.yaml, "--out", out, "--workers", "2")
    assert run.returncode == 0, describe(run)
    assert "1 layout file restored" in flat(run.stderr), describe(run)
    assert_same_arrays(read_arrays(out / "store.zarr"), tiny_reference.arrays, "restored metadata: ")
    assert meta.read_bytes() == (tiny_reference.store / "start_state" / "zarr.json").read_bytes()


def test_a_truncated_root_zarr_json_is_refused_in_one_line(tiny_reference, tmp_path):
    out = _copy(tiny_reference, tmp_path)
    meta = out / "store.zarr" / "zarr.json"
    meta.write_bytes(meta.read_bytes()[:200])
    before = tree_digest(out)
    for args in (("run", tiny_reference.yaml, "--out", out, "--workers", "2"), ("report", out)):
        proc = run_cli(*args)
        assert proc.returncode == EXIT_FAULT, describe(proc)
        assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) <= 3, describe(proc)
        message = flat(proc.stderr)
        assert f"{out / 'store.zarr'}/zarr.json is damaged" in message, message
        assert "--overwrite" in message, message
    assert tree_digest(out) == before, "nothing may be written into a store whose study is unreadable"
    verify = run_cli("verify", out)
    assert verify.returncode == EXIT_FAULT and "zarr.json: metadata is not valid JSON" in flat(verify.stdout)


def _strip_checksums(store: Path) -> None:
    """Turn a store into what rotorpipe wrote before checksums: the same zstd frames, no CRC, format 2."""
    for meta_path in store.rglob("zarr.json"):
        meta = json.loads(meta_path.read_text())
        if meta["node_type"] == "array":
            assert meta["codecs"][-1] == {"name": "crc32c"}
            meta["codecs"] = meta["codecs"][:-1]
            for chunk in (p for p in meta_path.parent.rglob("*") if p.is_file() and p.name != "zarr.json"
                          and "c" in p.relative_to(meta_path.parent).parts[:1]):
                raw = chunk.read_bytes()
                assert struct.unpack("<I", raw[-4:])[0] == google_crc32c.value(raw[:-4])
                chunk.write_bytes(raw[:-4])
        elif meta_path.parent == store:
            meta["attributes"]["rotorpipe"]["format"] = UNCHECKED_FORMATS[-1]
            consolidated = (meta.get("consolidated_metadata") or {}).get("metadata", {})
            for node in consolidated.values():  # the root's consolidated copy of every array's codecs
                if node.get("node_type") == "array":
                    node["codecs"] = [c for c in node["codecs"] if c != {"name": "crc32c"}]
        meta_path.write_text(json.dumps(meta, indent=2))


def test_a_store_from_before_checksums_is_refused_with_what_to_do(tiny_reference, tmp_path):
    out = _copy(tiny_reference, tmp_path)
    _strip_checksums(out / "store.zarr")
    # it is a faithful old store: zarr reads the same values from it
    assert_same_arrays(read_arrays(out / "store.zarr", COMPARED_ARRAYS), tiny_reference.arrays, "stripped: ")
    before = tree_digest(out)
    for args in (("run", tiny_reference.yaml, "--out", out, "--workers", "2"), ("report", out)):
        proc = run_cli(*args)
        assert proc.returncode == 2, describe(proc)
        message = flat(proc.stderr)
        assert "was written before rotorpipe checksummed its chunks" in message, message
        assert "--overwrite" in message and len(proc.stderr.strip().splitlines()) <= 3, describe(proc)
    assert tree_digest(out) == before


def test_debug_shows_the_traceback_of_a_fault_as_well_as_its_line(tiny_reference, tmp_path):
    out = _copy(tiny_reference, tmp_path)
    meta = out / "store.zarr" / "zarr.json"
    meta.write_bytes(meta.read_bytes()[:200])
    plain = run_cli("report", out)
    assert plain.returncode == EXIT_FAULT and "Traceback" not in plain.stderr, describe(plain)
    for proc in (run_cli("--debug", "report", out),
                 subprocess.run([str(ROTORPIPE), "report", str(out)], env={**cli_env(), DEBUG_ENV: "1"},
                                capture_output=True, text=True, timeout=CLI_TIMEOUT_S)):
        assert proc.returncode == EXIT_FAULT, describe(proc)
        assert "Traceback" in proc.stderr and "CorruptStore" in proc.stderr, describe(proc)
        assert flat(proc.stderr).endswith(flat(plain.stderr)), describe(proc)
