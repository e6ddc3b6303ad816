"""A real run of jobs/smoke.yaml through the Python API, shared by the API tests."""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from pathlib import Path

import pytest

import rotorpipe
from session_builds import built_once

REPO = Path(__file__).resolve().parents[2]
SMOKE = REPO / "jobs" / "smoke.yaml"
#: The file, next to the run's output, that keeps what ``rotorpipe.run`` returned.
SUMMARY = "summary.pickle"


@dataclass(frozen=True)
class ApiRun:
    """The output directory of the run and what :func:`rotorpipe.run` returned."""

    out: Path
    summary: rotorpipe.RunSummary


@pytest.fixture(scope="session")
def api_run(tmp_path_factory) -> ApiRun:
    """jobs/smoke.yaml run once by ``rotorpipe.run`` (embedded cluster, 2 workers) for the whole
    session (:func:`session_builds.built_once`), with what it returned; read-only for tests."""

    def build(root: Path) -> None:
        summary = rotorpipe.run(SMOKE, out=root / "smoke", workers=2)
        (root / SUMMARY).write_bytes(pickle.dumps(summary))

    root = built_once(tmp_path_factory, "api", build)
    return ApiRun(root / "smoke", pickle.loads((root / SUMMARY).read_bytes()))


@pytest.fixture(scope="session")
def results(api_run):
    """The run's results as :func:`rotorpipe.open_results` gives them."""
    return rotorpipe.open_results(api_run.out)
