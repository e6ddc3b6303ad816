"""Directories that a test session builds once, whatever the number of pytest-xdist workers.

Session-scoped fixtures are per process: under ``-n 2`` each worker would build its own.
:func:`built_once` builds such a directory once in the session's base folder, which the workers
share (a file lock makes the others wait for the first). Tests read these directories only.
"""

from __future__ import annotations

import fcntl
import os
import shutil
from collections.abc import Callable
from pathlib import Path


def built_once(tmp_path_factory, name: str, build: Callable[[Path], object]) -> Path:
    """The directory ``name`` that ``build(directory)`` fills, built once per test session.

    Under pytest-xdist every worker process has its own session fixtures; the directory lives
    in the session's base folder, which the workers share, and the first worker to need it builds
    it while the others wait on a file lock (they would only have built the same thing again).
    Without xdist it lives in this process's base folder. Read-only for the tests.
    """
    basetemp = tmp_path_factory.getbasetemp()
    root = basetemp.parent if os.environ.get("PYTEST_XDIST_WORKER") else basetemp
    target, done = root / f"built-{name}", root / f"built-{name}.done"
    with open(root / f"built-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed (or this process dies)
        if not done.exists():
            shutil.rmtree(target, ignore_errors=True)  # what a worker that failed half-way left
            target.mkdir()
            build(target)
            done.touch()
    return target
