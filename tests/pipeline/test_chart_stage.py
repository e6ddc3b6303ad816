"""The chart stage on a real store (jobs/chart-demo.yaml: 2 cells, the doubling near s = 0.51 continued
in zeta0 0.04 to 0.07): resume, a real dask cluster against the serial run, idempotent rewrite, the curve
against independently solved orbits, verify and repair, stability_chart.json and the figure."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import zarr

from pipeline.plan.sweep import cells, plan
from pipeline.report.chart import CHART_JSON, chart_data, has_chart, write_chart_report
from pipeline.report.figures.chart import chart_figure
from pipeline.stages.base import Pending
from pipeline.stages.chart import ChartStage, run_chart_p
from pipeline.stages.orbits import orbits_context, run_orbit_cell
from pipeline.stages.sweep import SweepStage
from pipeline.stages.registry import segment_flags, study_stages
from pipeline.store.chart import CHART_SEGMENTS, DONE, GROUP, read_curves, write_p
from pipeline.store.checksums import for_writing
from pipeline.store.layout import open_store, prepare_store, store_path
from pipeline.store.orbits import orbits_group
from pipeline.study.study import load_study
from tests.pipeline.conftest import group_arrays, group_chunk_bytes, run_in_process
from rotorkernel import periodic_orbit
from rotorkernel.bifurcation_curves import CROSSING_LOST, BifurcationCurve, CurvePoint

JOBS = Path(__file__).resolve().parents[2] / "jobs"
DEMO = JOBS / "chart-demo.yaml"
#: What the demo's curves at 600 steps per revolution must agree with at 1200 (the branches' own
#: n/2n multiplier tolerance, 3e-4, is at most 1e-3 in s at the study's crossings: model.md section 11).
STEP_ERROR = 1e-3


def fresh_store(tmp: Path):
    """A new store of the demo with its sweep and orbits computed (the chart stage's input)."""
    study = load_study(DEMO)
    path = store_path(tmp)
    prepare_store(path, study, plan(study))
    run_in_process(SweepStage(), study, path)
    ctx = orbits_context(study)
    for cell in cells(study):
        run_orbit_cell(str(path), ctx, cell)
    return study, path


def arrays(path: Path) -> dict[str, np.ndarray]:
    return group_arrays(path, GROUP)


def chunk_bytes(path: Path) -> dict[str, bytes]:
    return group_chunk_bytes(path, GROUP)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """Every p's task in-process, the second p first (a partial store resumed by the first)."""
    study, path = fresh_store(tmp_path_factory.mktemp("chart-serial"))
    stage = ChartStage()
    first = stage.tasks(study, path, stage.pending(study, path))
    first[1].fn(*first[1].args)
    partial = stage.pending(study, path)
    assert (partial.n_pending, partial.n_total, partial.work) == (1, 2, [0])
    for task in stage.tasks(study, path, partial):
        task.fn(*task.args)
    assert not stage.pending(study, path)
    return study, path, arrays(path), chunk_bytes(path)


def test_the_demo_study_gets_the_chart_stage_after_orbits():
    assert [s.name for s in study_stages(load_study(DEMO))] == ["sweep", "detail", "orbits", "chart"]
    assert "chart" not in [s.name for s in study_stages(load_study(JOBS / "orbits-demo.yaml"))]


def test_rewriting_a_p_writes_the_same_bytes(serial):
    study, path, _, before = serial
    task = ChartStage().tasks(study, path, Pending([0], 1, 2))[0]
    run_chart_p(*task.args)
    assert chunk_bytes(path) == before


def test_a_curve_whose_start_was_not_located_is_stored_without_points(serial, tmp_path):
    """continue_curve gives a curve without points (its two stops the reason) where its start is not
    located; the p's chunks hold it beside the located ones, and the report reads it back and draws
    no region from it."""
    study, path, _, _ = serial
    copy = tmp_path / "store.zarr"
    shutil.copytree(path, copy)
    stored = [c for c in read_curves(open_store(copy)) if c["ip"] == 0]
    located = [BifurcationCurve(c["type"], c["period"], tuple(CurvePoint(float(z), float(s), np.zeros(10),
                                                                         complex(*mu), (float(s), float(s)))
                                                             for z, s, mu in zip(c["zeta0"], c["s"], c["multiplier"])),
                                c["stop_low"], c["stop_high"]) for c in stored]
    lost = BifurcationCurve("period-doubling", 2, (), CROSSING_LOST, CROSSING_LOST)
    starts = [(c["start"][0], c["start"][1], c["steps_per_rev"]) for c in stored] + [(0.05, 0.52, 600)]
    write_p(copy, 0, located + [lost], starts, [c["step_error"] for c in stored] + [np.nan], 1.0)
    got = [c for c in read_curves(open_store(copy)) if c["ip"] == 0]
    assert len(got) == len(stored) + 1
    for a, b in zip(got, stored):
        np.testing.assert_array_equal(a["s"], b["s"])
    assert (got[-1]["type"], got[-1]["period"], got[-1]["stop_low"], got[-1]["stop_high"]) == \
        ("period-doubling", 2, CROSSING_LOST, CROSSING_LOST)
    assert got[-1]["zeta0"].size == got[-1]["s"].size == got[-1]["multiplier"].shape[0] == 0
    data = chart_data(open_store(copy), study)
    assert [c["points"] for c in data["curves"] if c["p"] == study.p[0]][-1] == []


def test_dask_run_equals_the_serial_run_and_resumes(serial, tmp_path):
    """2 worker processes: the same bits as the in-process run; a second run has nothing to do."""
    from distributed import Client, LocalCluster

    from pipeline.commands.stages import run_alone

    study, path = fresh_store(tmp_path)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        stats = run_alone(client, path, study, ChartStage())
        again = run_alone(client, path, study, ChartStage())
    assert stats.p_values == 2 and again.p_values == 0
    got = arrays(path)
    assert set(got) == set(serial[2])
    for name, values in serial[2].items():
        np.testing.assert_array_equal(got[name], values, err_msg=name)


def test_each_curve_passes_its_start_and_the_multiplier_crosses_minus_one_there(serial):
    """One doubling curve per p through the orbits stage's located doubling; at its two ends an orbit
    solved independently (periodic_orbit) 2e-3 below and above the curve has its real multiplier
    nearest -1 on either side of -1."""
    study, path, _, _ = serial
    curves = read_curves(open_store(path))
    assert [(c["ip"], c["type"], c["period"]) for c in curves] == [(0, "period-doubling", 1), (1, "period-doubling", 1)]
    og = orbits_group(path)
    for c in curves:
        assert (c["stop_low"], c["stop_high"]) == ("zeta0-range", "zeta0-range")
        assert c["steps_per_rev"] == 600 and 0.0 <= c["step_error"] <= STEP_ERROR
        assert c["zeta0"][0] == 0.04 and c["zeta0"][-1] == 0.07 and np.max(np.diff(c["zeta0"])) <= 0.01 + 1e-12
        stored_pd = og["bif_s"][0, c["ip"]][0]
        assert abs(np.interp(0.05, c["zeta0"], c["s"]) - stored_pd) <= 1e-3
        state = og["point_state"][0, c["ip"], 0, int(np.nanargmin(np.abs(og["point_s"][0, c["ip"], 0] - stored_pd)))]
        for i in (0, -1):
            z, s = float(c["zeta0"][i]), float(c["s"][i])
            sides = []
            for ds in (-2e-3, 2e-3):
                orbit = periodic_orbit(state, s + ds, z, float(study.p[c["ip"]]), study.model.params,
                                       max_steps_per_rev=600)
                mu = orbit.multipliers[np.argmin(np.abs(orbit.multipliers + 1.0))]
                sides.append(mu.real)
            assert sides[0] > -1.0 > sides[1], (z, s, sides)


def test_verify_names_a_damaged_chart_chunk_and_repair_withdraws_its_p(serial, tmp_path):
    from pipeline.store.repair import repaired_store
    from pipeline.store.verify import verify_store

    study, path, _, _ = serial
    copy = tmp_path / "store.zarr"
    shutil.copytree(path, copy)
    owners = segment_flags(study_stages(study))
    assert verify_store(copy, owners).ok
    chunk = next(f for f in (copy / GROUP / "point_s" / "c" / "1").rglob("*") if f.is_file())
    chunk.write_bytes(chunk.read_bytes()[:-1] + bytes([chunk.read_bytes()[-1] ^ 1]))
    bad = verify_store(copy, owners)
    assert not bad.ok and bad.bad_segments_of(CHART_SEGMENTS[0]) == ((1,),)
    assert "(p = 3)" in next(b for b in bad.bad if b.index == (1,)).describe()
    repair = repaired_store(copy, study, plan(study), owners)
    assert repair.withdrawn_of(DONE) == ((1,),) and "recomputing 1 chart p" in repair.describe()
    assert ChartStage().pending(study, copy).work == [1]


def test_stability_chart_json_and_figure_come_from_the_stored_curves(serial, tmp_path):
    """The stable region is the period-1 orbit's stretch from the first orbit to the doubling curve, at the
    curve's points; the figure shades exactly that (real matplotlib) and marks the study's zeta0."""
    study, path, _, _ = serial
    root = open_store(path)
    assert has_chart(root, study)
    paths, html = write_chart_report(root, study, tmp_path)
    assert paths == [tmp_path / CHART_JSON] and f'href="{CHART_JSON}"' in html
    data = json.loads(paths[0].read_text())
    assert set(data) == {"curves", "regions"}
    stretches = orbits_group(path)["stable_from"][0, :, 0, 0], orbits_group(path)["stable_to"][0, :, 0, 0]
    for ip, p in enumerate(study.p):
        (curve,) = [c for c in data["curves"] if c["p"] == p]
        (region,) = [r for r in data["regions"] if r["p"] == p]
        pts = np.array(curve["points"])
        assert (region["period"], region["upper"], region["cells"]) == (1, "period-doubling curve 0", [0.05])
        np.testing.assert_array_equal(region["zeta0"], pts[:, 0])
        np.testing.assert_array_equal(region["s_hi"], pts[:, 1])
        assert region["s_lo"] == [stretches[0][ip]] * len(pts)
        assert abs(np.interp(0.05, pts[:, 0], pts[:, 1]) - stretches[1][ip]) <= 1e-3
    fig = chart_figure(data, study.p, study.zeta0, study.orbits.chart.zeta0_range, (0.45, 0.6))
    axes = fig.get_axes()
    assert len(axes) == 2 and axes[0].get_shared_y_axes().joined(axes[0], axes[1])
    for ax, p in zip(axes, study.p):
        (region,) = [r for r in data["regions"] if r["p"] == p]
        (shade,) = ax.collections
        top = shade.get_paths()[0].vertices
        for z, s_hi in zip(region["zeta0"], region["s_hi"]):
            assert np.any(np.isclose(top[:, 0], z) & np.isclose(top[:, 1], s_hi))
        assert any(line.get_xdata()[0] == 0.05 and line.get_linestyle() == ":" for line in ax.get_lines())
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["stable period-1 orbit", "period doubling", "the study's zeta0"]
    fig.savefig(tmp_path / "chart.png")
    assert (tmp_path / "chart.png").stat().st_size > 10_000


def test_without_every_p_done_the_chart_is_not_in_the_report(serial, tmp_path):
    study, path, _, _ = serial
    copy = tmp_path / "store.zarr"
    shutil.copytree(path, copy)
    for_writing(zarr.open_array(str(copy / DONE), mode="r+"))[1] = 0
    assert not has_chart(open_store(copy), study)
    data = chart_data(open_store(copy), study)
    assert [c["p"] for c in data["curves"]] == [r["p"] for r in data["regions"]] == [study.p[0]]


def test_a_run_of_the_demo_writes_the_chart_into_the_report(chart_demo_run):
    """``rotorpipe run``: the chart stage's line, stability_chart.json in the manifest and linked from
    index.html, and the chart figure last in the catalogue (a PNG drawn by matplotlib)."""
    from tests.pipeline.conftest import flat

    out, stdout = chart_demo_run
    assert "chart: 2 p values, 2 bifurcation curves" in flat(stdout)
    manifest = (out / "manifest.json").read_text()
    assert CHART_JSON in manifest
    page = (out / "index.html").read_text()
    assert f'href="{CHART_JSON}"' in page and "Stability chart: where a stable period-1" in page
    figures = sorted((out / "figures").glob("fig*.png"))
    last = figures[-1].stem
    assert f"{last}.png" in page.rsplit("Stability chart: where a stable period-1", 1)[0].rsplit("<figure", 1)[-1]
    assert figures[-1].stat().st_size > 10_000
    from pipeline.report.workers import figure_count

    assert figure_count(load_study(DEMO)) == len(figures)


def test_plan_rows_count_one_task_per_p_and_scale_with_the_workers():
    study = load_study(DEMO)
    one, two = ChartStage().plan_rows(study, 100.0, 1), ChartStage().plan_rows(study, 100.0, 2)
    assert one.work[0] == ("chart tasks", "2 (one per p; curves over zeta0 0.04 to 0.07)")
    assert one.seconds == pytest.approx(2 * two.seconds) and two.seconds > 0
