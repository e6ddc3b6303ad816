"""Repair of a store that failed verification, before ``run`` computes what it lacks.

Tasks are idempotent, so a damaged chunk of a sweep array is repaired by
withdrawing its segment's done flag: the run computes that segment again and
writes the same bytes. A damaged chunk of the census group likewise withdraws
its census segment's flag (``down_done`` or ``ensemble_done``); a downward
chain then goes on from that segment, writing the same bytes below it. Everything else in the store is either layout (the
metadata documents and coordinates ``prepare_store`` writes, the same bytes
for the same study) and is restored from a freshly created empty store, or
derived (detail trajectories, labels), which ``run`` rewrites anyway and is
removed. Only the root group's metadata cannot be restored: it holds the
study the data belong to.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import zarr

from .checksums import for_writing
from ..errors import CorruptStore
from ..plan.sweep import Plan
from .layout import create_store
from ..study.study import Study
from .segments import SegmentFlags, owner_of
from .verify import BadChunk, Verification, verify_store


@dataclass(frozen=True)
class Repair:
    """What :func:`repair_store` did.

    withdrawals : (flag, iz, ip, segment) of every done flag withdrawn (to be computed again),
        ``flag`` the path of a stage's done flags (``done``, ``census/down_done``).
    restored : layout files copied from a fresh empty store; removed : derived nodes deleted.
    bad : the damage it repaired, as verification found it.
    owners : the stages' done-flag declarations, in stage order (they word the message).
    """

    withdrawals: tuple[tuple[str, int, int, int], ...]
    restored: tuple[str, ...]
    removed: tuple[str, ...]
    bad: tuple[BadChunk, ...]
    owners: tuple[SegmentFlags, ...] = ()

    def withdrawn_of(self, flag: str) -> tuple[tuple[int, int, int], ...]:
        """(iz, ip, segment) withdrawn under the done flags ``flag``."""
        return tuple(w[1:] for w in self.withdrawals if w[0] == flag)

    @property
    def withdrawn(self) -> tuple[tuple[int, int, int], ...]:
        """(iz, ip, segment) withdrawn under the first stage's flags (the sweep's segments)."""
        return self.withdrawn_of(self.owners[0].flag) if self.owners else ()

    def describe(self) -> str:
        """One line: what was bad and what the run does about it (segments counted by what they are)."""
        first = self.bad[0].describe()
        more = f" and {len(self.bad) - 1} more" if len(self.bad) > 1 else ""
        counts: dict[str, int] = {}
        for o in self.owners:
            counts[o.what] = counts.get(o.what, 0) + len(self.withdrawn_of(o.flag))
        parts = [f"recomputing {n} {what}{'s' if n != 1 else ''}" for what, n in counts.items() if n]
        main = next(iter(counts), "segment")
        todo = parts.pop(0) if counts.get(main) else f"no {main} to recompute"
        fixes = [f"{len(self.restored)} layout file{'s' if len(self.restored) != 1 else ''} restored"] \
            if self.restored else []
        return f"store damaged ({first}{more}): {todo}" + "".join(f", {f}" for f in fixes + parts)


def root_damage(store: Path, verification: Verification) -> CorruptStore:
    """The refusal of a store whose root metadata (its study) is unreadable."""
    bad = next(b for b in verification.bad if b.node == "")
    return CorruptStore(f"{store}/{bad.key}: {bad.problem}: the store's study cannot be read, so its data "
                        f"cannot be trusted to belong to one; move {store} away, or run with --overwrite "
                        "to compute everything again")


def _withdraw(store: Path, segments: tuple[tuple[int, int, int], ...], flag: str) -> None:
    done = for_writing(zarr.open_array(str(store / flag), mode="r+", zarr_format=3))
    for index in segments:  # (iz, ip, segment), or (iz, ip) for per-cell flags
        done[index] = 0


def _withdrawal(bad: BadChunk, owners: tuple[SegmentFlags, ...]) -> tuple | None:
    """The done flag a bad chunk's repair withdraws, as (flag, iz, ip, segment); None if it has none."""
    owner = owner_of(bad.node, owners)
    if bad.index is None or owner is None or bad.node == owner.flag:
        return None
    return (owner.flag, *bad.index)


