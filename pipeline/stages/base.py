"""The one protocol every computation of ``rotorpipe run`` implements, and the tasks it hands out.

A stage says what it needs from earlier stages, what the store still lacks of it (resumable:
read from its done flags), the tasks that compute that (plain functions that run on a worker
and write their results through :mod:`pipeline.store`, idempotently and checksummed), what it
adds to the run's estimate, how its progress is shown and what a run reports of it, which
done flags it owns (``segments``: what ``rotorpipe verify`` checks and repair withdraws) and its
rows of ``rotorpipe plan`` (``plan_rows``). The execute layer runs any stage's tasks without
knowing which stage they belong to, the way xarray's core opens a file through a
``BackendEntrypoint`` it does not name. A stage's part of the report is a section in the report
layer, which a stage may not import: :mod:`pipeline.report.sections`.

Registering a stage: :mod:`pipeline.stages.registry`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Protocol, runtime_checkable

from ..store.segments import SegmentFlags


@dataclass(frozen=True)
class After:
    """An argument of a :class:`Task` that is the result of the task ``key`` (submitted before it)."""

    key: str


@dataclass(frozen=True)
class Task:
    """One call of a plain function on a worker.

    key : unique within the run (the executor adds a token), e.g. ``segment-z0-p1-seg2``.
    fn : the function; it writes its result into the store itself and returns a small summary.
    args : its arguments; each :class:`After` is replaced by that task's result.
    what : the task in words, for a fault message (``z0-p1-seg2 (zeta0 = 0.05, p = 3, s = 1 to 1.5)``).
    priority : among tasks ready at once, higher runs first (dask's priority); a chain's task gets
        the number of tasks its chain has left, itself included, so the longest chains go first and
        chains of equal length advance together.
    """

    key: str
    fn: Callable[..., Any]
    args: tuple
    what: str
    priority: int = 0

    @property
    def after(self) -> tuple[str, ...]:
        """Keys of the tasks whose results this one receives."""
        return tuple(a.key for a in self.args if isinstance(a, After))


@dataclass(frozen=True)
class Pending:
    """What a stage still has to compute in a store.

    work : the stage's own description of it (chains, task lists), handed back to its methods.
    n_pending : tasks left; n_total : tasks of the whole stage.
    """

    work: Any
    n_pending: int
    n_total: int

    def __bool__(self) -> bool:
        return self.n_pending > 0


@dataclass(frozen=True)
class PlanRows:
    """A stage's part of ``rotorpipe plan`` (which reads no store: the whole stage is counted).

    work : (label, value) rows of what it computes (tasks, RK4 steps), after the earlier stages' work.
    timing : (label, value) rows of how long it takes, after the kernel speed and the earlier stages'.
    seconds : its part of the predicted wall time on the plan's workers.
    A row whose value is empty is not shown.
    """

    work: tuple[tuple[str, str], ...]
    timing: tuple[tuple[str, str], ...]
    seconds: float


@runtime_checkable
class Stage(Protocol):
    """A computation of ``rotorpipe run``.

    name : its name, also its part of the estimate (``sweep``, ``census``, ``detail``).
    needs : names of the stages whose stored results it reads; they run before it.
    uses : names of stages whose stored results it reads when the study runs them too (the orbits
        stage seeds from the census's orbits); each such stage runs before it.
    summary : the :class:`pipeline.commands.run.RunSummary` field its statistics fill.
    display : ``"bar"`` (a progress bar of its tasks, for the run's main computation) or
        ``"lines"`` (one line per finished task).
    segments : its done flags and what they cover (:class:`pipeline.store.segments.SegmentFlags`).
    """

    name: str
    needs: tuple[str, ...]
    uses: tuple[str, ...]
    summary: str
    display: Literal["bar", "lines"]
    #: Its done flags and the arrays each covers: ``rotorpipe verify`` checks those chunks against
    #: the flags, and repair withdraws the flag of a segment with a bad chunk (``()``: none).
    segments: tuple[SegmentFlags, ...]

    def applies(self, study) -> bool:
        """Whether ``study`` asks for this stage."""

    def pending(self, study, store: Path) -> Pending:
        """What the store at ``store`` lacks of this stage (the stages it needs are complete)."""

    def tasks(self, study, store: Path, pending: Pending) -> Sequence[Task]:
        """The tasks of ``pending``, each after the tasks whose results it receives."""

    def seconds(self, study, pending: Pending, ns_per_step: float, workers: int) -> float:
        """Its part of the estimate: wall seconds of ``pending`` at ``ns_per_step`` on ``workers``."""

    def stats(self, results: list, wall_seconds: float, workers: int, requested: int) -> Any:
        """What the run reports of it, from its tasks' results."""

    def plan_rows(self, study, ns_per_step: float, workers: int) -> PlanRows:
        """Its rows of ``rotorpipe plan`` and its predicted seconds, for the whole stage on ``workers``."""
