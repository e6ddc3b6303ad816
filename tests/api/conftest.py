"""A real run of jobs/smoke.yaml through the Python API, shared by the API tests."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

import rotorpipe

REPO = Path(__file__).resolve().parents[2]
SMOKE = REPO / "jobs" / "smoke.yaml"


@dataclass(frozen=True)
class ApiRun:
    """The output directory of the run and what :func:`rotorpipe.run` returned."""

    out: Path
    summary: rotorpipe.RunSummary


@pytest.fixture(scope="session")
def api_run(tmp_path_factory) -> ApiRun:
    """jobs/smoke.yaml run once by ``rotorpipe.run`` (embedded cluster, 2 workers); read-only for tests."""
    out = tmp_path_factory.mktemp("api") / "smoke"
    return ApiRun(out, rotorpipe.run(SMOKE, out=out, workers=2))


@pytest.fixture(scope="session")
def results(api_run):
    """The run's results as :func:`rotorpipe.open_results` gives them."""
    return rotorpipe.open_results(api_run.out)
