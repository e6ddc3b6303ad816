"""Add the orbits' section points and sizes to a store whose orbits group was written before they existed.

    python scripts/add_orbit_shapes.py STUDY.yaml STORE.zarr

For every cell whose orbits are done, each stored branch point (its state, s, the branch's
period and step count) is integrated once around its period
(:func:`rotorkernel.orbit_shape.orbit_shapes`, what the orbits stage now does after
:func:`rotorkernel.branches.cell_branches`), and the cell's chunks of ``point_section`` and
``point_size`` are written, checksummed. The arrays are created if the group lacks them; the
other arrays and the done flags are not touched; the consolidated metadata is written again.
Prints the seconds per cell.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import zarr

from pipeline.store.checksums import for_writing
from pipeline.store.meta import consolidate, drop_consolidated
from pipeline.store.orbits import GROUP, create_shape_arrays, shape_chunks
from pipeline.study.study import load_study
from rotorkernel.orbit_shape import orbit_shapes


def cell_shapes(g, iz: int, ip: int, zeta0: float, p: float, params):
    """(period, n_points) of the cell's stored branches and their shapes."""
    periods, counts = np.asarray(g["branch_period"][iz, ip]), np.asarray(g["branch_n_points"][iz, ip])
    steps, s, states = (np.asarray(g[n][iz, ip]) for n in ("branch_steps_per_rev", "point_s", "point_state"))
    branches, shapes = [], []
    for k in np.flatnonzero(periods >= 1):
        n = int(counts[k])
        branches.append((int(periods[k]), n))
        shapes.append(orbit_shapes(states[k, :n], s[k, :n], zeta0, p, params, period=int(periods[k]),
                                   steps_per_rev=int(steps[k])))
    return branches, shapes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study")
    ap.add_argument("store")
    args = ap.parse_args()
    study = load_study(args.study)
    root = zarr.open_group(args.store, mode="r+", zarr_format=3, use_consolidated=False)
    drop_consolidated(root)  # none stale while the group changes; written again at the end
    g = root[GROUP]
    max_points = g["point_s"].shape[-1]
    if "point_section" not in g:
        create_shape_arrays(g, max_points)
    done = np.asarray(g["done"][...]).astype(bool)
    for iz, zeta0 in enumerate(study.zeta0):
        for ip, p in enumerate(study.p):
            if not done[iz, ip]:
                print(f"zeta0 {zeta0:g}, p {p:g}: orbits not done, skipped", flush=True)
                continue
            t0 = time.perf_counter()
            branches, shapes = cell_shapes(g, iz, ip, float(zeta0), float(p), study.model.params)
            for name, values in shape_chunks(branches, shapes, max_points).items():
                for_writing(g[name])[iz, ip] = values
            print(f"zeta0 {zeta0:g}, p {p:g}: {sum(n for _, n in branches)} points, "
                  f"{time.perf_counter() - t0:.1f} s", flush=True)
    consolidate(args.store)


if __name__ == "__main__":
    main()
