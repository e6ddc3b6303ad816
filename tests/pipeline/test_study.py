"""Study files: the s-grid without float drift, the shipped jobs, `rotorpipe plan`, batch clusters."""

from __future__ import annotations

import importlib.util
import re
import socket
from decimal import Decimal

import pytest

from conftest import REPO, describe, flat, run_cli, study_data, write_study
from pipeline.study.grid import s_grid
from pipeline.study.study import load_study


@pytest.mark.parametrize(
    ("start", "stop", "step", "n", "decimals"),
    [(0.05, 6.0, 0.05, 120, 2), (0.1, 0.3, 0.1, 3, 1), (0.5, 4.7, 0.3, 15, 1), (1.0, 1.0, 0.5, 1, 0),
     (0.001, 0.01, 0.001, 10, 3), (0.05, 6.04, 0.05, 120, 2)],
    ids=["paper", "tenths", "smoke", "single", "thousandths", "stop-between-points"],
)
def test_s_grid_is_exactly_the_decimal_grid(start, stop, step, n, decimals):
    s = s_grid(start, stop, step)
    assert len(s) == n
    for k, v in enumerate(s):
        exact = Decimal(repr(start)) + k * Decimal(repr(step))
        assert v == float(exact)  # the nearest double to the decimal value: no accumulated drift
        assert Decimal(repr(v)).as_tuple().exponent >= -decimals or v == round(v, decimals)


def test_naive_accumulation_would_drift_but_the_grid_does_not():
    naive, x = [], 0.05
    for _ in range(120):
        naive.append(x)
        x += 0.05
    s = s_grid(0.05, 6.0, 0.05)
    assert naive[-1] != 6.0 and s[-1] == 6.0
    assert s[46] == 2.35 and s.index(2.35) == 46


def test_shipped_studies_load():
    paper = load_study(REPO / "jobs" / "paper.yaml")
    assert (paper.zeta0, paper.p) == ((0.01, 0.02, 0.05, 0.1, 0.2), (0.5, 1.0, 2.0, 3.0))
    assert len(paper.s) == 120 and paper.total_steps == 20 * 120 * 1100 * 600
    slurm = load_study(REPO / "jobs" / "paper-slurm.yaml")
    assert slurm.identity() == paper.identity()  # the same computation, elsewhere
    assert slurm.execution.cluster.kind == "slurm" and slurm.execution.cluster.jobs == 20
    assert dict(slurm.execution.cluster.options)["cores"] == 1


def _expected_batch(width: int) -> tuple[str, int]:
    """The batch line plan prints for the paper on 4 workers at vector width ``width``, and its chains."""
    if width >= 5:  # 20 cells / 4 workers: the 5 zeta0 of each p, each p one chain
        return "batch │ 5 cells of one p per task (SIMD lanes), bounded by 20 cells / 4 workers: 4 chains", 4
    if width >= 2:  # per p whole batches of ``width`` cells; the cells left over from every p together
        full, rest = divmod(5, width)
        chains = 4 * full + -(-4 * rest // width)
        mixed = -(-4 * rest // width)
        return (f"batch │ {width} cells per task (SIMD lanes; cells of one p, and those left over from every p "
                f"together in {mixed} of the chains), bounded by the vector width ({width} doubles): "
                f"{chains} chains"), chains
    return "batch │ 1 cell per task (the scalar kernel)", 20


def test_plan_prints_the_plan_and_writes_nothing(tmp_path):
    from rotorkernel.lanes import vector_width

    res = run_cli("plan", REPO / "jobs" / "paper.yaml", "--workers", "4", cwd=tmp_path)
    assert res.returncode == 0, describe(res)
    text = flat(res.stdout)
    batch, chains = _expected_batch(vector_width())
    unwrapped = text.replace(" │ │ │ ", " ")  # a value rich wrapped onto the next row, joined again
    for expected in ("20 = 5 x 4", "120 (0.05 ... 6)", "12 of <= 10 points", "tasks │ 240", "1.584e+09",
                     "ns per step", "on 4 workers",
                     "largest useful worker count │ 20 (20 independent chains, one cell each)", batch,
                     "refinement │ adds work, not in the estimate", "(up to 76800)"):
        assert expected in unwrapped, text
    assert list(tmp_path.iterdir()) == []
    critical = float(re.search(r"critical path │ ([0-9.]+) s", text).group(1))
    wall = float(re.search(r"sweep wall time │ ([0-9.]+) s on 4 workers", text).group(1))
    if chains == 4:  # 4 equal chains on 4 workers: the sweep takes one critical path
        assert wall == pytest.approx(critical, rel=0.02, abs=1.0), text
    else:  # more chains than workers: never less than the critical path
        assert wall >= critical * 0.98, text
    total = float(re.search(r"predicted wall time │ about ([0-9.]+) s: start-up", text).group(1))
    assert total > wall and "report" in text.split("predicted wall time", 1)[1], text


def test_plan_of_a_batch_study_predicts_for_its_jobs(tmp_path):
    res = run_cli("plan", REPO / "jobs" / "paper-slurm.yaml", cwd=tmp_path)
    assert res.returncode == 0, describe(res)
    text = flat(res.stdout)
    critical = float(re.search(r"critical path │ ([0-9.]+) s", text).group(1))
    wall = float(re.search(r"sweep wall time │ ([0-9.]+) s on 20 workers", text).group(1))
    assert wall == critical, text  # one job per chain: the sweep takes the longest chain's time


@pytest.mark.skipif(importlib.util.find_spec("dask_jobqueue") is not None,
                    reason="dask-jobqueue is installed here; this checks the message for when it is not")
def test_batch_cluster_without_dask_jobqueue_is_a_clear_error(tmp_path):
    data = study_data(name="batch", execution={"cluster": {"kind": "slurm", "jobs": 2, "options": {"cores": 1}}})
    res = run_cli("run", write_study(tmp_path / "batch.yaml", data), "--out", tmp_path / "out")
    assert res.returncode == 2, describe(res)
    assert "execution.cluster.kind = 'slurm' needs dask-jobqueue" in flat(res.stderr)
    assert "Traceback" not in res.stderr and not (tmp_path / "out").exists()


def test_refused_scheduler_leaves_no_new_directories(tmp_path):
    out = tmp_path / "new" / "deeper" / "out"
    with socket.socket() as dead:  # bound, never listening: connections are refused, the port stays ours
        dead.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{dead.getsockname()[1]}"
        res = run_cli("run", REPO / "jobs" / "smoke.yaml", "--out", out, "--scheduler", address)
    assert res.returncode == 2, describe(res)
    assert list(tmp_path.iterdir()) == []
