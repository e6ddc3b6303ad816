"""The orbits stage seeded by the census's stable orbits, on a real store (jobs/census-orbits-demo.yaml).

At (zeta0 0.2, p 0.5, s 0.584 and 0.586) the census's random starts find a stable period-2 orbit
that the sweep does not sit on, and the continuation starts above the period-1 branch's doubling
(s = 0.5822), so no branch of the low-s orbit passes through it: it starts branches of its own
(origin census). With the continuation started below the doubling, the doubling's period-2 branch
passes through it and it adds nothing: the orbits group is then bitwise that of the same study
without a census. A sweep and census stored in other segments and the orbits stage on 2 dask
worker processes give the same bits.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from pipeline.plan.sweep import cells, plan
from pipeline.report.orbits import write_orbits_report
from pipeline.stages.census import CensusStage
from pipeline.stages.orbits import CensusSeeds, OrbitsStage, census_seeds, orbits_context, run_orbit_cell
from pipeline.stages.registry import study_stages
from pipeline.stages.sweep import SweepStage
from pipeline.store.census import census_group
from pipeline.store.checksums import for_writing
from pipeline.store.layout import open_store, prepare_store, store_path
from pipeline.store.orbits import BRANCH_ORIGINS, BIFURCATION_TYPES, GROUP
from pipeline.study.study import load_study
from rotorkernel.identify import ORBIT_MATCH, same_orbit
from rotorkernel.integrate import trajectory
from rotorkernel.kinds import KIND_ORBIT
from rotorkernel.seeds import orbit_seed
from rotorkernel.shooting import to_solver
from tests.pipeline.conftest import group_arrays, run_in_process

JOBS = Path(__file__).resolve().parents[2] / "jobs"
DEMO = JOBS / "census-orbits-demo.yaml"
#: The period-2 orbit's fold on its branch (results/paper/bifurcations.md: 0.5867 at 600 steps).
FOLD = (0.5862, 0.5872)


def computed_store(tmp: Path, study, stages) -> Path:
    path = store_path(tmp)
    prepare_store(path, study, plan(study))
    for stage in stages:
        run_in_process(stage, study, path)
    return path


def origins(got: dict, iz: int = 0, ip: int = 0) -> list[str]:
    return [BRANCH_ORIGINS[int(o)] for o in got["branch_origin"][iz, ip] if o >= 0]


@pytest.fixture(scope="module")
def seeded(tmp_path_factory):
    """The demo's sweep, census and orbits, in-process."""
    study = load_study(DEMO)
    path = computed_store(tmp_path_factory.mktemp("census-seeds"), study, (SweepStage(), CensusStage()))
    (result,) = run_in_process(OrbitsStage(), study, path)
    return study, path, result, group_arrays(path, GROUP)


def test_the_orbits_stage_uses_the_census_and_runs_after_it():
    study = load_study(DEMO)
    assert [s.name for s in study_stages(study)] == ["sweep", "census", "detail", "orbits"]
    assert OrbitsStage.needs == ("sweep",) and OrbitsStage.uses == ("census",)
    with pytest.raises(ValueError, match="stage 'orbits' uses \\['census'\\], which the study runs after it"):
        study_stages(study, (SweepStage(), OrbitsStage(), CensusStage()))
    assert orbits_context(study).census_steps_per_rev == study.numerics.steps_per_rev
    assert orbits_context(load_study(JOBS / "orbits-demo.yaml")).census_steps_per_rev is None


def test_a_census_orbit_off_every_branch_starts_census_branches(seeded):
    study, path, result, got = seeded
    # two census orbits (one per grid point); the first is off every branch, the second on its branch
    assert result.census == CensusSeeds(orbits=2, branches=2, on_branch=1, not_solved=0, left=0)
    assert result.n_seed_branches == 0  # the sweep sits on no periodic orbit here
    assert result.census.describe() == "census: 2 stable orbits, 1 already on a branch, 2 branches from the others"
    assert origins(got) == ["low-s", "census", "census"]
    period, n = got["branch_period"][0, 0], got["branch_n_points"][0, 0]
    assert list(period[:3]) == [1, 2, 2] and not np.any(got["point_stable"][0, 0, 0, :n[0]] == 1)
    c = census_group(path)
    kind, orbit = np.asarray(c["attractor_kind"][0, 0, 0]), np.asarray(c["attractor_orbit"][0, 0, 0])
    (slot,) = np.flatnonzero(kind == KIND_ORBIT)
    seed = orbit_seed(orbit[slot], 0.584, 2, 0.2, 0.5, study.model.params, steps_per_rev=600)
    one_rev = trajectory(orbit[slot], 0.584, 0.2, 0.5, study.model.params, steps_per_rev=600, revs=1).states[-1]
    # the cycle: one revolution on, then the census's point itself
    assert np.array_equal(seed.points[1], orbit[slot]) and np.max(np.abs(to_solver(seed.points[0]) - to_solver(one_rev))) < 1e-12
    census_cycle = to_solver(seed.points)
    for k in (1, 2):  # both start at the census orbit's s, on the census orbit
        assert got["point_s"][0, 0, k, 0] == 0.584
        assert same_orbit(to_solver(got["point_section"][0, 0, k, 0, :2]), census_cycle)
        # from the census's own point of the cycle (Newton starts at a seed's last point)
        assert np.max(np.abs(to_solver(got["point_state"][0, 0, k, 0]) - to_solver(orbit[slot]))) <= ORBIT_MATCH
        for j in range(n[k]):  # every point is a period-2 orbit (the solver's 1e-10, in the state)
            u, steps = got["point_state"][0, 0, k, j], int(got["point_steps_per_rev"][0, 0, k, j])
            end = trajectory(u, float(got["point_s"][0, 0, k, j]), 0.2, 0.5, study.model.params, steps_per_rev=steps,
                             revs=2).states[-1]
            assert np.max(np.abs(to_solver(end) - to_solver(u))) < 1e-6
    # upward: stable from the census orbit to the fold where it turns back; the census's multipliers
    mu = np.hypot(*got["point_multipliers"][0, 0, 1, 0])
    census_mu = np.hypot(*np.moveaxis(np.asarray(c["attractor_multipliers"][0, 0, 0, slot]), -1, 0))
    assert np.max(mu) == pytest.approx(np.max(census_mu), abs=1e-6) and np.max(mu) < 1
    bifs = [(float(s), BIFURCATION_TYPES[int(t)]) for s, t, b in zip(got["bif_s"][0, 0], got["bif_type"][0, 0],
                                                                     got["bif_branch"][0, 0]) if t >= 0 and b == 1]
    assert len(bifs) == 1 and bifs[0][1] == "fold" and FOLD[0] < bifs[0][0] < FOLD[1]
    assert (got["stable_from"][0, 0, 1, 0], got["stable_to"][0, 0, 1, 0]) == (0.584, bifs[0][0])


