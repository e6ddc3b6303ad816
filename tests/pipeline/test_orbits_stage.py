"""The orbits stage on a real store: resume, serial against a real dask cluster (on a sweep stored
with another segmentation), idempotent rewrite, the seeds read from the stored sweep, and
bifurcations.json against :func:`rotorkernel.branches.cell_branches` called directly."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from pipeline.plan.sweep import cells, plan
from pipeline.report.orbits import stable_orbit_layer, write_orbits_report
from pipeline.stages.orbits import (OrbitsResult, OrbitsStage, cell_seeds, cell_sweep_states, compute_cell,
                                   first_orbit_indices, first_orbit_states, longest_first, orbits_context,
                                   run_orbit_cell)
from pipeline.stages.sweep import SweepStage
from pipeline.stages.registry import segment_flags, study_stages
from pipeline.store.layout import open_store, prepare_store, store_path
from pipeline.store.orbits import DONE, GROUP, ORBITS_SEGMENTS
from pipeline.study.study import load_study, study_from_data
from tests.pipeline.conftest import group_arrays, group_chunk_bytes, run_in_process
from rotorkernel.branches import START_STEP, START_TRIES, bifurcation_rows, cell_branches, first_orbit
from rotorkernel import DIVERGED, OK
from rotorkernel.orbits import ORBIT_TOLERANCE

JOBS = Path(__file__).resolve().parents[2] / "jobs"
DEMO = JOBS / "orbits-demo.yaml"


def fresh_store(tmp: Path, segment_points: int | None = None):
    """A store of the demo study with its sweep computed in-process (the orbits stage needs it)."""
    study = load_study(DEMO)
    if segment_points is not None:
        study = study.model_copy(update={"segment_points": segment_points})
    path = store_path(tmp)
    prepare_store(path, study, plan(study))
    run_in_process(SweepStage(), study, path)
    return study, path


def arrays(path: Path) -> dict[str, np.ndarray]:
    return group_arrays(path, GROUP)


def chunk_bytes(path: Path) -> dict[str, bytes]:
    return group_chunk_bytes(path, GROUP)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """Every cell's task in-process, the second cell first (a partial store resumed by the first)."""
    study, path = fresh_store(tmp_path_factory.mktemp("orbits-serial"))
    stage = OrbitsStage()
    grid = cells(study)
    run_orbit_cell(str(path), orbits_context(study), grid[1])
    partial = stage.pending(study, path)
    assert (partial.n_pending, partial.n_total, partial.work) == (1, 2, [grid[0]])
    for task in stage.tasks(study, path, partial):
        task.fn(*task.args)
    assert not stage.pending(study, path)
    return study, path, arrays(path), chunk_bytes(path)


def test_the_demo_and_the_paper_get_the_orbits_stage_after_the_sweep():
    assert OrbitsStage.needs == ("sweep",) and OrbitsStage.uses == ("census",)
    assert [s.name for s in study_stages(load_study(DEMO))] == ["sweep", "detail", "orbits"]
    assert [s.name for s in study_stages(load_study(JOBS / "paper.yaml"))] == ["sweep", "detail", "orbits", "chart"]


def test_seed_solves_that_give_up_early_lose_no_orbit_and_are_counted(serial, monkeypatch):
    """The demo's sweep seeds off every branch that Newton does not solve (its p = 1 cell sits on
    period-2 motions from s = 0.45 that are no orbit): with SEED_SLOW_ITERATIONS some solves stop
    "slow" before SEED_NEWTON_ITERATIONS, and the cells get the same branches and the same counts as
    with solves that run to the end; the stage's stats sum the counts."""
    import rotorkernel.seeds as seeds

    study, path, _, _ = serial
    ctx = orbits_context(study)
    solve, reasons = seeds.solve_fixed_point, []

    def recording(*args, **kwargs):
        out = solve(*args, **kwargs)
        reasons.append((out.reason, out.iterations))
        return out

    monkeypatch.setattr(seeds, "solve_fixed_point", recording)

    def cell_results():
        reasons.clear()
        got = [compute_cell(ctx, c.zeta0, c.p, cell_seeds(str(path), ctx, c), None,
                            cell_sweep_states(str(path), ctx, c)) for c in cells(study)]
        return got, list(reasons)

    limited, limited_reasons = cell_results()
    monkeypatch.setattr(seeds, "SEED_SLOW_ITERATIONS", None)
    full, full_reasons = cell_results()
    assert any(r == "slow" and k < seeds.SEED_NEWTON_ITERATIONS for r, k in limited_reasons), limited_reasons
    assert all(r != "slow" for r, _ in full_reasons) and len(full_reasons) == len(limited_reasons)
    assert sum(r.seeds_not_solved for r in limited) > 0
    for a, b in zip(limited, full):
        assert a.seeds_not_solved == b.seeds_not_solved and a.seed_branches == b.seed_branches
        assert bifurcation_rows(a.branches) == bifurcation_rows(b.branches)
    results = [OrbitsResult("cell", 0.0, len(r.branches), 0, r.seed_branches, r.seeds_left, None, r.seeds_not_solved)
               for r in limited]
    stats = OrbitsStage().stats(results, 1.0, 2, 2)
    assert stats.seeds_not_solved == sum(r.seeds_not_solved for r in limited)


