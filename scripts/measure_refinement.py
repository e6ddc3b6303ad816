"""Fixed step against per-point step refinement on a study's grid, with the kernel alone.

    python scripts/measure_refinement.py [jobs/paper.yaml] [--processes 2] [--out results/numerics]

Runs every cell of the study twice, back to back: first with the fixed step
(``max_steps_per_rev = steps_per_rev``, restart from the initial state after a
divergence, as the pipeline did before refinement), then with refinement
(``max_steps_per_rev``, ``tolerance`` and ``after_divergence`` as given). One
cell chain per task, ``--processes`` worker processes (multiprocessing, no dask,
no store). Prints and writes (``refinement_<study>.json`` and ``.txt`` under
``--out``): diverged points of each pass, the points refinement refined with
their step counts, points whose error estimate stayed above the tolerance, the
wall time of each pass and the ratio of the processes' CPU time (less sensitive
to other load on the machine than wall time).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time
from decimal import Decimal
from pathlib import Path

import numpy as np
import yaml

from rotorkernel import (DIVERGED, MAX_STEPS_PER_REV, TOLERANCE, ModelParams, static_state,
                         sweep)


def s_values(spec: dict) -> list[float]:
    """The study's s grid, start + k step <= stop, in decimal (as the pipeline makes it)."""
    a, b, h = (Decimal(repr(float(spec[k]))) for k in ("start", "stop", "step"))
    return [float(a + k * h) for k in range(int((b - a) / h + Decimal("1e-9")) + 1)]


def cell_pass(job: tuple) -> dict:
    """One cell chain in one mode; returns its per-point outcome and the process CPU seconds."""
    mode, zeta0, p, s, u0, model, numerics, refinement = job
    kw = dict(steps_per_rev=numerics["steps_per_rev"], transient_revs=numerics["transient_revs"],
              record_revs=numerics["record_revs"], lyapunov=numerics.get("lyapunov", True))
    if mode == "fixed":
        kw.update(max_steps_per_rev=numerics["steps_per_rev"], after_divergence="initial")
    else:
        kw.update(refinement)
    cpu, wall = time.process_time(), time.perf_counter()
    r = sweep(np.array(u0), s, zeta0, p, ModelParams(**model), restart_state=np.array(u0), **kw)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    return {"mode": mode, "zeta0": zeta0, "p": p, "cpu_s": cpu, "wall_s": wall,
            "diverged": [float(x) for x in r.s[r.status == DIVERGED]],
            "refined": [[float(x), int(n)] for x, n in zip(r.s[r.refined], r.steps_per_rev[r.refined])],
            "unconverged": [[float(x), float(e)] for x, e in
                            zip(r.s[(r.status != DIVERGED) & ~r.converged],
                                r.error_estimate[(r.status != DIVERGED) & ~r.converged])],
            "status_counts": {int(k): int(v) for k, v in zip(*np.unique(r.status, return_counts=True))},
            "max_error": float(np.nanmax(np.where(np.isinf(r.error_estimate), np.nan, r.error_estimate)))}


def _warm_up() -> None:
    sweep(static_state(), [1.0], 0.05, 3.0, transient_revs=2, record_revs=1, max_steps_per_rev=1200)


def run_pass(pool, mode: str, jobs: list[tuple]) -> tuple[list[dict], float]:
    """All cells in ``mode``; returns their results (grid order) and the pass's wall seconds."""
    t = time.perf_counter()
    results = pool.map(cell_pass, [(mode, *j) for j in jobs], chunksize=1)
    return results, time.perf_counter() - t


def summary(study: str, fixed: list[dict], refined: list[dict], wall: dict, processes: int,
            refinement: dict) -> str:
    """The measurement as text."""
    cpu_f = sum(r["cpu_s"] for r in fixed)
    cpu_r = sum(r["cpu_s"] for r in refined)
    lines = [f"study {study}: {len(fixed)} cells, {processes} processes; refinement {refinement}",
             f"wall time: fixed {wall['fixed']:.1f} s, refined {wall['refined']:.1f} s, "
             f"ratio {wall['refined'] / wall['fixed']:.3f}",
             f"process CPU time: fixed {cpu_f:.1f} s, refined {cpu_r:.1f} s, ratio {cpu_r / cpu_f:.3f}",
             f"diverged points: fixed {sum(len(r['diverged']) for r in fixed)}, "
             f"refined {sum(len(r['diverged']) for r in refined)}",
             f"points refined: {sum(len(r['refined']) for r in refined)}; error estimate above tolerance: "
             f"fixed {sum(len(r['unconverged']) for r in fixed)}, "
             f"refined {sum(len(r['unconverged']) for r in refined)}", "",
             f"{'zeta0':>6} {'p':>4} {'div fixed':>9} {'div ref':>7} {'cpu ratio':>9}  refined points (s: steps/rev)"]
    for f, r in zip(fixed, refined, strict=True):
        pts = ", ".join(f"{s:g}:{n}" for s, n in r["refined"]) or "-"
        lines.append(f"{f['zeta0']:>6g} {f['p']:>4g} {len(f['diverged']):>9} {len(r['diverged']):>7} "
                     f"{r['cpu_s'] / f['cpu_s']:>9.3f}  {pts}")
    lines.append("")
    for f, r in zip(fixed, refined, strict=True):
        if f["diverged"] or r["diverged"] or r["unconverged"]:
            lines.append(f"zeta0={f['zeta0']:g} p={f['p']:g}: diverged fixed {f['diverged']}, "
                         f"refined {r['diverged']}; unconverged refined {r['unconverged']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", nargs="?", default="jobs/paper.yaml")
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--out", default="results/numerics")
    ap.add_argument("--max-steps-per-rev", type=int, default=MAX_STEPS_PER_REV)
    ap.add_argument("--tolerance", type=float, default=TOLERANCE)
    ap.add_argument("--cells", type=int, default=None, help="only the first N cells (a quick try)")
    args = ap.parse_args(argv)
    st = yaml.safe_load(Path(args.study).read_text())
    if st.get("initial_state", "static") != "static":
        u0 = [float(x) for x in st["initial_state"]]
    else:
        u0 = static_state().tolist()
    s = s_values(st["grid"]["s"])
    refinement = dict(max_steps_per_rev=args.max_steps_per_rev, tolerance=args.tolerance,
                      after_divergence="continue")
    jobs = [(float(z), float(p), s, u0, st.get("model", {}), st["numerics"], refinement)
            for z in st["grid"]["zeta0"] for p in st["grid"]["p"]][:args.cells]
    with mp.get_context("spawn").Pool(args.processes, initializer=_warm_up) as pool:
        pool.map(time.sleep, [0.1] * args.processes)
        fixed, wall_f = run_pass(pool, "fixed", jobs)
        refined, wall_r = run_pass(pool, "refined", jobs)
    wall = {"fixed": wall_f, "refined": wall_r}
    text = summary(st["name"], fixed, refined, wall, args.processes, refinement)
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"refinement_{st['name']}.txt").write_text(text + "\n")
    (out / f"refinement_{st['name']}.json").write_text(json.dumps(
        {"study": st["name"], "processes": args.processes, "refinement": refinement, "wall_s": wall,
         "fixed": fixed, "refined": refined}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
