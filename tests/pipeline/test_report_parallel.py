"""The report's figures drawn in a process pool: the same files as drawn one by one, the store read once."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.report.figures.catalogue import figure_jobs
from pipeline.report.figures.pool import FigurePool
from pipeline.report.workers import SERIAL_FIGURES, figure_count, figure_workers
from pipeline.stages.classify import classify_points, classify_store
from pipeline.stages.detail import check_details
from pipeline.store.layout import open_store, store_path, stored_study
from pipeline.store.reads import StoreReads
from pipeline.study.study import study_from_canonical

ROTORPIPE = str(Path(sys.executable).parent / "rotorpipe")


def _drawn(path, workers: int):
    group = open_store(path, mode="r")
    study = study_from_canonical(stored_study(group), path.parent)
    labels = classify_points(group, study)
    with FigurePool(path, workers) as pool:
        pids = {pool.submit(os.getpid).result() for _ in range(4)}
        drawn = [f.result() for f in pool.draw(figure_jobs(study, check_details(group, study)), study, labels)]
    return drawn, pids


def test_figures_drawn_in_parallel_are_byte_identical_to_serial_ones(smoke_run, tmp_path):
    copy = tmp_path / "smoke"
    shutil.copytree(smoke_run, copy)
    path = store_path(copy)
    serial, serial_pids = _drawn(path, 1)
    parallel, parallel_pids = _drawn(path, 2)
    assert serial_pids == {os.getpid()}
    assert os.getpid() not in parallel_pids  # drawn in other processes
    assert len(serial) == len(parallel) == len(list((smoke_run / "figures").glob("fig*.png")))
    for number, (a, b) in enumerate(zip(serial, parallel), start=3):
        assert a.caption == b.caption, number
        assert a.png == b.png, f"fig{number:02d}.png differs"
        assert a.svg == b.svg, f"fig{number:02d}.svg differs"
        # and the files the run wrote are these bytes
        assert (smoke_run / "figures" / f"fig{number:02d}.png").read_bytes() == a.png
        assert (smoke_run / "figures" / f"fig{number:02d}.svg").read_bytes() == a.svg


def test_a_worker_error_reaches_the_caller(smoke_run, tmp_path):
    """A figure job that fails in a worker raises its own error in this process (no silent gap)."""
    copy = tmp_path / "smoke"
    shutil.copytree(smoke_run, copy)
    path = store_path(copy)
    group = open_store(path, mode="r")
    study = study_from_canonical(stored_study(group), copy)
    labels = classify_points(group, study)
    jobs = figure_jobs(study, check_details(group, study))
    shutil.rmtree(path / "section")  # the bifurcation figures cannot be read any more
    with FigurePool(path, 2) as pool:
        futures = pool.draw(jobs[:1], study, labels)
        with pytest.raises(KeyError):
            futures[0].result()


def test_store_reads_decode_each_array_once(smoke_run, tmp_path):
    copy = tmp_path / "smoke"
    shutil.copytree(smoke_run / "store.zarr", copy / "store.zarr")
    group = open_store(store_path(copy), mode="r+")
    reads = StoreReads(group)
    first = reads["section"]
    np.testing.assert_array_equal(first, np.asarray(group["section"][...]))
    assert "section" in reads and "no such array" not in reads
    shutil.rmtree(copy / "store.zarr" / "section" / "c")  # the chunks are gone from disk ...
    assert reads["section"] is first  # ... and not read again
    assert np.isnan(np.asarray(group["section"][...])).all()  # (a fresh read sees the fill value)


def test_classify_points_writes_nothing_and_matches_classify_store(smoke_run, tmp_path):
    copy = tmp_path / "smoke"
    shutil.copytree(smoke_run / "store.zarr", copy / "store.zarr")
    group = open_store(store_path(copy), mode="r+")
    study = study_from_canonical(stored_study(group), copy)
    before = {p.relative_to(copy).as_posix(): p.read_bytes() for p in sorted(copy.rglob("*")) if p.is_file()}
    pure = classify_points(StoreReads(group), study)
    after = {p.relative_to(copy).as_posix(): p.read_bytes() for p in sorted(copy.rglob("*")) if p.is_file()}
    assert after == before
    stored = classify_store(group, study)
    for name in ("code", "period", "creeping", "spread", "recurrence", "band_k", "band_width"):
        np.testing.assert_array_equal(getattr(pure, name), getattr(stored, name), err_msg=name)
    np.testing.assert_array_equal(np.asarray(group["label"][...]), pure.code)
    np.testing.assert_array_equal(np.asarray(group["band_width"][...]), pure.band_width)


def test_report_drawn_from_a_directory_holding_another_pipeline_package(chart_demo_run, tmp_path):
    """The workers import this rotorpipe, not a ``pipeline`` package in the working directory. (The
    chart demo's report has more figures than a report draws in its own process.)"""
    demo, _ = chart_demo_run
    study = study_from_canonical(stored_study(open_store(store_path(demo), mode="r")), demo)
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one core here: every report is drawn in the command's own process, without workers")
    assert figure_workers(study) > 1
    copy = tmp_path / "demo"
    shutil.copytree(demo, copy)
    shutil.rmtree(copy / "figures")
    elsewhere = tmp_path / "elsewhere"
    for package in ("pipeline", "pipeline/report", "pipeline/report/figures"):  # an older checkout, say
        (elsewhere / package).mkdir(parents=True)
        (elsewhere / package / "__init__.py").write_text('"""Another package of the same name."""\n')
    (elsewhere / "pipeline/report/figures/catalogue.py").write_text('"""No figure jobs here."""\n')
    res = subprocess.run([ROTORPIPE, "report", str(copy)], cwd=elsewhere, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    for png in sorted((demo / "figures").glob("fig*.*")):
        assert (copy / "figures" / png.name).read_bytes() == png.read_bytes(), png.name


def test_small_reports_are_drawn_in_the_commands_process_and_large_ones_by_workers(smoke_run):
    from pipeline.study.study import load_study

    smoke = study_from_canonical(stored_study(open_store(store_path(smoke_run), mode="r")), smoke_run)
    assert figure_count(smoke) <= SERIAL_FIGURES and figure_workers(smoke) == 1
    assert figure_workers(None) == 1
    paper = load_study(Path(__file__).resolve().parents[2] / "jobs" / "paper.yaml")
    assert figure_count(paper) > SERIAL_FIGURES
    assert figure_workers(paper) == len(os.sched_getaffinity(0))
