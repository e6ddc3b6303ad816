"""Reading a study file and running it from Python, without the command line's console output."""

from __future__ import annotations

import os
from pathlib import Path

from rich.console import Console

from pipeline.errors import UserError
from pipeline.commands.run import RunOptions, RunSummary, run_study
from pipeline.study.study import Study
from pipeline.study.study import load_study as _load_study


def load_study(path: str | os.PathLike, *, force: bool = False) -> Study:
    """Read and validate a study file (YAML) into a frozen :class:`Study`.

    ``force`` accepts a study above the size limit (``rotorpipe run --force``).
    Raises :class:`UserError` (a :class:`StudyError`) whose message has one line per
    problem, each naming the field, the value and what is allowed.
    """
    return _load_study(path, force=force)


def run(
    study: Study | str | os.PathLike,
    *,
    out: str | os.PathLike | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    scheduler_file: str | os.PathLike | None = None,
    overwrite: bool = False,
    force: bool = False,
    progress: bool = False,
) -> RunSummary:
    """Run a study as ``rotorpipe run`` does, and return what the run did.

    study : a :class:`Study` or the path of a study file.
    out : output directory; default the study's ``output`` (``results/<name>``).
    workers : worker processes of the embedded local cluster (default: the study's
        ``execution.workers``, else one per core); not with ``scheduler``/``scheduler_file``.
    scheduler, scheduler_file : use a running dask cluster instead.
    overwrite : delete an existing store and compute everything again.
    force : accept a study file above the size limit (only when ``study`` is a path).
    progress : print the cluster line and progress to stderr, as the command does;
        by default nothing is printed.

    An existing store of the same study is resumed: only missing segments are
    computed, then the detail trajectories and the report are rewritten. Returns a
    :class:`RunSummary` (``store``, ``manifest``, ``computed``/``skipped`` segments,
    ``stats``, ``total_seconds``, ``diverged``). Bad input raises :class:`UserError`
    before anything is computed.
    """
    if workers is not None and workers < 1:
        raise UserError(f"workers = {workers}: must be >= 1")
    if workers is not None and (scheduler or scheduler_file):
        raise UserError("workers sizes the embedded local cluster: it cannot be used with "
                        "scheduler or scheduler_file (size that cluster where it is started)")
    the_study = study if isinstance(study, Study) else load_study(study, force=force)
    if workers is not None and the_study.execution.cluster.kind != "local":
        raise UserError(f"workers sizes the embedded local cluster; this study runs on a "
                        f"{the_study.execution.cluster.kind} cluster (set execution.cluster.jobs instead)")
    target = Path(out) if out is not None else the_study.output
    console = Console(stderr=True) if progress else Console(quiet=True)
    opts = RunOptions(target, workers, scheduler, None if scheduler_file is None else str(scheduler_file),
                      overwrite)
    return run_study(the_study, opts, console)
