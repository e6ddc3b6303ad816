"""How the suite is spread over pytest-xdist's workers (``-n 2 --dist loadgroup``, see pyproject.toml).

Tests that share a module- or class-scoped fixture (a dask cluster, a reference store,
the local SLURM of tests/pipeline/test_slurm.py, the concurrent refusals of
test_bad_input.py) form one group and run on one worker, so the fixture is built
once; every other test is scheduled on its own. The slowest modules start first, so
that none of them is left to run alone at the end. Without xdist (``-p no:xdist``)
the groups are inert and only the order changes.
"""

from __future__ import annotations

import os

import pytest

#: Modules by their tests' total time on a clean clone (``.ci/run``'s durations, slowest first);
#: the rest follow in collection order.
SLOWEST_FIRST = (
    "tests/pipeline/test_bad_input.py",
    "tests/pipeline/test_runtime_faults.py",
    "tests/pipeline/test_faults.py",
    "tests/pipeline/test_census.py",
    "tests/rotorkernel/test_ensemble.py",
    "tests/pipeline/test_slurm.py",
    "tests/pipeline/test_cell.py",
    "tests/pipeline/test_integrity_cli.py",
    "tests/pipeline/test_resume.py",
    "tests/pipeline/test_report.py",
    "tests/pipeline/test_census_cli.py",
    "tests/pipeline/test_run_cli.py",
    "tests/pipeline/test_write_order.py",
    "tests/api/test_bad_input.py",
)
#: Fixture scopes whose instance is shared by the tests of one module (or class).
SHARED_SCOPES = ("module", "class", "package")


def _module(item: pytest.Item) -> str:
    return item.nodeid.split("::", 1)[0]


def _shares_a_module_fixture(item: pytest.Item) -> bool:
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return False
    return any(defs and defs[-1].scope in SHARED_SCOPES for defs in info.name2fixturedefs.values())


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile every kernel into numba's cache first, once, in one process per core
    (:func:`rotorkernel.warmup.compile_kernels`), before xdist starts its workers (its own hook runs
    last): otherwise every test process that starts while the cache is empty compiles the same
    kernels at once. Tests of the compiling itself use caches of their own."""
    if hasattr(session.config, "workerinput"):  # an xdist worker: the controller compiled them
        return
    from rotorkernel.warmup import MODE_P, compile_kernels

    compile_kernels(MODE_P.values(), processes=len(os.sched_getaffinity(0)))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    rank = {module: k for k, module in enumerate(SLOWEST_FIRST)}
    items.sort(key=lambda item: rank.get(_module(item), len(rank)))  # stable: a module's tests stay in order
    for item in items:
        if _shares_a_module_fixture(item):
            item.add_marker(pytest.mark.xdist_group(_module(item)))
