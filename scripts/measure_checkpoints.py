"""What the refinement rule's transient checkpoints decide on a computed study, point by point.

    python scripts/measure_checkpoints.py STORE [--processes 2] [--out results/numerics]

For every point of the sweep in ``STORE`` (a run's ``store.zarr``) and every refinement level up to
the one it kept, the point is integrated again from its stored start state in runs of ``GRID``
revolutions chained by hand, and the one-revolution error estimate (that of
:func:`rotorkernel.refine.step_error`) is taken after each, up to the Lyapunov companion's start.
Prints, and writes to ``checkpoints_<study>.txt`` under ``--out``:

- the kept attempts that miss the tolerance at one of the rule's checkpoints (revolution
  CHECK_FIRST and every CHECK_EVERY after it): there the rule's outcome changed; and those that
  miss it anywhere on the finer grid;
- the failing attempts (levels below the kept one), the first grid revolution each misses the
  tolerance at, and the share of their steps that stopping there saves, for the rule's checkpoints
  and for two other schedules.

``checkpoints_<study>.json`` holds every estimate of the refined points and of any kept attempt that
misses the tolerance somewhere on the grid.

The store's study must have the default transient and record (1000 and 100 revolutions) with the
Lyapunov companion on; its steps per revolution, tolerance and model are read from the store.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
from pathlib import Path

import numpy as np
import zarr

from rotorkernel import ModelParams, sweep
from rotorkernel.integrate import LYAPUNOV_WARMUP_REVS
from rotorkernel.refine import CHECK_EVERY, CHECK_FIRST
from rotorkernel.status import OK

TRANSIENT, RECORD = 1000, 100  # the study's numerics (checked against the store's study below)
ALONE = TRANSIENT - LYAPUNOV_WARMUP_REVS  # the transient's revolutions before the companion
GRID = 100  # revolutions between the measured estimates: the rule's checkpoints lie on this grid


def checkpoint_errors(job: tuple) -> dict:
    """Estimates after every GRID revolutions of every level up to the kept one, for one point
    (the list ends with inf where a run diverged)."""
    zeta0, p, s, start, used, n0, tolerance, model = job
    params = ModelParams(**model)
    levels, n = [], n0
    while n <= used:
        u, errs = np.array(start), []
        for _ in range(GRID, ALONE, GRID):
            r = sweep(u, [s], zeta0, p, params, steps_per_rev=n, max_steps_per_rev=n, transient_revs=GRID - 1,
                      record_revs=1, lyapunov=False, tolerance=1.0)
            if r.status[0] != OK:
                errs.append(float("inf"))
                break
            errs.append(float(r.error_estimate[0]))
            u = r.final_state[0]
        levels.append({"steps_per_rev": n, "errors": errs})
        n *= 2
    return {"zeta0": zeta0, "p": p, "s": s, "used": used, "levels": levels, "tolerance": tolerance}


def _misses(errs: list[float], revs, tol: float) -> int | None:
    """The first of ``revs`` (grid revolutions) where the estimate misses ``tol`` (or the run had
    diverged by then: its revolution), None if none."""
    for r in revs:
        i = r // GRID - 1
        if i >= len(errs) or not errs[i] <= tol:
            return min(r, len(errs) * GRID)
    return None


def summary(points: list[dict]) -> list[str]:
    """The report's lines."""
    rule = list(range(CHECK_FIRST, ALONE, CHECK_EVERY))
    schedules = {f"the rule's {rule}": rule, f"every {GRID}": list(range(GRID, ALONE, GRID)),
                 f"{CHECK_FIRST} alone": [CHECK_FIRST]}
    full = TRANSIENT + RECORD
    kept_rule, kept_grid, first_at, saved, total, failing = [], [], {}, dict.fromkeys(schedules, 0), 0, 0
    for pt in points:
        tol = pt["tolerance"]
        *below, kept = pt["levels"]
        if _misses(kept["errors"], rule, tol) is not None:
            kept_rule.append(pt)
        if _misses(kept["errors"], schedules[f"every {GRID}"], tol) is not None:
            kept_grid.append(pt)
        for lv in below:
            failing += 1
            total += lv["steps_per_rev"] * full
            first = _misses(lv["errors"], schedules[f"every {GRID}"], tol)
            key = "the end only" if first is None else f"revolution {first}"
            first_at[key] = first_at.get(key, 0) + 1
            for name, revs in schedules.items():
                stop = _misses(lv["errors"], revs, tol)
                saved[name] += 0 if stop is None else lv["steps_per_rev"] * (full - stop)
    refined = sum(1 for pt in points if len(pt["levels"]) > 1)
    lines = [f"points: {len(points)}, refined: {refined}, failing attempts (levels below the kept one): {failing}",
             f"kept attempts that miss the tolerance at a checkpoint of the rule {rule}: {len(kept_rule)}",
             f"kept attempts that miss it somewhere on the grid of every {GRID} revolutions: {len(kept_grid)}"]
    lines += [f"  zeta0 {pt['zeta0']:g}, p {pt['p']:g}, s {pt['s']:g} at {pt['used']} steps: "
              + ", ".join(f"{e:.2e}" for e in pt["levels"][-1]["errors"]) for pt in kept_grid]
    lines.append("first grid revolution at which a failing attempt misses the tolerance:")
    order = sorted(first_at, key=lambda k: (k == "the end only", int(k.split()[-1]) if k[0] == "r" else 0))
    lines += [f"  {k}: {first_at[k]}" for k in order]
    if total:
        lines.append(f"failing attempts' steps (one lane each): {total:.3e}; the share saved by stopping at")
        lines += [f"  {name}: {100 * v / total:.0f} % (checks cost {100 * 3 * len(schedules[name]) / full:.1f} % "
                  f"of a point)" for name, v in saved.items()]
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store", type=Path)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("results/numerics"))
    ap.add_argument("--name", default="paper", help="the study's name in the output files")
    a = ap.parse_args()
    if CHECK_FIRST % GRID or CHECK_EVERY % GRID:
        raise SystemExit(f"the rule's checkpoints ({CHECK_FIRST} + k {CHECK_EVERY}) are off the {GRID}-revolution grid")
    g = zarr.open_group(str(a.store), mode="r")
    study = g.attrs["rotorpipe"]["study"]
    numerics, model = study["numerics"], study["model"]
    if (numerics["transient_revs"], numerics["record_revs"], numerics["lyapunov"]) != (TRANSIENT, RECORD, True):
        raise SystemExit(f"the store's numerics {numerics} are not transient_revs {TRANSIENT}, record_revs {RECORD} "
                         "with the Lyapunov companion on")
    n0, tolerance = int(numerics["steps_per_rev"]), float(numerics["tolerance"])
    z, p, s = g["zeta0"][:], g["p"][:], g["s"][:]
    used, start, status = g["steps_per_rev"][:], g["start_state"][:], g["status"][:]
    jobs = [(float(z[i]), float(p[j]), float(s[k]), start[i, j, k], int(used[i, j, k]), n0, tolerance, model)
            for i in range(z.size) for j in range(p.size) for k in range(s.size) if status[i, j, k] == OK]
    with mp.get_context("spawn").Pool(a.processes) as pool:
        points = pool.map(checkpoint_errors, jobs, chunksize=8)
    lines = summary(points)
    print("\n".join(lines))
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / f"checkpoints_{a.name}.txt").write_text("\n".join(lines) + "\n")
    # the refined points and any kept attempt that misses the tolerance on the grid, with every estimate
    detail = [pt for pt in points if len(pt["levels"]) > 1
              or _misses(pt["levels"][-1]["errors"], range(GRID, ALONE, GRID), pt["tolerance"]) is not None]
    (a.out / f"checkpoints_{a.name}.json").write_text(json.dumps(detail))


if __name__ == "__main__":
    main()
