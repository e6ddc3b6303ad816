"""A read-once view of a store group: every array decoded at most once, then served from memory.

The report reads the sweep's arrays (``section``, ``status``, ``lyapunov``, ...) in several
sections; through a :class:`StoreReads` each is read from disk once. It serves what
``group[name][...]`` would (a numpy array instead of a zarr array, so ``[...]`` and indexing
work alike) and ``name in view``; a sub-group is served as its own read-once view. Only
for arrays that nothing rewrites while the view is in use (not the label arrays).
"""

from __future__ import annotations

import numpy as np
import zarr


class StoreReads:
    """Read-once view of ``group`` (see the module docstring)."""

    def __init__(self, group: zarr.Group):
        self.group = group
        self._nodes: dict[str, np.ndarray | StoreReads] = {}

    def __contains__(self, name: str) -> bool:
        return name in self._nodes or name in self.group

    def __getitem__(self, name: str) -> np.ndarray | StoreReads:
        if name not in self._nodes:
            node = self.group[name]
            self._nodes[name] = StoreReads(node) if isinstance(node, zarr.Group) else np.asarray(node[...])
        return self._nodes[name]
