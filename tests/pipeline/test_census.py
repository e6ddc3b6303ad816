"""Census tasks on a real store: downward chain, ensembles, attractors; segmentation invariance."""

from __future__ import annotations

import json

import numpy as np
import pytest
import zarr

from pipeline.study.census import Census
from pipeline.plan.census import census_plan
from pipeline.store.census import MEMBER_DIVERGED, MEMBER_NOT_COMPUTED, REACHED_BITS, census_group
from pipeline.stages.census_tasks import FIRST_STARTS, CensusContext, run_down_segment, run_ensemble_segment
from pipeline.report.layers import LAYERS
from pipeline.plan.sweep import plan
from pipeline.stages.chain import pending_chains
from pipeline.store.layout import open_store, prepare_store, store_path
from pipeline.study.study import study_from_data
from pipeline.stages.sweep import run_segment
from rotorkernel import NOT_RUN
from rotorkernel.starts import StartBox

from tests.pipeline.conftest import study_data

CENSUS_YAML = {"directions": ["up", "down"], "ensemble": {"size": 3, "seed": 5}, "box": {"perturbed": 1},
               "extend_revs": 300}
CENSUS = Census.model_validate(CENSUS_YAML)
assert (CENSUS.directions, CENSUS.ensemble_size, CENSUS.seed, CENSUS.box.start_box, CENSUS.extend_revs) == \
    (("up", "down"), 3, 5, StartBox(perturbed=1), 300)
DATA = study_data(name="census-tiny", model={}, grid={"zeta0": [0.05], "p": [2, 3], "s": [2.9, 3.0, 3.1]},
                  numerics={"steps_per_rev": 300, "transient_revs": 60, "record_revs": 20, "max_steps_per_rev": 1200},
                  report={"s_window": [2.9, 3.1]},
                  figures={"bifurcation": {"zeta0": 0.05, "p": 3}, "detail": {"zeta0": 0.05, "p": 3, "s": [3.0]},
                           "forces": {"zeta0": 0.05, "s": 3.0}, "detail_revs": 2},
                  census=CENSUS_YAML)
CENSUS_ARRAYS = ("down_section", "down_final_state", "down_start_state", "down_status", "down_lyapunov",
                 "member_attractor", "member_status", "n_attractors", "n_diverged", "attractor_label",
                 "attractor_period", "attractor_lyapunov", "attractor_size", "attractor_share",
                 "attractor_reached", "attractor_section", "attractor_kind", "attractor_orbit_period", "attractor_starts",
                 "attractor_continued", "attractor_orbit", "attractor_multipliers")


def serial_census(tmp, segment_points: int) -> tuple:
    """Up chains, then down chains, then ensembles, in-process, on a fresh store."""
    study = study_from_data(study_data(DATA, segment_points=segment_points))
    the_plan = plan(study)
    path = store_path(tmp)
    assert study.census == CENSUS
    prepare_store(path, study, the_plan)
    ups = {}
    for tasks, start in pending_chains(open_store(path), the_plan):
        for t in tasks:
            start = run_segment(str(path), t, start)
        ups[tasks[0].cell] = start
    ctx = CensusContext(study.model.params, study.numerics, study.classify.settings, study.initial_state, CENSUS)
    cp = census_plan(study, CENSUS)
    for chain in cp.down_chains:
        start = ups[chain[0].cell]
        for t in chain:
            start = run_down_segment(str(path), ctx, t, start)
    for tasks in cp.ensembles:
        for t in tasks:
            run_ensemble_segment(str(path), ctx, t)
    g = census_group(path)
    return study, path, {name: np.asarray(g[name][...]) for name in CENSUS_ARRAYS}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return [serial_census(tmp_path_factory.mktemp(f"census-{sp}"), sp) for sp in (1, 3)]


def test_census_does_not_depend_on_segmentation(runs):
    (_, _, a), (_, _, b) = runs
    for name in CENSUS_ARRAYS:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_down_chain_starts_from_the_top_of_the_up_sweep(runs):
    study, path, c = runs[0]
    up_final = np.asarray(open_store(path)["final_state"][...])
    np.testing.assert_array_equal(c["down_start_state"][:, :, -1], up_final[:, :, -1])
    # and continues downward: each point starts from the final state of the point above it
    np.testing.assert_array_equal(c["down_start_state"][:, :, :-1], c["down_final_state"][:, :, 1:])
    assert np.all(c["down_status"] >= 0)