def test_the_paper_cells_are_submitted_costliest_first():
    """The p = 0.5 cells first (larger zeta0 first), then p = 3, 2, 1: every cell once."""
    study = load_study(JOBS / "paper.yaml")
    order = [(c.zeta0, c.p) for c in sorted(cells(study), key=longest_first)]
    assert sorted(order) == sorted((c.zeta0, c.p) for c in cells(study))
    assert order[:5] == [(z, 0.5) for z in (0.2, 0.1, 0.05, 0.02, 0.01)]
    assert [p for _, p in order[5:]] == [3.0] * 5 + [2.0] * 5 + [1.0] * 5
    assert order[-1] == (0.01, 1.0)


def test_rewriting_a_cell_writes_the_same_bytes(serial, tmp_path):
    study, path, _, before = serial
    run_orbit_cell(str(path), orbits_context(study), cells(study)[0])
    assert chunk_bytes(path) == before


def test_dask_run_equals_the_serial_run_and_resumes(serial, tmp_path):
    """2 worker processes on a sweep stored in 1-point segments (the serial run's has 2): the same
    seeds and the same bits as the in-process run; a second run has nothing to do."""
    from distributed import Client, LocalCluster

    from pipeline.commands.stages import run_alone

    study, path = fresh_store(tmp_path, segment_points=1)
    seeds = [(cell_seeds(str(path), orbits_context(study), c), cell_seeds(str(serial[1]), orbits_context(serial[0]), c))
             for c in cells(study)]
    assert any(ours for ours, _ in seeds)  # p = 1: the sweep sits on period-2 attractors from s = 0.45
    for ours, theirs in seeds:
        assert len(ours) == len(theirs)
        assert all(a.s == b.s and a.period == b.period and np.array_equal(a.points, b.points)
                   for a, b in zip(ours, theirs))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        stats = run_alone(client, path, study, OrbitsStage())
        again = run_alone(client, path, study, OrbitsStage())
    assert stats.cells == 2 and again.cells == 0 and stats.seeds_left == 0
    got = arrays(path)
    assert set(got) == set(serial[2])
    for name, values in serial[2].items():
        np.testing.assert_array_equal(got[name], values, err_msg=name)


def test_bifurcations_json_matches_cell_branches(serial, tmp_path):
    study, path, _, _ = serial
    paths, section = write_orbits_report(open_store(path), study, tmp_path)
    assert [p.name for p in paths] == ["bifurcations.json", "bifurcations.md"]
    assert 'href="bifurcations.json"' in section and 'href="bifurcations.md"' in section
    got = json.loads(paths[0].read_text())
    assert set(got) == {"bifurcations", "branches"}
    want_bifs, want_branches = [], []
    lo, hi = study.orbits.cell_range(study.s)
    ctx = orbits_context(study)
    for cell in cells(study):
        z, p = cell.zeta0, cell.p
        states = cell_sweep_states(str(path), ctx, cell)
        branches = cell_branches(z, p, study.model.params, s_start=lo, s_end=hi, periods=study.orbits.periods,
                                 steps_per_rev=study.orbits.steps_per_rev,
                                 max_steps_per_rev=study.orbits.max_steps_per_rev, sweep_states=states)
        got_cell = compute_cell(ctx, z, p, cell_seeds(str(path), ctx, cell), sweep_states=states)
        seeded, n_seeded = got_cell.branches, got_cell.seed_branches
        assert got_cell.census is None  # the demo has no census
        # the seeds only add branches after those of the low-s orbit and its doublings
        assert len(seeded) == len(branches) + n_seeded
        assert bifurcation_rows(seeded[:len(branches)]) == bifurcation_rows(branches)
        want_bifs += [{k: r[k] for k in ("zeta0", "p", "period", "type", "s", "multiplier")}
                      for r in bifurcation_rows(seeded)]
        want_branches += [{"zeta0": z, "p": p, "period": ob.period, "origin": ob.origin,
                           "stable": [list(iv) for iv in ob.branch.stable_intervals()]} for ob in seeded]
    assert got == {"bifurcations": want_bifs, "branches": want_branches}
    assert all(set(b) == {"zeta0", "p", "period", "type", "s", "multiplier"} for b in got["bifurcations"])
    assert all(set(b) == {"zeta0", "p", "period", "origin", "stable"} for b in got["branches"])
    assert any(b["period"] == 1 for b in got["branches"])
    name, table, mask = stable_orbit_layer(open_store(path), study)
    stable_by_cell = {}
    for b in want_branches:
        stable_by_cell.setdefault((b["zeta0"], b["p"]), []).extend(b["stable"])
    for iz, z in enumerate(study.zeta0):
        for ip, p in enumerate(study.p):
            ivs = stable_by_cell[(z, p)]
            assert table.intervals[iz][ip] == tuple((round(a, 2), round(b, 2)) for a, b in ivs)  # disjoint here
            assert list(mask[iz, ip]) == [any(a <= s <= b for a, b in ivs) for s in study.s]
    # the period-1 orbit is stable from the first s to its period doubling near 0.51 in both cells
    assert table.intervals == ((((0.45, 0.51),), ((0.45, 0.51),)),)
    md = paths[1].read_text()
    assert md.count("\n| 0.05 |") == len(want_bifs) + len(want_branches)