def test_bifurcations_json_and_md_name_the_census_branches(seeded, tmp_path):
    study, path, _, _ = seeded
    paths, _ = write_orbits_report(open_store(path), study, tmp_path)
    doc = json.loads(paths[0].read_text())
    assert [b["origin"] for b in doc["branches"]] == ["low-s", "census", "census"]
    assert all(set(b) == {"zeta0", "p", "period", "origin", "stable"} for b in doc["branches"])
    assert paths[1].read_text().count("| 0.2 | 0.5 | 2 | census |") == 2


def test_a_census_orbit_on_a_branch_adds_nothing_and_the_group_is_that_without_a_census(seeded, tmp_path):
    """The continuation from s = 0.57 passes the doubling at 0.5822; its period-2 branch carries both census orbits."""
    study, path, _, _ = seeded
    below = study.model_copy(update={"orbits": study.orbits.model_copy(update={"s_range": (0.57, 0.6)})})
    without = below.model_copy(update={"census": None})
    runs = {}
    for name, s in (("census", below), ("without", without)):
        copy = shutil.copytree(path, tmp_path / name / "store.zarr")
        runs[name] = run_orbit_cell(str(copy), orbits_context(s), cells(s)[0]), group_arrays(copy, GROUP)
    (with_census, a), (alone, b) = runs["census"], runs["without"]
    assert with_census.census == CensusSeeds(orbits=2, branches=0, on_branch=2, not_solved=0, left=0)
    assert alone.census is None and origins(a) == ["low-s", "doubling"]
    assert set(a) == set(b)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_a_cell_whose_census_is_not_complete_is_refused(seeded, tmp_path):
    study, path, _, _ = seeded
    copy = shutil.copytree(path, tmp_path / "store.zarr")
    for_writing(census_group(copy, "r+")["ensemble_done"])[0, 0, 0] = 0
    with pytest.raises(RuntimeError, match="the census of zeta0 = 0.2, p = 0.5 is not complete"):
        census_seeds(str(copy), orbits_context(study), cells(study)[0])


def test_a_store_missing_a_census_segment_and_the_orbits_resumes_to_the_same_bits(seeded, tmp_path):
    """A repaired store (a census segment's and the cell's orbits flags withdrawn): the run's stages,
    in the study's order, compute the census segment first and then the cell, from the census seeds."""
    study, path, _, want = seeded
    copy = shutil.copytree(path, tmp_path / "store.zarr")
    for_writing(census_group(copy, "r+")["ensemble_done"])[0, 0, 0] = 0
    for_writing(open_store(copy, mode="r+")[GROUP]["done"])[0, 0] = 0
    stages = [s for s in study_stages(study) if s.name != "detail"]  # the fixture computed no detail trajectories
    assert [(s.name, bool(s.pending(study, copy))) for s in stages] == \
        [("sweep", False), ("census", True), ("orbits", True)]
    for stage in stages:
        run_in_process(stage, study, copy)
    assert not any(s.pending(study, copy) for s in stages)
    got = group_arrays(copy, GROUP)
    for name, values in want.items():
        np.testing.assert_array_equal(got[name], values, err_msg=name)


def test_dask_run_on_other_segments_gives_the_same_bits_and_resumes(seeded, tmp_path):
    """Sweep and census stored in 1-point segments (the fixture's: 2), census and orbits on 2 worker processes."""
    from distributed import Client, LocalCluster

    from pipeline.commands.stages import run_alone, run_census

    study, _, result, want = seeded
    other = study.model_copy(update={"segment_points": 1})
    path = computed_store(tmp_path, other, (SweepStage(),))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        run_census(client, path, other)
        stats = run_alone(client, path, other, OrbitsStage())
        again = run_alone(client, path, other, OrbitsStage())
    assert (stats.cells, again.cells) == (1, 0) and stats.census == result.census and again.census is None
    got = group_arrays(path, GROUP)
    assert set(got) == set(want)
    for name, values in want.items():
        np.testing.assert_array_equal(got[name], values, err_msg=name)


def test_a_period_one_seed_is_its_point_and_a_bad_state_gives_none():
    u = np.array([0.01, 0.02, -0.4, 0.04, 0.01, 0.02, -0.4, 0.04, 0.3, 1.0])
    seed = orbit_seed(u, 0.5, 1, 0.05, 3.0, steps_per_rev=600)
    assert (seed.s, seed.period, seed.steps_per_rev) == (0.5, 1, 600) and np.array_equal(seed.points, u[None])

    assert orbit_seed(np.full(10, np.nan), 0.5, 2, 0.05, 3.0, steps_per_rev=600) is None