def _is_flag(node: str, owners: tuple[SegmentFlags, ...]) -> bool:
    """Whether ``node`` holds done flags (layout: restored, not recomputed)."""
    return any(node == o.flag for o in owners)


def repair_store(store: Path, study: Study, plan: Plan, verification: Verification) -> Repair:
    """Withdraw the done flags of damaged segments, restore damaged layout, remove damaged derived nodes.

    The caller holds the output lock and has checked the store's identity against ``study``.
    """
    if verification.root_damaged:
        raise root_damage(store, verification)
    restored, removed = [], []
    with tempfile.TemporaryDirectory(dir=store.parent, prefix=".layout-") as tmp:
        fresh = Path(tmp) / store.name
        create_store(fresh, study, plan)
        for bad in verification.bad:
            if bad.index is not None and not _is_flag(bad.node, verification.owners):
                continue  # a chunk under a stage's done flags: its segment is computed again
            if (fresh / bad.key).is_file():
                (store / bad.key).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(fresh / bad.key, store / bad.key)
                restored.append(bad.key)
            elif not (fresh / bad.node).exists() and bad.node not in removed:
                shutil.rmtree(store / bad.node, ignore_errors=True)
                removed.append(bad.node)
    withdrawals = []
    for owner in verification.owners:
        segments = verification.bad_segments_of(owner)
        if segments:
            _withdraw(store, segments, owner.flag)
            withdrawals.extend((owner.flag, *seg) for seg in segments)
    return Repair(tuple(withdrawals), tuple(restored), tuple(removed), verification.bad, verification.owners)


#: Verify-and-repair rounds before giving up: restoring an array's metadata can reveal its chunks' damage.
REPAIR_ROUNDS = 3


def repaired_store(store: Path, study: Study, plan: Plan, owners: tuple[SegmentFlags, ...]) -> Repair | None:
    """Verify the store and repair what is damaged (see :func:`repair_store`); None if nothing was.

    A sweep chunk stays damaged until its withdrawn segment is computed again, so
    verification is repeated only for damage not yet dealt with. ``owners``: the done-flag
    declarations of the study's stages, in stage order. :class:`CorruptStore`
    if the store was written without checksums or cannot be repaired.
    """
    repairs: list[Repair] = []
    dealt: set[tuple] = set()
    for _ in range(REPAIR_ROUNDS):
        verification = verify_store(store, owners)
        if verification.unchecked:
            raise unchecked_store(store, verification)
        new = tuple(b for b in verification.bad if _withdrawal(b, owners) not in dealt or _withdrawal(b, owners) is None)
        if not new:
            break
        repairs.append(repair_store(store, study, plan, replace(verification, bad=new)))
        dealt.update(filter(None, (_withdrawal(b, owners) for b in new)))
    else:
        raise CorruptStore(f"{store} is still damaged after {REPAIR_ROUNDS} repairs "
                           f"({new[0].describe()}); move it away, or run with --overwrite")
    if not repairs:
        return None
    return Repair(tuple(sorted(w for r in repairs for w in r.withdrawals)), tuple(k for r in repairs for k in r.restored),
                  tuple(n for r in repairs for n in r.removed), tuple(b for r in repairs for b in r.bad), tuple(owners))


def unchecked_store(store: Path, verification: Verification) -> CorruptStore:
    """The refusal of a store with arrays written without checksums (made before they existed)."""
    return CorruptStore(f"{store} has arrays without chunk checksums ({', '.join(verification.unchecked[:3])}"
                        f"{', ...' if len(verification.unchecked) > 3 else ''}): it was written by an older "
                        "rotorpipe and cannot be verified; run with --overwrite to compute it again")


def require_verified(store: Path, repair_command: str, owners: tuple[SegmentFlags, ...]) -> Verification:
    """Verify the store; :class:`CorruptStore` naming the first bad chunk and ``repair_command`` if it fails."""
    verification = verify_store(store, owners)
    if verification.unchecked:
        raise unchecked_store(store, verification)
    if verification.bad:
        more = f" and {len(verification.bad) - 1} more" if len(verification.bad) > 1 else ""
        raise CorruptStore(f"{store} fails verification: {verification.bad[0].describe()}{more}; "
                           f"nothing was written; `{repair_command}` repairs it")
    return verification
