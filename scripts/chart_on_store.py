"""Compute the chart stage's curves on a store whose orbits are already computed, and time them.

Usage: python scripts/chart_on_store.py STUDY.yaml [--workers N] [--p-index I ...] [--report DIR]

STUDY has an ``orbits.chart`` section and its output is a store whose orbits group is complete
(e.g. a copy of a finished paper + orbits run). The chart group is created if the store lacks
it; every pending p is computed by the stage's own task function in a process pool (one task
per p), and the wall time of each task and of the whole is printed. With ``--report DIR`` it
then writes stability_chart.json and the chart figure (chart.png, chart.svg) into DIR.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from concurrent.futures import ProcessPoolExecutor

import zarr

from pipeline.report.chart import chart_data, has_chart, write_chart_report
from pipeline.report.figures.chart import chart_figure
from pipeline.report.figures.style import save_figure
from pipeline.stages.chart import ChartStage
from pipeline.store.chart import GROUP, create_chart
from pipeline.store.layout import store_path
from pipeline.study.study import load_study


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("study")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--p-index", type=int, nargs="*")
    ap.add_argument("--report", type=Path)
    args = ap.parse_args()
    study = load_study(args.study)
    path = store_path(study.output)
    root = zarr.open_group(str(path), mode="r+", zarr_format=3, use_consolidated=False)
    if GROUP not in root:
        create_chart(root, study)
    stage = ChartStage()
    pending = stage.pending(study, path)
    if args.p_index:
        pending = type(pending)([i for i in pending.work if i in args.p_index], len(args.p_index), pending.n_total)
    tasks = stage.tasks(study, path, pending)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        futures = [(t, pool.submit(t.fn, *t.args)) for t in tasks]
        for t, f in futures:
            r = f.result()
            print(f"{t.what}: {r.n_curves} curves, {r.n_points} points, {r.kernel_seconds:.1f} s", flush=True)
    print(f"chart: {len(tasks)} tasks on {args.workers} processes in {time.perf_counter() - t0:.1f} s", flush=True)
    if args.report is not None and has_chart(root, study):
        args.report.mkdir(parents=True, exist_ok=True)
        write_chart_report(root, study, args.report)
        fig = chart_figure(chart_data(root, study), study.p, study.zeta0, study.orbits.chart.zeta0_range,
                           study.orbits.cell_range(study.s))
        save_figure(fig, args.report / "chart")
        print(f"wrote {args.report}/stability_chart.json and chart.png, chart.svg")


if __name__ == "__main__":
    main()
