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
from .verify import (CENSUS_DONE_FLAGS, CENSUS_PREFIX, ORBITS_DONE, BadChunk, Verification, census_flag, is_census,
                     is_orbits, verify_store)


@dataclass(frozen=True)
class Repair:
    """What :func:`repair_store` did.

    withdrawn : (iz, ip, segment) whose done flags were withdrawn (to be computed again).
    census_withdrawn : (flag, iz, ip, segment) of the census group's segments withdrawn, flag
        ``down_done`` or ``ensemble_done``.
    restored : layout files copied from a fresh empty store; removed : derived nodes deleted.
    bad : the damage it repaired, as verification found it.
    """

    withdrawn: tuple[tuple[int, int, int], ...]
    restored: tuple[str, ...]
    removed: tuple[str, ...]
    bad: tuple[BadChunk, ...]
    census_withdrawn: tuple[tuple[str, int, int, int], ...] = ()
    orbits_withdrawn: tuple[tuple[int, int], ...] = ()

    def describe(self) -> str:
        """One line: what was bad and what the run does about it."""
        first = self.bad[0].describe()
        more = f" and {len(self.bad) - 1} more" if len(self.bad) > 1 else ""
        todo = f"recomputing {len(self.withdrawn)} segment{'s' if len(self.withdrawn) != 1 else ''}" \
            if self.withdrawn else "no segment to recompute"
        fixes = [f"{len(self.restored)} layout file{'s' if len(self.restored) != 1 else ''} restored"] \
            if self.restored else []
        n = len(self.census_withdrawn)
        fixes += [f"recomputing {n} census segment{'s' if n != 1 else ''}"] if n else []
        n = len(self.orbits_withdrawn)
        fixes += [f"recomputing {n} orbit cell{'s' if n != 1 else ''}"] if n else []
        return f"store damaged ({first}{more}): {todo}" + "".join(f", {f}" for f in fixes)


def root_damage(store: Path, verification: Verification) -> CorruptStore:
    """The refusal of a store whose root metadata (its study) is unreadable."""
    bad = next(b for b in verification.bad if b.node == "")
    return CorruptStore(f"{store}/{bad.key}: {bad.problem}: the store's study cannot be read, so its data "
                        f"cannot be trusted to belong to one; move {store} away, or run with --overwrite "
                        "to compute everything again")


def _withdraw(store: Path, segments: tuple[tuple[int, int, int], ...], flag: str = "done") -> None:
    done = for_writing(zarr.open_array(str(store / flag), mode="r+", zarr_format=3))
    for iz, ip, seg in segments:
        done[iz, ip, seg] = 0


def _withdrawal(bad: BadChunk) -> tuple | None:
    """The done flag a bad chunk's repair withdraws, as (flag, iz, ip, segment); None if it has none."""
    if bad.index is None or _is_flag(bad.node):
        return None
    if is_orbits(bad.node):
        return (ORBITS_DONE, *bad.index[:2])
    return (census_flag(bad.node) if is_census(bad.node) else "done", *bad.index)


def _is_flag(node: str) -> bool:
    """Whether ``node`` holds done flags (layout: restored, not recomputed)."""
    return node in ("done", ORBITS_DONE) or (is_census(node) and node.removeprefix(CENSUS_PREFIX) in CENSUS_DONE_FLAGS)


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
            if bad.index is not None and not _is_flag(bad.node):
                continue  # a sweep or census chunk: its segment is computed again
            if (fresh / bad.key).is_file():
                (store / bad.key).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(fresh / bad.key, store / bad.key)
                restored.append(bad.key)
            elif not (fresh / bad.node).exists() and bad.node not in removed:
                shutil.rmtree(store / bad.node, ignore_errors=True)
                removed.append(bad.node)
    _withdraw(store, verification.bad_segments)
    census = []
    for flag in CENSUS_DONE_FLAGS:
        segments = verification.bad_census_segments(flag)
        if segments:
            _withdraw(store, segments, CENSUS_PREFIX + flag)
            census.extend((flag, *seg) for seg in segments)
    cells = verification.bad_orbit_cells
    if cells:
        done = for_writing(zarr.open_array(str(store / ORBITS_DONE), mode="r+", zarr_format=3))
        for iz, ip in cells:
            done[iz, ip] = 0
    return Repair(verification.bad_segments, tuple(restored), tuple(removed), verification.bad, tuple(census), cells)


#: Verify-and-repair rounds before giving up: restoring an array's metadata can reveal its chunks' damage.
REPAIR_ROUNDS = 3


def repaired_store(store: Path, study: Study, plan: Plan) -> Repair | None:
    """Verify the store and repair what is damaged (see :func:`repair_store`); None if nothing was.

    A sweep chunk stays damaged until its withdrawn segment is computed again, so
    verification is repeated only for damage not yet dealt with. :class:`CorruptStore`
    if the store was written without checksums or cannot be repaired.
    """
    repairs: list[Repair] = []
    dealt: set[tuple] = set()
    for _ in range(REPAIR_ROUNDS):
        verification = verify_store(store)
        if verification.unchecked:
            raise unchecked_store(store, verification)
        new = tuple(b for b in verification.bad if _withdrawal(b) is None or _withdrawal(b) not in dealt)
        if not new:
            break
        repairs.append(repair_store(store, study, plan, replace(verification, bad=new)))
        dealt.update(filter(None, map(_withdrawal, new)))
    else:
        raise CorruptStore(f"{store} is still damaged after {REPAIR_ROUNDS} repairs "
                           f"({new[0].describe()}); move it away, or run with --overwrite")
    if not repairs:
        return None
    return Repair(tuple(sorted(w for r in repairs for w in r.withdrawn)), tuple(k for r in repairs for k in r.restored),
                  tuple(n for r in repairs for n in r.removed), tuple(b for r in repairs for b in r.bad),
                  tuple(sorted(w for r in repairs for w in r.census_withdrawn)),
                  tuple(sorted({w for r in repairs for w in r.orbits_withdrawn})))


def unchecked_store(store: Path, verification: Verification) -> CorruptStore:
    """The refusal of a store with arrays written without checksums (made before they existed)."""
    return CorruptStore(f"{store} has arrays without chunk checksums ({', '.join(verification.unchecked[:3])}"
                        f"{', ...' if len(verification.unchecked) > 3 else ''}): it was written by an older "
                        "rotorpipe and cannot be verified; run with --overwrite to compute it again")


def require_verified(store: Path, repair_command: str) -> Verification:
    """Verify the store; :class:`CorruptStore` naming the first bad chunk and ``repair_command`` if it fails."""
    verification = verify_store(store)
    if verification.unchecked:
        raise unchecked_store(store, verification)
    if verification.bad:
        more = f" and {len(verification.bad) - 1} more" if len(verification.bad) > 1 else ""
        raise CorruptStore(f"{store} fails verification: {verification.bad[0].describe()}{more}; "
                           f"nothing was written; `{repair_command}` repairs it")
    return verification
