"""What a stage's done flags cover: the declaration :mod:`pipeline.store.verify` and repair read.

A stage that writes segment chunks under done flags declares them as :class:`SegmentFlags`
(its ``verification`` member, :class:`pipeline.stages.base.Stage`). Verification then knows
which chunks must be on disk (those of segments whose flag is set, and every chunk of the
flags) and which segment a bad chunk belongs to; repair withdraws that segment's flag, so the
stage computes it again. Nothing here names a stage.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

#: Leading dimensions of arrays whose third chunk index is the segment.
SEGMENT_DIMS = (("zeta0", "p", "s"), ("zeta0", "p", "segment"))


@dataclass(frozen=True)
class SegmentFlags:
    """One done-flag array of a stage and the arrays whose segment chunks it covers.

    flag : path of the flags in the store (``done``, ``census/down_done``), dimensions
        (zeta0, p, segment), written (0) for every segment when the store is created.
    covers : whether an array path (never the flag itself) has its segment chunks under ``flag``;
        such an array's chunk (iz, ip, segment, ...) is along s exactly one segment of the plan.
    what : one segment in words, for a repair's message (``segment``, ``census segment``).
    required : arrays every store of the stage has: a missing metadata document is damage.
    per_cell : the flags have dimensions (zeta0, p) instead: one flag per cell, and a covered
        array's chunk (iz, ip, ...) belongs to the cell (iz, ip) (the orbits stage's cells).
    per_p : the flags have the dimension (p) only: one flag per p, and a covered array's chunk
        (ip, ...) belongs to p index ip (the chart stage's curves of one p).
    """

    flag: str
    covers: Callable[[str], bool]
    what: str
    required: tuple[str, ...] = ()
    per_cell: bool = False
    per_p: bool = False

    def owns(self, node: str) -> bool:
        """Whether ``node`` is the flag or an array it covers."""
        return node == self.flag or self.covers(node)


def owner_of(node: str, owners: tuple[SegmentFlags, ...]) -> SegmentFlags | None:
    """The first declaration of ``owners`` that owns ``node``; None if none does."""
    return next((o for o in owners if o.owns(node)), None)