def test_every_start_is_accounted_for(runs):
    _, path, c = runs[0]
    n = c["n_attractors"]
    assert np.all(n >= 1)
    share = np.nansum(c["attractor_share"], axis=-1)
    diverged = np.sum(c["member_attractor"] == MEMBER_DIVERGED, axis=-1)
    run = np.sum(c["member_status"] != NOT_RUN, axis=-1)   # sequential sampling: FIRST_STARTS or all
    assert np.all((run == min(FIRST_STARTS, CENSUS.ensemble_size)) | (run == CENSUS.ensemble_size))
    np.testing.assert_allclose(share + diverged / run, 1.0)
    slots = c["member_attractor"]
    assert np.all((slots == MEMBER_DIVERGED) | ((slots >= 0) & (slots < n[..., None]))
                  | ((slots == MEMBER_NOT_COMPUTED) & (c["member_status"] == NOT_RUN)))
    # only points whose first starts and records were one group skip the other starts
    assert np.all(n[run < CENSUS.ensemble_size] == 1)
    reached = c["attractor_reached"]
    # the up sweep reaches exactly one attractor per point, which is the first slot
    assert np.all(reached[..., 0] & REACHED_BITS["up"])
    assert np.all(np.sum((reached & REACHED_BITS["up"]) > 0, axis=-1) == 1)
    np.testing.assert_array_equal(c["attractor_section"][..., 0, :, :],
                                  np.asarray(open_store(path)["section"][...]))
    used = np.arange(reached.shape[-1]) < n[..., None]
    assert np.all((c["attractor_label"] >= 0) == used) and np.all((c["attractor_kind"] >= 0) == used)
    # shares are the starts over the ensemble; a periodic orbit carries its stable multipliers, a torus
    # around an unstable period-k orbit that orbit's (some outside the unit circle), nothing else any
    np.testing.assert_array_equal(np.where(used, c["attractor_starts"] / run[..., None], np.nan),
                                  c["attractor_share"])
    orbit = c["attractor_kind"] == 0
    circled = (c["attractor_kind"] == 1) & (c["attractor_orbit_period"] > 0)
    known = np.isfinite(c["attractor_multipliers"]).all(axis=(-1, -2))
    assert np.all(known == (orbit | circled))
    largest = np.hypot(*np.moveaxis(c["attractor_multipliers"], -1, 0)).max(axis=-1)
    assert np.all(largest[orbit] < 1.0) and np.all(largest[circled] > 1.0)


def test_census_on_dask_equals_the_serial_run_and_resumes(runs, tmp_path):
    """2 worker processes, segments of 2: the same bits as the serial runs; a second run has nothing to do."""
    from distributed import Client, LocalCluster

    from pipeline.commands.stages import run_census
    from pipeline.execute.cluster import Connection
    from pipeline.execute.chains import execute

    study = study_from_data(study_data(DATA, segment_points=2))
    the_plan = plan(study)
    path = store_path(tmp_path)
    prepare_store(path, study, the_plan)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        execute(Connection(client, 2, None, "test", 2), path, pending_chains(open_store(path), the_plan), lambda r: None)
        stats = run_census(client, path, study)
        again = run_census(client, path, study)
    assert (stats.down_tasks, stats.ensemble_tasks) == (4, 4) and stats.max_attractors >= 1
    assert (again.down_tasks, again.ensemble_tasks) == (0, 0)
    g = census_group(path)
    for name in CENSUS_ARRAYS:
        np.testing.assert_array_equal(np.asarray(g[name][...]), runs[0][2][name], err_msg=name)


def test_layers_and_comparison_from_a_census_store(runs, tmp_path):
    from pipeline.report.census import census_data, census_figures, write_layers_and_comparison
    from pipeline.report.figures import save_figure
    from pipeline.study.published import load_published
    from pipeline.stages.classify import classify_store
    from tests.pipeline.conftest import REPO

    study, path, c = runs[0]
    root = zarr.open_group(str(path), mode="r+", zarr_format=3)
    labels = classify_store(root, study)
    data = census_data(root, labels, study.classify.settings)
    assert data.down_code is not None and data.n_attractors is not None
    paths, section = write_layers_and_comparison(tmp_path, study, data,
                                                 load_published(REPO / "jobs" / "paper-table1.json"))
    assert section.count("<h3>") == 4 and "Comparison with the published Table 1" in section
    assert sorted(p.name for p in paths) == sorted(
        ["table1_layers.md", "table1_layers.csv", "table1_layers.tex", "table1_layers.json", "compare.md", "compare.json",
         "multistability.md", "multistability.json"])
    assert "Multistability per cell" in section
    doc = json.loads((tmp_path / "table1_layers.json").read_text())
    assert [t["layer"] for t in doc["tables"]] == list(LAYERS)
    cmp = json.loads((tmp_path / "compare.json").read_text())
    assert [(r["zeta0"], r["p"]) for r in cmp["cells"]] == [(0.05, 2.0), (0.05, 3.0)]
    assert [a["layer"] for a in cmp["cells"][0]["layers"]] == list(LAYERS)
    # the any-start layer is where some start reaches a stable periodic orbit
    from pipeline.report.census import layer_tables
    masks = {name: mask for name, _, mask in layer_tables(study, data)}
    np.testing.assert_array_equal(masks["any start, stable orbit"], np.any(c["attractor_kind"] == 0, axis=-1))
    assert "census_reach" in cmp and "Published periodic ranges against the census" in \
        (tmp_path / "compare.md").read_text()
    assert all(r["points"] == r["upward"] + r["coexisting"] + r["unreached"] for r in cmp["census_reach"])
    figs = list(census_figures(study, data))
    # the bifurcation cell (p = 3) first, then the other cell, then the map
    assert [c.split(";")[-1] for _, c in figs[:2]] == [" zeta0 = 0.05, p = 3.", " zeta0 = 0.05, p = 2."]
    assert len(figs) == 3 and figs[2][1].startswith("Multistability map")
    # the map's legend: the kinds with a share of the starts in this store, in the vocabulary's order
    from pipeline.report.attractor_kinds import CLASSES, kind_class
    drawn = {kind_class(k) for k, sh in zip(data.kinds.ravel(), data.attractor_share.ravel()) if k and sh > 0}
    assert [t.get_text() for t in figs[2][0].legends[0].get_texts()] == [c for c in CLASSES if c in drawn]
    assert [p.name for p in save_figure(figs[2][0], tmp_path / "map")] == ["map.png", "map.svg"]