def _cell_orbits_json(*extra: str) -> dict:
    from tests.pipeline.conftest import run_cli

    res = run_cli("cell", DEMO, "--zeta0", "0.05", "--p", "3", "--s", "0.5", "--orbits", "--json", *extra)
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stdout + res.stderr
    return json.loads(res.stdout)


def test_cell_orbits_json_from_the_store_and_computed(serial):
    """The orbits at a point: fixed points of P^period (checked by integrating them), the same whether
    the branches come from the store or are computed in-process, and said which."""
    from rotorkernel.integrate import trajectory

    study, path, _, _ = serial
    stored, computed = _cell_orbits_json("--store", str(path.parent)), _cell_orbits_json()
    assert (stored["source"], computed["source"]) == ("store", "computed")
    assert stored["orbits"] == computed["orbits"] and stored["orbits"]
    assert {o["period"] for o in stored["orbits"]} >= {1}
    for o in stored["orbits"]:
        assert {"period", "stable", "max_abs_multiplier", "multipliers", "state"} <= set(o)
        mods = [abs(complex(*m)) for m in o["multipliers"]]
        assert len(mods) == 10 and o["max_abs_multiplier"] == max(mods) and o["stable"] == (max(mods) < 1)
        u = np.array(o["state"])
        end = trajectory(u, 0.5, 0.05, 3.0, study.model.params, steps_per_rev=o["steps_per_rev"],
                         revs=o["period"]).states[-1]
        assert np.max(np.abs(end[:9] - u[:9])) < 1e-6
        assert abs(np.angle(np.exp(1j * (end[9] - u[9])))) < 1e-6


def test_cell_orbits_is_refused_without_an_orbits_section_or_s(tmp_path):
    from tests.pipeline.conftest import run_cli

    for args, expect in (((JOBS / "smoke.yaml", "--s", "2.3"), "orbits section"), ((DEMO,), "--orbits needs --s")):
        res = run_cli("cell", *args, "--zeta0", "0.05", "--p", "3", "--orbits")
        assert res.returncode == 2 and "Traceback" not in res.stderr and expect in res.stderr, res.stderr


def test_verify_names_a_damaged_orbits_chunk_and_repair_withdraws_its_cell(serial, tmp_path):
    import shutil

    from pipeline.store.repair import repaired_store
    from pipeline.store.verify import verify_store

    study, path, before, _ = serial
    copy = tmp_path / "store.zarr"
    shutil.copytree(path, copy)
    owners = segment_flags(study_stages(study))
    assert verify_store(copy, owners).ok
    chunk = next(f for f in (copy / GROUP / "point_state" / "c" / "0" / "1").rglob("*") if f.is_file())
    chunk.write_bytes(chunk.read_bytes()[:-1] + bytes([chunk.read_bytes()[-1] ^ 1]))
    bad = verify_store(copy, owners)
    assert not bad.ok and bad.bad_segments_of(ORBITS_SEGMENTS[0]) == ((0, 1),) and bad.bad_segments == ()
    repair = repaired_store(copy, study, plan(study), owners)
    assert repair.withdrawn_of(DONE) == ((0, 1),) and "recomputing 1 orbit cell" in repair.describe()
    assert OrbitsStage().pending(study, copy).work == [cells(study)[1]]


