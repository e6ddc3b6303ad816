"""Where numba caches the kernels: one folder per version of the kernel sources.

numba accepts a cached kernel when the file that defines it is unchanged (its time stamp and
size), whatever happened to the files it calls: after an edit of ``model.py`` a kernel of
``integrate.py`` would load from the cache with the old right-hand side compiled into it, and a
run would silently compute with the old arithmetic. Each version of the kernel sources therefore
gets its own cache folder, named by a hash of every module of this package; an edit of any of them
(an upgrade, a checkout of another commit) starts a fresh cache instead of reusing a stale one.

The folder is ``<base>/rotorkernel-<hash>``, with ``<base>`` the user's ``NUMBA_CACHE_DIR`` if set,
else this package's ``__pycache__`` (numba's own default place) when it is writable, else
``~/.cache/rotorpipe``. :func:`configure` puts it into ``NUMBA_CACHE_DIR`` before any kernel is
defined, so dask workers and batch jobs started from this process find the same folder.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

#: The environment variable numba reads for its cache folder (numba's "Environment variables" docs).
CACHE_ENV = "NUMBA_CACHE_DIR"
#: Name prefix of a cache folder of one version of the kernel sources.
PREFIX = "rotorkernel-"
#: Hex digits of the sources' SHA-256 kept in the folder name (64 bits: no collision in practice).
HASH_DIGITS = 16
PACKAGE = Path(__file__).resolve().parent


def source_hash(package: Path = PACKAGE) -> str:
    """SHA-256 (first :data:`HASH_DIGITS` hex digits) of every ``*.py`` file of ``package``, by name."""
    digest = hashlib.sha256()
    for path in sorted(package.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:HASH_DIGITS]


def default_base(package: Path = PACKAGE) -> str:
    """The package's ``__pycache__`` if the package folder is writable, else ``~/.cache/rotorpipe``."""
    if os.access(package, os.W_OK):
        return str(package / "__pycache__")
    return str(Path.home() / ".cache" / "rotorpipe")


def kernel_cache_dir(base: str | None, digest: str) -> str:
    """The cache folder of sources ``digest`` under ``base`` (None or "": :func:`default_base`).

    A ``base`` that already is that folder (set by a parent process) is kept as it is.
    """
    if base and Path(base).name == PREFIX + digest:
        return base
    return os.path.join(base or default_base(), PREFIX + digest)


def configure() -> str:
    """Point numba's cache at the folder of the current sources; returns it."""
    path = kernel_cache_dir(os.environ.get(CACHE_ENV), source_hash())
    os.environ[CACHE_ENV] = path
    if "numba" in sys.modules:  # numba read its configuration at import: set it there too
        from numba.core import config

        config.CACHE_DIR = path
    return path