def test_cell_lists_and_draws_every_attractor(runs, tmp_path):
    from pipeline.report.attractor_kinds import kind_names
    from pipeline.report.census_cell import plot_attractors, point_attractors
    from rotorkernel.bands import BandSettings

    study, path, c = runs[0]
    root = zarr.open_group(str(path), mode="r", zarr_format=3)
    for ip in range(2):
        for i in range(3):
            got = point_attractors(root, 0, ip, i, BandSettings())
            assert len(got) == c["n_attractors"][0, ip, i]
            assert got[0]["reached_by"][0] == "up"
            assert sum(a["share"] for a in got) == pytest.approx(1 - np.mean(c["member_attractor"][0, ip, i] < 0))
            assert set(got[0]) == {"kind", "label", "period", "size", "share", "share_interval", "reached_by",
                                   "multipliers", "rotation_number"}
            for a in got:
                lo, hi = a["share_interval"]
                assert lo <= a["share"] <= hi and (a["multipliers"] is None) == (not a["kind"].startswith("period-"))
                assert a["rotation_number"] is None or (a["kind"] == "torus" and 0 < a["rotation_number"] <= 0.5)
    kinds = kind_names(np.asarray(c["attractor_kind"]), np.asarray(c["attractor_orbit_period"]))
    assert kinds.shape == c["attractor_label"].shape and set(kinds.ravel()) <= {"", "torus", "chaotic", "transient"} | {
        f"period-{k}" for k in np.unique(c["attractor_orbit_period"]) if k > 0}
    assert np.array_equal(kinds == "", c["attractor_kind"] < 0)
    files = plot_attractors(root, 0, 1, 1, (0.05, 3.0, 3.0), point_attractors(root, 0, 1, 1, BandSettings()),
                            tmp_path / "att")
    assert [f.name for f in files] == ["att.png", "att.svg"]


def test_sequential_sampling_runs_the_other_starts_only_where_the_first_ones_disagree():
    """Paper numerics, 16 starts: at zeta0 = 0.2, p = 1, s = 5.9 the first 8 reach one period-1 orbit, so the
    other 8 are not run; at zeta0 = 0.02, p = 0.5, s = 5.85 (a torus beside a stable orbit) all 16 are."""
    from pipeline.stages.census_tasks import census_context, point_census
    from tests.rotorkernel.test_attractors import random_starts

    data = study_data(DATA, numerics={"steps_per_rev": 600, "transient_revs": 1000, "record_revs": 100,
                                      "max_steps_per_rev": 600},
                      census={**CENSUS_YAML, "ensemble": {"size": 16, "seed": 1}})
    ctx = census_context(study_from_data(data))
    assert ctx.census.ensemble_size == 16
    one, st_one, _ = point_census(ctx, [], np.stack(random_starts(16)), 5.9, 0.2, 1.0)
    assert np.sum(st_one == NOT_RUN) == 16 - FIRST_STARTS and one.n_ensemble == FIRST_STARTS and one.count == 1
    two, st_two, _ = point_census(ctx, [], np.stack(random_starts(16)), 5.85, 0.02, 0.5)
    assert np.all(st_two != NOT_RUN) and two.n_ensemble == 16
    assert sorted(a.kind_text for a in two.attractors if a.kind_text != "transient") == ["period-1", "torus"]
