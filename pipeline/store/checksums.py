"""Per-chunk CRC32C checksums: the codecs every array of the store is written with.

Each chunk is encoded ``bytes -> zstd -> crc32c``: zarr's ``Crc32cCodec``
appends the CRC32C (4 bytes, little-endian) of the compressed chunk and checks
it on every read, so a flipped or truncated chunk raises instead of decoding
to wrong numbers. The zstd settings are zarr 3's defaults (level 0, no frame
checksum), so the compressed bytes, and every value read back, are those of a
store written without the checksum; only the 4 bytes per chunk are added.

Arrays are also written with ``write_empty_chunks``: zarr otherwise skips (or
deletes) a chunk that holds only the fill value, and then reads the fill value
back for a chunk file that is missing. With every chunk on disk, a chunk file
that should exist and does not is detectable (:mod:`pipeline.store.verify`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import google_crc32c
import zarr
from zarr.codecs import Crc32cCodec, ZstdCodec

#: Codec name of the checksum in an array's ``zarr.json`` (zarr v3 core codec "crc32c").
CHECKSUM_CODEC = "crc32c"
#: Bytes of the checksum at the end of a chunk file (the zarr v3 crc32c codec: a little-endian uint32).
CHECKSUM_BYTES = 4
#: zarr 3's default compressor settings (zarr.codecs.ZstdCodec defaults as of zarr 3.0: level 0,
#: no frame checksum), stated so the compressed bytes never change with zarr's defaults.
ZSTD_LEVEL = 0


def chunk_compressors() -> tuple[ZstdCodec, Crc32cCodec]:
    """The bytes-to-bytes codecs of every stored array: zstd, then the CRC32C of the result."""
    return ZstdCodec(level=ZSTD_LEVEL, checksum=False), Crc32cCodec()


#: Runtime configuration of every array the pipeline writes (not stored in the metadata).
WRITE_CONFIG = {"write_empty_chunks": True}


def create_checked_array(group: zarr.Group, name: str, **kwargs: Any) -> zarr.Array:
    """``group.create_array(name, ...)`` with the checksummed codecs and every chunk written."""
    return group.create_array(name, compressors=chunk_compressors(), config=WRITE_CONFIG, **kwargs)


def for_writing(array: zarr.Array) -> zarr.Array:
    """``array`` opened for writes that keep every chunk on disk, fill-valued or not."""
    return array.with_config(WRITE_CONFIG)


def has_checksum(codecs: list[dict[str, Any]]) -> bool:
    """True if an array's ``codecs`` (its ``zarr.json`` entry) end with the CRC32C codec."""
    return bool(codecs) and codecs[-1].get("name") == CHECKSUM_CODEC


def checksum_holds(chunk_file: Path) -> bool:
    """Whether the chunk file's last :data:`CHECKSUM_BYTES` are the CRC32C of the bytes before them,
    as zarr's ``Crc32cCodec`` writes and checks them; the same test a read makes, without decoding."""
    data = Path(chunk_file).read_bytes()
    if len(data) < CHECKSUM_BYTES:
        return False
    body, stored = data[:-CHECKSUM_BYTES], data[-CHECKSUM_BYTES:]
    return google_crc32c.value(body).to_bytes(CHECKSUM_BYTES, "little") == stored