def test_stored_section_points_and_sizes_are_the_orbits_integrated(serial):
    """point_section row 0 is the orbit's state, row r its state r revolutions on; point_size its x2/y2 span."""
    from rotorkernel.integrate import trajectory
    from rotorkernel.params import IX2, IY2

    study, path, got, _ = serial
    for ip, p in enumerate(study.p):
        for k in np.flatnonzero(got["branch_period"][0, ip] >= 1):
            period, n = int(got["branch_period"][0, ip, k]), int(got["branch_n_points"][0, ip, k])
            sec, size = got["point_section"][0, ip, k], got["point_size"][0, ip, k]
            np.testing.assert_array_equal(sec[:n, 0], got["point_state"][0, ip, k, :n])
            assert np.all(np.isnan(sec[:n, period:])) and np.all(np.isnan(sec[n:])) and np.all(np.isnan(size[n:]))
            for j in (0, n // 2, n - 1):
                steps = int(got["point_steps_per_rev"][0, ip, k, j])  # each point's own (a refined stretch's)
                tr = trajectory(sec[j, 0], float(got["point_s"][0, ip, k, j]), 0.05, p, study.model.params,
                                steps_per_rev=steps, revs=period).states
                np.testing.assert_allclose(sec[j, :period], tr[0:period * steps:steps], rtol=0, atol=1e-12)
                np.testing.assert_allclose(size[j], np.ptp(tr[:, [IX2, IY2]], axis=0), rtol=0, atol=1e-12)
                # a periodic orbit: the period closes onto the first point (the solver's 1e-10, in the state)
                assert np.max(np.abs(tr[-1, :9] - sec[j, 0, :9])) < 1e-6
            if period == 2:  # two distinct points on the section
                assert np.min(np.max(np.abs(sec[:n, 1, :8] - sec[:n, 0, :8]), axis=1)) > 1e-4


def test_bifurcation_figures_draw_the_stored_branches(serial, tmp_path):
    """Fig. 3 and a Fig. 9-13 grid over a real store: every branch point on a line, stable solid and
    unstable dashed, a symbol per bifurcation at its s, a legend naming the types drawn."""
    from pipeline.report.figures.bifurcation import bifurcation_figure, bifurcation_grid_figure
    from pipeline.report.figures.orbit_overlay import BIFURCATION_MARKERS
    from pipeline.report.figures.style import save_figure
    from pipeline.report.orbit_data import cell_orbits

    study, path, got, _ = serial
    g = open_store(path)
    s, sec, status = np.array(study.s), np.asarray(g["section"][0, 1]), np.asarray(g["status"][0, 1])
    orbits = cell_orbits(g, 0, 1)
    assert orbits is not None and {b.period for b in orbits.branches} == {1, 2} and orbits.bifurcations
    fig = bifurcation_figure(s, sec, status, ("x2", "y2"), "t", orbits=orbits)
    for ax, var in zip(fig.axes, (4, 6)):
        lines = [ln for ln in ax.lines if ln.get_label().startswith("_orbit")]
        assert {ln.get_linestyle() for ln in lines} == {"-", "--"}
        for br in orbits.branches:
            mine = [ln for ln in lines if ln.get_label().startswith(f"_orbit period-{br.period} ")]
            assert len({ln.get_label() for ln in mine}) == 1 + (not br.stable.all()) - (not br.stable.any())
            xy = np.concatenate([ln.get_xydata() for ln in mine])
            for r in range(br.period):  # every point of every curve is drawn at its own s
                want = np.column_stack([br.s, br.section[:, r, var]])
                assert all(np.any(np.all(xy == w, axis=1)) for w in want)
            for ln in mine:  # a solid line's own points are stable ones, a dashed line's unstable
                x = ln.get_xdata()[1:-1]
                on = np.isin(br.s, x)
                assert np.all(br.stable[on] == (ln.get_linestyle() == "-"))
        marks = [ln for ln in ax.lines if ln.get_label().startswith("_bifurcation")]
        want = sorted((b.s, BIFURCATION_MARKERS[b.type][0]) for b in orbits.bifurcations
                      for _ in range(next(br.period for br in orbits.branches if br.slot == b.branch)))
        assert sorted((float(m.get_xdata()[0]), m.get_marker()) for m in marks) == want
        assert all(np.isfinite(m.get_ydata()[0]) for m in marks)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    types = {BIFURCATION_MARKERS[b.type][1] for b in orbits.bifurcations}
    assert types <= set(legend) and "period-1 orbit, stable" in legend and "period-2 orbit, unstable" in legend
    grid = bifurcation_grid_figure(s, [np.asarray(g["section"][0, i]) for i in range(2)],
                                   [np.asarray(g["status"][0, i]) for i in range(2)], study.p, "y2", "t",
                                   orbits_by_p=[cell_orbits(g, 0, i) for i in range(2)])
    assert all(any(ln.get_label().startswith("_orbit") for ln in ax.lines) for ax in grid.axes)
    again = bifurcation_figure(s, sec, status, ("x2", "y2"), "t", orbits=cell_orbits(g, 0, 1))
    a, b = save_figure(fig, tmp_path / "a"), save_figure(again, tmp_path / "b")
    assert a[0].read_bytes() == b[0].read_bytes() and a[1].read_bytes() == b[1].read_bytes()
    plain = bifurcation_figure(s, sec, status, ("x2", "y2"), "t")
    assert not any(ln.get_label().startswith(("_orbit", "_bifurcation")) for ax in plain.axes for ln in ax.lines)
    assert not plain.legends


def test_first_orbit_from_the_stored_sweep_is_the_integrated_ones(serial):
    """The stage's first orbit starts from the stored sweep's final states (nothing integrated
    again): the same first speed and the same orbit, to the solver's tolerance, as the sweep
    integrated from the static state; a diverged point is skipped, and no converged state: None."""
    study, path, _, _ = serial
    ctx = orbits_context(study)
    lo, hi = ctx.s_range
    for cell in cells(study):
        states = cell_sweep_states(str(path), ctx, cell)
        want_s = [s for s in study.s if lo <= s <= hi][:START_TRIES]  # the demo's range is inside the span
        assert [s for s, _ in states] == want_s
        n = study.orbits.steps_per_rev
        grid = np.round(lo + START_STEP * np.arange(START_TRIES), 10)
        integrated = first_orbit(cell.zeta0, cell.p, study.model.params, grid, n)
        stored = first_orbit(cell.zeta0, cell.p, study.model.params, grid, n, states)
        assert stored is not None and integrated is not None
        assert stored[0] == integrated[0]
        assert np.max(np.abs(stored[1].state[:9] - integrated[1].state[:9])) < 100 * ORBIT_TOLERANCE
        skipped = first_orbit(cell.zeta0, cell.p, study.model.params, grid, n,
                              ((states[0][0], None),) + tuple(states[1:]))
        assert skipped is not None and skipped[0] > stored[0]
        assert first_orbit(cell.zeta0, cell.p, study.model.params, grid, n, ((lo, None),)) is None


def test_a_cell_whose_sweep_is_not_stored_is_refused(tmp_path):
    """The first orbit is read from the stored sweep: without it the task names what is missing."""
    study = load_study(DEMO)
    path = store_path(tmp_path)
    prepare_store(path, study, plan(study))
    with pytest.raises(RuntimeError, match=r"the sweep of zeta0 = 0.05, p = 1 is not in the store up to s = 0.6"):
        cell_sweep_states(str(path), orbits_context(study), cells(study)[0])


def _fine_demo(s_range):
    """The demo study on a 0.01 grid from 0.05 to 1, its orbits over ``s_range``."""
    data = yaml.safe_load(DEMO.read_text())
    data["grid"]["s"] = {"start": 0.05, "stop": 1.0, "step": 0.01}
    data["orbits"]["s_range"] = list(s_range)
    return orbits_context(study_from_data(data))


def test_first_orbit_states_span_the_search_and_skip_diverged_points():
    """The grid speeds of the integrated search's span (0.45 from the range's start), at most to the
    range's end; a diverged or non-finite point gives None; a range starting off the grid: None."""
    ctx = _fine_demo((0.1, 1.0))
    idx = first_orbit_indices(ctx)
    assert [round(ctx.s[i], 10) for i in (idx[0], idx[-1])] == [0.1, 0.55] and len(idx) == 46
    n = idx[-1] + 1
    final, status = np.ones((n, 10)), np.full(n, OK, dtype=np.int8)
    status[idx[1]], final[idx[2], 3] = DIVERGED, np.nan
    got = first_orbit_states(ctx, idx, final, status)
    assert [s for s, _ in got] == [ctx.s[i] for i in idx]
    assert got[1][1] is None and got[2][1] is None and got[0][1] is not None and got[3][1] is not None
    assert len(first_orbit_indices(_fine_demo((0.1, 0.2)))) == 11
    assert first_orbit_indices(_fine_demo((0.105, 0.2))) is None
