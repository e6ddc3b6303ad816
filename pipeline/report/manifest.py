"""Artefact files and ``manifest.json``: every artefact's SHA-256, the study and the versions.

Artefacts are written as UTF-8 bytes with no timestamps, and the manifest as
sorted, indented JSON, so the same store and software versions give the same
bytes.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from rotorkernel import STATE_VARS

from ..study.study import Study
from ..versions import versions

MANIFEST_NAME = "manifest.json"


def sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` as UTF-8 bytes (creating the directory); returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(text.encode("utf-8"))
    return path


def write_manifest(out: Path, study: Study, paths: list[Path]) -> Path:
    """Write ``out/manifest.json`` over the artefacts ``paths``; returns its path."""
    manifest = {
        "study": study.name,
        "identity_hash": study.identity_hash(),
        "study_definition": study.canonical(),
        "versions": versions(),
        "state_vars": list(STATE_VARS),
        "artefacts": {p.relative_to(out).as_posix(): sha256(p) for p in sorted(paths)},
    }
    return write_text(out / MANIFEST_NAME, json.dumps(manifest, indent=2, sort_keys=True) + "\n")


def verify_manifest(out: Path) -> list[str]:
    """Artefacts whose SHA-256 no longer matches the manifest (empty when all verify)."""
    out = Path(out)
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    return [name for name, digest in manifest["artefacts"].items()
            if not (out / name).is_file() or sha256(out / name) != digest]
