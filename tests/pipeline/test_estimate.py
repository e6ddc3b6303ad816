"""The run estimate's parts: start-up, kernels (numba cache cold or warm), workers, sweep, report."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from pipeline.commands import estimate as E
from pipeline.study.study import load_study

from tests.pipeline.conftest import REPO, SMOKE

#: Asks a fresh process whether the sweep kernels are in numba's cache, then (with "fill") fills it.
PROBE = """
import sys
from pipeline.commands.estimate import kernels_cached
print(kernels_cached())
if sys.argv[1] == "fill":
    from rotorkernel import static_state, sweep
    sweep(static_state(), [2.0], 0.05, 3.0, steps_per_rev=60, transient_revs=1, record_revs=1)
"""


def _probe(cache_dir, action: str) -> bool:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    res = subprocess.run([sys.executable, "-c", PROBE, action], env=env, capture_output=True, text=True,
                         cwd=REPO, timeout=600)
    assert res.returncode == 0, res.stderr
    return res.stdout.strip().splitlines()[0] == "True"


def test_kernels_cached_tells_an_empty_cache_from_a_filled_one(tmp_path):
    assert _probe(tmp_path, "fill") is False  # an empty cache folder: the kernels would compile
    assert _probe(tmp_path, "look") is True   # the same folder once a process compiled them


def _estimate(**changes) -> E.RunEstimate:
    kw = dict(sweep=10.0, census=0.0, detail=0.5, n_points=100, n_figures=4, local_cluster=True, cached=True)
    return E.run_estimate(**(kw | changes))


def test_compilation_follows_the_cache_and_start_up_the_cluster_kind():
    warm, cold = _estimate(), _estimate(cached=False)
    assert (warm.compile, cold.compile) == (E.COMPILE_WARM_S, E.COMPILE_COLD_S)
    assert cold.total - warm.total == pytest.approx(E.COMPILE_COLD_S - E.COMPILE_WARM_S)
    assert "numba cache empty" in cold.text() and "numba cache empty" not in warm.text()
    batch = _estimate(local_cluster=False)
    assert warm.startup - batch.startup == pytest.approx(E.CLUSTER_START_S)
    assert batch.startup == E.COMMAND_START_S


def test_report_part_grows_with_points_and_figures():
    base = _estimate()
    assert _estimate(n_figures=5).report - base.report == pytest.approx(E.FIGURE_S)
    assert _estimate(n_points=1100).report - base.report == pytest.approx(1000 * E.CLASSIFY_S_PER_POINT)
    assert base.report == pytest.approx(E.REPORT_BASE_S + 100 * E.CLASSIFY_S_PER_POINT + 4 * E.FIGURE_S)


def test_total_is_the_sum_of_the_parts_and_the_text_names_them():
    est = _estimate(census=2.0)
    assert est.total == pytest.approx(sum(v for _, v in est.parts()))
    text = est.text()
    for name in ("start-up", "kernels (numba cache)", "workers ready", "sweep", "census", "detail trajectories",
                 "report"):
        assert name in text, text
    assert "census" not in _estimate().text()  # a zero part is left out
    rest = est.text(first=2)  # once the cluster answers and the client has its kernels
    assert "start-up" not in rest and "kernels" not in rest
    assert rest.startswith(f"about {est.total - est.startup - est.compile:.0f} s")


def test_a_short_study_is_not_estimated_at_zero():
    """A run whose sweep takes a fraction of a second still starts, loads kernels and writes a report."""
    study = load_study(SMOKE)
    est = E.study_estimate(study, sweep=0.2, census=0.0, ns_per_step=150.0, cached=True)
    assert est.total > 10 * est.sweep and est.report > E.REPORT_BASE_S


def test_figure_count_is_what_the_report_draws(smoke_run):
    from pipeline.report.workers import figure_count

    assert figure_count(load_study(SMOKE)) == len(list((smoke_run / "figures").glob("fig*.png")))
