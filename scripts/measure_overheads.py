"""The overheads of a run beside the sweep: cluster start-up, kernel compilation, report stage.

    python scripts/measure_overheads.py OUTPUT_OF_A_RUN [--repeats 3]

Measures, on this machine, the constants of :mod:`pipeline.commands.estimate`:

- first call of the sweep kernels in a fresh process (import included) with an empty numba
  cache (compilation) and with a filled one (loading), every damper exponent of jobs/paper.yaml;
- starting and closing the local dask cluster of 2 workers (``pipeline.execute.cluster.connect``);
- the report stage on ``OUTPUT_OF_A_RUN`` (a copy is used, so nothing there changes):
  classification per point and drawing plus saving per figure.

Prints medians of ``--repeats`` repetitions; nothing is written outside a temporary folder.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
from rotorkernel import sweep, static_state
for p in (0.5, 1.0, 2.0, 3.0):
    sweep(static_state(), [2.0], 0.05, p, steps_per_rev=600, transient_revs=1, record_revs=1,
          max_steps_per_rev=1200)
print(time.perf_counter() - t0)
"""


def first_call_seconds(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    res = subprocess.run([sys.executable, "-c", FIRST_CALL], env=env, capture_output=True, text=True, check=True)
    return float(res.stdout.strip().splitlines()[-1])


def compile_times(repeats: int) -> tuple[float, float]:
    cold, warm = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            cold.append(first_call_seconds(cache))
            warm.append(first_call_seconds(cache))
    return statistics.median(cold), statistics.median(warm)


def cluster_seconds(repeats: int) -> float:
    from pipeline.execute.cluster import connect
    from pipeline.study.study import load_study

    study = load_study(Path(__file__).resolve().parents[1] / "jobs" / "smoke.yaml")
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        with connect(study, workers=2):
            pass
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def report_seconds(output: Path) -> tuple[float, float, int, int]:
    """(seconds per classified point, seconds per figure drawn in this process, points, figures) on a
    copy of ``output``."""
    from pipeline.report.figures.catalogue import figure_jobs
    from pipeline.report.figures.jobs import FigureData, draw_job
    from pipeline.stages.classify import classify_store
    from pipeline.stages.detail import check_details
    from pipeline.store.layout import open_store, store_path, stored_study
    from pipeline.study.study import study_from_canonical

    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "copy"
        shutil.copytree(output / "store.zarr", copy / "store.zarr")
        group = open_store(store_path(copy), mode="r+")
        study = study_from_canonical(stored_study(group), copy)
        t0 = time.perf_counter()
        labels = classify_store(group, study)
        t_classify = time.perf_counter() - t0
        n_points = len(study.zeta0) * len(study.p) * len(study.s)
        t0 = time.perf_counter()
        data = FigureData(store_path(copy))
        drawn = [draw_job(job, data, study, labels) for job in figure_jobs(study, check_details(group, study))]
        n_fig = sum(d is not None for d in drawn)
        t_figures = time.perf_counter() - t0
    return t_classify / n_points, t_figures / max(n_fig, 1), n_points, n_fig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("output", type=Path, help="output directory of a run (holds store.zarr)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cold, warm = compile_times(args.repeats)
    print(f"kernels, first call in a fresh process: {cold:.2f} s with an empty numba cache, {warm:.2f} s from it")
    print(f"local cluster of 2 workers, start and close: {cluster_seconds(args.repeats):.2f} s")
    per_point, per_figure, n_points, n_fig = report_seconds(args.output)
    print(f"report: classification {per_point * 1e3:.2f} ms per point ({n_points} points), "
          f"{per_figure:.2f} s per figure ({n_fig} figures)")


if __name__ == "__main__":
    main()
