"""The census of a sample of points with SIMD lanes and with the scalar kernel, back to back.

    python scripts/measure_census_lanes.py [jobs/paper-census.yaml] [--per-cell 2] [--seed 1]
                                           [--out results/paper-census]

Needs a finished census store (``rotorpipe run`` of the study). Draws ``--per-cell`` points of
every cell at random (seeded) and computes each point's census twice in this one process, as an
ensemble task does (:func:`pipeline.stages.census_tasks.point_census`): once as the pipeline does it (the
ensemble starts in SIMD lanes), once with the scalar kernel for the starts (one
:func:`rotorkernel.sweep` per start). The identification (orbit solves, continuations of tori and
chaotic sets) is the same in both. Same starts, same upward and downward records. Prints and writes ``census_lanes.json`` and ``.txt``
under ``--out``: CPU seconds per point in each mode, their ratio (total and median), whether both
modes find the same attractors (count, labels and periods), and the whole census stage without
lanes estimated as the stored ensemble seconds of the run times the sample's ratio.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import zarr

from pipeline.store.census import census_group
from pipeline.stages.census_tasks import census_context, point_census, point_inputs
from pipeline.study.study import load_study
from rotorkernel import sweep
from rotorkernel.ensemble import EnsembleResult


def scalar_members(ctx, starts, s, zeta0, p):
    """What :func:`rotorkernel.ensemble` returns for ``starts``, one scalar sweep per start."""
    n = ctx.numerics
    runs = [sweep(np.asarray(u0), [s], zeta0, p, ctx.model, steps_per_rev=n.steps_per_rev,
                  transient_revs=n.transient_revs, record_revs=n.record_revs, lyapunov=n.lyapunov,
                  max_steps_per_rev=n.max_steps_per_rev or n.steps_per_rev, tolerance=n.tolerance)
            for u0 in starts]
    return EnsembleResult(s=s, section=np.stack([r.section[0] for r in runs]),
                          final_state=np.stack([r.final_state[0] for r in runs]),
                          start_state=np.asarray(starts, dtype=np.float64),
                          status=np.array([r.status[0] for r in runs], dtype=np.int8),
                          lyapunov=np.array([r.lyapunov[0] for r in runs]),
                          steps_per_rev=np.array([r.steps_per_rev[0] for r in runs]),
                          error=np.array([r.error_estimate[0] for r in runs]),
                          converged=np.array([r.converged[0] for r in runs]),
                          steps=sum(int(r.steps) for r in runs))


def timed_census(ctx, records, starts, s, zeta0, p, scalar: bool):
    """(CPU seconds, [(label code, period)] of the attractors) of one point in one mode."""
    paths = dict(members=scalar_members) if scalar else {}
    cpu = time.process_time()
    found, _, _ = point_census(ctx, records, starts, s, zeta0, p, **paths)
    cpu = time.process_time() - cpu
    return cpu, sorted((a.kind, a.code, a.period) for a in found.attractors)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", nargs="?", default="jobs/paper-census.yaml")
    ap.add_argument("--per-cell", type=int, default=2, help="points drawn per cell (default 2)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=None, help="folder for census_lanes.json/.txt (default: the study's output)")
    args = ap.parse_args()

    study = load_study(args.study)
    store = str(Path(study.output) / "store.zarr")
    ctx = census_context(study)
    root = zarr.open_group(store, mode="r", zarr_format=3)
    down = census_group(store) if ctx.census.down else None
    out = Path(args.out or study.output)
    rng = np.random.default_rng(args.seed)
    s_grid = np.asarray(study.grid.s)
    seconds = np.asarray(census_group(store)["ensemble_seconds"][...])
    if np.isnan(seconds).any():
        raise SystemExit(f"{store}: the census is not finished ({int(np.isnan(seconds).sum())} ensemble "
                         "segments missing); run `rotorpipe run` on the study first")

    rows = []
    # Compile both paths before timing (the first call of each kernel compiles or loads it).
    records, starts = point_inputs(ctx, root, down, 0, 0, 0)
    for scalar in (False, True):
        timed_census(ctx, records, starts[:2], float(s_grid[0]), study.grid.zeta0[0], study.grid.p[0], scalar)
    for iz, zeta0 in enumerate(study.grid.zeta0):
        for ip, p in enumerate(study.grid.p):
            for i in sorted(rng.choice(len(s_grid), size=args.per_cell, replace=False)):
                s = float(s_grid[i])
                records, starts = point_inputs(ctx, root, down, iz, ip, int(i))
                lanes_cpu, lanes_found = timed_census(ctx, records, starts, s, zeta0, p, scalar=False)
                scalar_cpu, scalar_found = timed_census(ctx, records, starts, s, zeta0, p, scalar=True)
                rows.append({"zeta0": zeta0, "p": p, "s": s, "lanes_cpu_s": lanes_cpu, "scalar_cpu_s": scalar_cpu,
                             "attractors_lanes": len(lanes_found), "attractors_scalar": len(scalar_found),
                             "same_attractors": lanes_found == scalar_found})
                print(f"zeta0 {zeta0:<5} p {p:<4} s {s:<5} lanes {lanes_cpu:7.2f} s  scalar {scalar_cpu:7.2f} s  "
                      f"attractors {len(lanes_found)} / {len(scalar_found)}", flush=True)

    lanes_total = sum(r["lanes_cpu_s"] for r in rows)
    scalar_total = sum(r["scalar_cpu_s"] for r in rows)
    ratio = scalar_total / lanes_total
    stored = float(seconds.sum())
    summary = {"study": study.name, "points": len(rows), "seed": args.seed,
               "lanes_cpu_s": lanes_total, "scalar_cpu_s": scalar_total, "ratio_total": ratio,
               "ratio_median": float(np.median([r["scalar_cpu_s"] / r["lanes_cpu_s"] for r in rows])),
               "same_attractors": sum(r["same_attractors"] for r in rows),
               "stored_ensemble_seconds": stored, "estimated_scalar_ensemble_seconds": stored * ratio,
               "rows": rows}
    text = (f"{len(rows)} points, CPU: lanes {lanes_total:.1f} s, scalar {scalar_total:.1f} s, "
            f"ratio {ratio:.2f} (median per point {summary['ratio_median']:.2f}); same attractors at "
            f"{summary['same_attractors']} of {len(rows)} points\n"
            f"ensemble stage of the run: {stored:.0f} s of task time with lanes; without lanes about "
            f"{stored * ratio:.0f} s\n")
    print(text, end="")
    out.mkdir(parents=True, exist_ok=True)
    (out / "census_lanes.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out / "census_lanes.txt").write_text(text)


if __name__ == "__main__":
    main()
