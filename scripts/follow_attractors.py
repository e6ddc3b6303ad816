"""Follow every attractor the census found at one point for many revolutions, window by window.

    python scripts/follow_attractors.py [jobs/paper-census.yaml] --zeta0 0.05 --p 2 --s 3.15
                                        [--revs 40000] [--window 1000]

Needs a census store (``rotorpipe run`` of the study). Starts one lane per stored attractor from
the last state of its representative's section and integrates all of them together
(:func:`rotorkernel.ensemble`, the study's steps per revolution, no step refinement, as the
census's continuations) for ``--revs`` revolutions. Prints, per attractor, the labels and the range
of sizes over successive ``--window``-revolution windows (the strict classifier on each window),
then for every pair whether the last window of one lies on the whole orbit of the other
(:func:`rotorkernel.attractors.visited_by`, the rule the census merges continuations with). Two
groups that are arcs of one slowly rotating torus wander over the same sizes and end up on each
other's orbits; two distinct attractors keep apart.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from pipeline.store.census import census_group
from pipeline.study.grid import grid_index, nearest_text
from pipeline.study.study import load_study
from rotorkernel import ensemble
from rotorkernel.attractors import visited_by
from rotorkernel.classify import classify_section, label_text, section_features


def point_index(values: tuple[float, ...], value: float, name: str) -> int:
    """Index of ``value`` on the study's grid ``values``; exits naming the nearest ones if absent."""
    i = grid_index(values, value)
    if i is None:
        raise SystemExit(f"--{name} {value:g} is not on the study's grid; nearest: {nearest_text(values, value)}")
    return i


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", nargs="?", default="jobs/paper-census.yaml")
    ap.add_argument("--zeta0", type=float, required=True)
    ap.add_argument("--p", type=float, required=True)
    ap.add_argument("--s", type=float, required=True)
    ap.add_argument("--revs", type=int, default=40000, help="revolutions to follow (default 40000)")
    ap.add_argument("--window", type=int, default=1000, help="revolutions per classified window (default 1000)")
    args = ap.parse_args()
    if args.revs < 2 * args.window or args.window < 100:
        raise SystemExit("--revs must be at least twice --window, and --window at least 100")

    study = load_study(args.study)
    store = str(Path(study.output) / "store.zarr")
    iz = point_index(study.grid.zeta0, args.zeta0, "zeta0")
    ip = point_index(study.grid.p, args.p, "p")
    i = point_index(study.grid.s, args.s, "s")
    g = census_group(store)
    n = int(g["n_attractors"][iz, ip, i])
    if n < 1:
        raise SystemExit(f"{store}: no census at zeta0 {args.zeta0:g}, p {args.p:g}, s {args.s:g}")
    sections = np.asarray(g["attractor_section"][iz, ip, i, :n])
    shares = np.asarray(g["attractor_share"][iz, ip, i, :n])
    starts = np.ascontiguousarray(sections[:, -1, :])
    settings = study.classify.settings
    n_steps = study.numerics.steps_per_rev
    r = ensemble(starts, args.s, args.zeta0, args.p, study.model.params, steps_per_rev=n_steps,
                 transient_revs=0, record_revs=args.revs, lyapunov=False, max_steps_per_rev=n_steps)

    print(f"zeta0 {args.zeta0:g}, p {args.p:g}, s {args.s:g}: {n} attractors followed for {args.revs} "
          f"revolutions ({n_steps} steps each), windows of {args.window}")
    windows = args.revs // args.window
    for a in range(n):
        cs = [classify_section(r.section[a, w * args.window:(w + 1) * args.window], np.nan, settings)
              for w in range(windows)]
        labels = sorted({label_text(int(c.code), int(c.period)) for c in cs})
        sizes = [c.spread for c in cs]
        stored = classify_section(sections[a], np.nan, settings)
        print(f"  {a}: stored {label_text(int(stored.code), int(stored.period))}, size {stored.spread:.3f}, "
              f"share {shares[a]:.3f}; windows: {', '.join(labels)}; size {min(sizes):.3f} to {max(sizes):.3f}, "
              f"last {sizes[-1]:.3f}")
    orbits = [section_features(r.section[a]) for a in range(n)]
    last = [o[-args.window:] for o in orbits]
    periods = [int(classify_section(r.section[b, -args.window:], np.nan, settings).period) for b in range(n)]
    print("  last window of row on the orbit of column (scale of the column's orbit from its last "
          "window's period; 0: as a torus):")
    for a in range(n):
        marks = ["·" if a == b else ("yes" if visited_by(last[a], orbits[b], periods[b]) else "no")
                 for b in range(n)]
        print(f"  {a:>2}: " + " ".join(f"{m:>3}" for m in marks))


if __name__ == "__main__":
    main()
