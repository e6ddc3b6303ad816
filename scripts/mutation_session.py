"""Helpers of scripts/mutation.sh: filter and sample a cosmic-ray session, summarise its results.

    python scripts/mutation_session.py sample SESSION N SEED
        keep the mutants that change behaviour in a way a float/array code path can
        express (drop bit-operator, floor-division, modulo and identity-comparison
        replacements, which on floats are type errors killed at once, and the removal
        of @njit decorators, which only makes a kernel slow); then keep a random sample
        of N of them (N = 0: all), reproducible from SEED.
    python scripts/mutation_session.py summary SESSION
        killed / total, and every survivor with its location and diff.
"""

from __future__ import annotations

import random
import sqlite3
import sys

#: Operators left out (see the module docstring).
DROPPED = ("BitAnd", "BitOr", "BitXor", "LShift", "RShift", "FloorDiv", "Mod", "_Is", "IsNot",
           "RemoveDecorator")


def sample(session: str, n: int, seed: int) -> None:
    db = sqlite3.connect(session)
    rows = db.execute("select job_id, operator_name from mutation_specs order by job_id").fetchall()
    kept = [j for j, op in rows if not any(d in op.split("/")[-1] for d in DROPPED)]
    if n and n < len(kept):
        kept = random.Random(seed).sample(kept, n)
    keep = set(kept)
    drop = [(j,) for j, _ in rows if j not in keep]
    db.executemany("delete from mutation_specs where job_id = ?", drop)
    db.executemany("delete from work_items where job_id = ?", drop)
    db.commit()
    print(f"{session}: {len(rows)} mutants generated, {len(keep)} kept")


def summary(session: str) -> None:
    db = sqlite3.connect(session)
    res = db.execute(
        "select s.module_path, s.start_pos_row, s.operator_name, r.test_outcome, r.worker_outcome, r.diff "
        "from mutation_specs s join work_results r using (job_id) order by s.start_pos_row").fetchall()
    killed = sum(1 for r in res if (r[3] or "").lower() == "killed")
    pending = db.execute("select count(*) from work_items").fetchone()[0] - len(res)
    module = res[0][0] if res else session
    print(f"{module}: {killed}/{len(res)} killed ({100.0 * killed / max(len(res), 1):.0f} %), {pending} not run")
    for path, row, op, outcome, worker, diff in res:
        if (outcome or "").lower() != "killed":
            change = [ln for ln in (diff or "").splitlines() if ln[:1] in "+-" and ln[:3] not in ("+++", "---")]
            print(f"  SURVIVED {path}:{row} {op} ({worker}) {' | '.join(change)}")


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "sample":
        sample(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
    elif cmd == "summary":
        summary(sys.argv[2])
    else:
        raise SystemExit(f"unknown command {cmd!r}: use sample or summary")
