"""Versions of rotorpipe and of the libraries that determine its numbers and artefacts."""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version

#: Distributions recorded in stores and manifests.
RECORDED = ("rotorpipe", "numpy", "numba", "llvmlite", "dask", "distributed", "zarr", "matplotlib")


def versions() -> dict[str, str]:
    """``{distribution: version}`` for :data:`RECORDED`, plus the Python version."""
    out = {"python": platform.python_version()}
    for name in RECORDED:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out
