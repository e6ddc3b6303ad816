"""The validated, frozen :class:`Study` and how it is built from YAML data.

Validation happens before anything runs. Every refusal is a :class:`StudyError`
whose one-line message names the field path, the value and what is allowed.
Where each job lives: the YAML schema (:mod:`pipeline.schema`), the wording of
refusals (:mod:`pipeline.messages`), reading the file (:mod:`pipeline.study_file`)
and grid helpers (:mod:`pipeline.grid`). The rest of rotorpipe sees the frozen
dataclasses below.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from rotorkernel import N_STATE, ModelParams, static_state
from rotorkernel import refine
from rotorkernel.bands import BandSettings
from rotorkernel.classify import ClassifySettings

from .census import Census
from .census_study import BAND_KEY, band_settings, census_settings, published_setting
from .compare import PublishedTable, published_data
from .errors import StudyError
from .grid import check_range, min_steps_per_rev, s_grid, unique_values
from .messages import pydantic_message
from .schema import CLUSTER_KINDS, SRangeIn, StudyIn
from .study_file import read_study_file
from .study_figures import CellRef, DetailSpec, Figures, ForcesSpec, figures_on_grid  # noqa: F401 (re-exported)

#: A study above this many RK4 steps (about 4 core-hours at ~150 ns per step)
#: needs ``--force``: it is more likely a typo than an intent.
MAX_STEPS_WITHOUT_FORCE = 1e11
#: Upper bound of detail_revs x steps_per_rev: rows of one detail trajectory (2e6 rows = 160 MB).
MAX_DETAIL_ROWS = 2_000_000
#: Names become directory names: keep them portable.
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class Numerics:
    """Integration settings shared by every point of a study.

    steps_per_rev : RK4 steps per revolution (step h = 2 pi / steps_per_rev).
    transient_revs : revolutions discarded at each s before recording.
    record_revs : revolutions recorded on the stroboscopic section at each s.
    lyapunov : estimate the largest Lyapunov exponent over the record.
    max_steps_per_rev : largest step count of per-point refinement: a point that
        diverges or fails the error check is recomputed from its start state at
        2x, 4x, ... steps_per_rev up to this (:mod:`rotorkernel.refine`).
    tolerance : error tolerance of a point, clearance units (one revolution at n
        and at 2n steps from the final state must agree within it).
    after_divergence : where a chain goes on after a point that diverged at every
        step count: ``continue`` from that point's start state (status continued)
        or ``initial``: restart from the initial state (status restarted).
    """

    steps_per_rev: int = 600
    transient_revs: int = 1000
    record_revs: int = 100
    lyapunov: bool = True
    max_steps_per_rev: int = refine.MAX_STEPS_PER_REV
    tolerance: float = refine.TOLERANCE
    after_divergence: str = refine.AFTER_DIVERGENCE

    @property
    def steps_per_point(self) -> int:
        """RK4 steps spent on one s-point (transient + record)."""
        return (self.transient_revs + self.record_revs) * self.steps_per_rev


@dataclass(frozen=True)
class Cluster:
    """Where the tasks run: ``kind`` local or a dask-jobqueue batch system.

    jobs : batch jobs to start (one dask worker group each); ignored for local.
    options : keyword arguments for the dask-jobqueue cluster class (cores,
        memory, queue, account, walltime, ...), as sorted (key, value) pairs.
    """

    kind: str = "local"
    jobs: int = 1
    options: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class Execution:
    """How to execute; does not change any computed number."""

    workers: int | None = None
    cluster: Cluster = Cluster()


@dataclass(frozen=True)
class Study:
    """A validated study: the model, the (zeta0, p, s) grid, numerics and report settings.

    ``s`` is the speed-ratio grid, swept upward with continuation in every cell.
    ``initial_state`` is the state at the first s of every cell (10 values).
    ``segment_points`` s-points per task; never changes a computed number.
    ``audit`` (``report.audit``): the report stage also runs the convergence
    audit (:mod:`pipeline.audit`) and links audit.json and audit.md.
    """

    name: str
    model: ModelParams
    zeta0: tuple[float, ...]
    p: tuple[float, ...]
    s: tuple[float, ...]
    numerics: Numerics
    initial_state: tuple[float, ...]
    segment_points: int
    output: Path
    execution: Execution = Execution()
    classify: ClassifySettings = ClassifySettings()
    s_window: tuple[float, float] = (2.35, 6.0)
    figures: Figures = Figures()
    audit: bool = False
    census: Census | None = None
    bands: BandSettings = BandSettings()
    published: PublishedTable | None = None

    @property
    def n_points(self) -> int:
        """Number of (zeta0, p, s) points."""
        return len(self.zeta0) * len(self.p) * len(self.s)

    @property
    def total_steps(self) -> int:
        """RK4 steps of the whole sweep (Lyapunov companion excluded)."""
        return self.n_points * self.numerics.steps_per_point

    def identity(self) -> dict[str, Any]:
        """Everything that determines the numbers in the store (not name, paths or execution)."""
        return {
            "model": self.model.as_dict(),
            "grid": {"zeta0": list(self.zeta0), "p": list(self.p), "s": list(self.s)},
            "numerics": asdict(self.numerics),
            "initial_state": list(self.initial_state),
            "segment_points": self.segment_points,
            **({"census": self.census.identity()} if self.census is not None else {}),
        }

    def identity_hash(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`identity`."""
        return hashlib.sha256(canonical_json(self.identity()).encode()).hexdigest()

    def canonical(self) -> dict[str, Any]:
        """The whole study as plain JSON data (recorded in the store and the manifest)."""
        fig = self.figures
        return {
            "name": self.name,
            **self.identity(),
            "classify": {**asdict(self.classify), BAND_KEY: self.bands.fraction},
            "report": {"s_window": list(self.s_window), "audit": self.audit,
                       **({"published": published_data(self.published)} if self.published is not None else {})},
            "figures": {
                "bifurcation": [fig.bifurcation.zeta0, fig.bifurcation.p],
                "detail": [fig.detail.zeta0, fig.detail.p, list(fig.detail.s)],
                "forces": [fig.forces.zeta0, fig.forces.s],
                "detail_revs": self.figures.detail_revs,
            },
        }

    def with_numerics(self, **changes: Any) -> Study:
        """A copy with some numerics replaced (for experiments)."""
        return Study(**{**{f.name: getattr(self, f.name) for f in fields(self)},
                        "numerics": Numerics(**{**asdict(self.numerics), **changes})})


def canonical_json(data: Any) -> str:
    """Deterministic JSON: sorted keys, no whitespace, floats as repr."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _initial_state(value: str | list[float]) -> tuple[float, ...]:
    if value == "static":
        return tuple(float(x) for x in static_state())
    if len(value) != N_STATE:
        raise StudyError(
            f"initial_state has {len(value)} values: must be 'static' or {N_STATE} numbers "
            "(x0, vx0, y0, vy0, x2, vx2, y2, vy2, eps, phi)"
        )
    if not 0.0 < value[8] < 1.0:
        raise StudyError(f"initial_state[8] (eps) = {value[8]!r}: must lie in (0, 1), the oil-film model's domain")
    return tuple(float(x) for x in value)


def _classify(raw: dict[str, Any]) -> ClassifySettings:
    names = [f.name for f in fields(ClassifySettings)]
    for key, value in raw.items():
        if key not in names:
            raise StudyError(f"classify.{key}: unknown key; allowed here: {', '.join(names)}")
        default = getattr(ClassifySettings(), key)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if isinstance(default, int) and not isinstance(default, bool):
            ok = isinstance(value, int) and not isinstance(value, bool)
        if not ok or (isinstance(value, float) and not math.isfinite(value)):
            kind = "an integer" if isinstance(default, int) else "a finite number"
            raise StudyError(f"classify.{key} = {value!r}: must be {kind}")
    try:
        return ClassifySettings(**raw)
    except ValueError as exc:
        raise StudyError(f"classify: {exc}") from None


def _validated(data: Any) -> StudyIn:
    """``data`` checked against the schema; :class:`StudyError` with the one-line refusal."""
    if data is None:
        raise StudyError("the study is empty: it must be a YAML mapping of keys (name, grid, ...)")
    if not isinstance(data, dict):
        raise StudyError(f"the study must be a YAML mapping of keys (name, grid, ...), got {type(data).__name__}")
    try:
        raw = StudyIn.model_validate(data)
    except ValidationError as exc:
        raise StudyError(pydantic_message(exc)) from None
    if not NAME_PATTERN.match(raw.name):
        raise StudyError(f"name = {raw.name!r}: must be letters, digits, '_', '-' or '.', starting with a letter or digit")
    return raw


def _s_values(raw: StudyIn) -> tuple[float, ...]:
    """The s-grid: a decimal range, or an upward list of positive values."""
    if isinstance(raw.grid.s, SRangeIn):
        return s_grid(raw.grid.s.start, raw.grid.s.stop, raw.grid.s.step)
    if not raw.grid.s:
        raise StudyError("grid.s = []: give at least one s, or {start, stop, step}")
    s = unique_values("grid.s", raw.grid.s)
    check_range("grid.s", s, low=0.0, strict=True, why="the equations divide by s")
    for i in range(1, len(s)):
        if s[i] <= s[i - 1]:
            raise StudyError(f"grid.s[{i}] = {s[i]!r}: must be > grid.s[{i - 1}] = {s[i - 1]!r} (the sweep goes upward)")
    return s


def _check_numerics(raw: StudyIn, model: ModelParams, s: tuple[float, ...]) -> None:
    """Checks across sections: RK4 stability at the lowest s, the s-window, cluster kind, detail size."""
    n = raw.numerics
    need = min_steps_per_rev(model, s[0])
    if n.steps_per_rev < need:
        raise StudyError(
            f"numerics.steps_per_rev = {n.steps_per_rev}: must be >= {need} for RK4 to be stable "
            f"at the lowest s = {s[0]:g}"
        )
    if n.max_steps_per_rev < n.steps_per_rev:
        raise StudyError(
            f"numerics.max_steps_per_rev = {n.max_steps_per_rev}: must be >= numerics.steps_per_rev = "
            f"{n.steps_per_rev} (refinement only doubles the step count)"
        )
    lo, hi = raw.report.s_window
    if not lo <= hi:
        raise StudyError(f"report.s_window = {[lo, hi]}: the first value must be <= the second")
    kind = raw.execution.cluster.kind
    if kind not in CLUSTER_KINDS:
        raise StudyError(f"execution.cluster.kind = {kind!r}: must be one of {', '.join(CLUSTER_KINDS)}")
    rows = raw.figures.detail_revs * n.steps_per_rev
    if rows > MAX_DETAIL_ROWS:
        raise StudyError(
            f"figures.detail_revs = {raw.figures.detail_revs}: with {n.steps_per_rev} steps per revolution "
            f"that is {rows} stored states per trajectory; at most {MAX_DETAIL_ROWS} are allowed"
        )


def study_from_data(data: Any, *, force: bool = False, base: Path | None = None) -> Study:
    """Validate parsed YAML data and build the frozen :class:`Study`.

    ``base`` is the study file's folder, which ``report.published`` is relative to.
    """
    raw = _validated(data)
    model = ModelParams(**raw.model.model_dump())
    zeta0 = unique_values("grid.zeta0", raw.grid.zeta0)
    check_range("grid.zeta0", zeta0, low=0.0, strict=False, why="a damping coefficient cannot be negative")
    p = unique_values("grid.p", raw.grid.p)
    check_range("grid.p", p, low=0.0, strict=True, why="the exponent of F = c0 sgn(v)|v|^p")
    s = _s_values(raw)
    _check_numerics(raw, model, s)
    cluster = raw.execution.cluster
    study = Study(
        name=raw.name,
        model=model,
        zeta0=zeta0,
        p=p,
        s=s,
        numerics=Numerics(**raw.numerics.model_dump()),
        initial_state=_initial_state(raw.initial_state),
        segment_points=min(raw.segment_points, len(s)),
        output=Path(raw.output if raw.output is not None else os.path.join("results", raw.name)),
        execution=Execution(raw.execution.workers,
                            Cluster(cluster.kind, cluster.jobs, tuple(sorted(cluster.options.items())))),
        classify=_classify(band_settings(raw.classify)[1]),
        s_window=(float(raw.report.s_window[0]), float(raw.report.s_window[1])),
        figures=figures_on_grid(raw.figures, zeta0, p, s),
        audit=raw.report.audit,
        census=census_settings(raw.census),
        bands=band_settings(raw.classify)[0],
        published=published_setting(raw.report.published, base),
    )
    if study.total_steps > MAX_STEPS_WITHOUT_FORCE and not force:
        raise StudyError(
            f"grid: {study.n_points} points x {study.numerics.steps_per_point} steps = {study.total_steps:.3g} "
            f"RK4 steps exceeds {MAX_STEPS_WITHOUT_FORCE:.0e}; pass --force if you mean it"
        )
    return study


def load_study(path: str | Path, *, force: bool = False) -> Study:
    """Read and validate a study file. Raises :class:`StudyError` with a one-line message."""
    path = Path(path)
    data = read_study_file(path)
    try:
        return study_from_data(data, force=force, base=path.parent)
    except StudyError as exc:
        raise StudyError(f"{path}: {exc}") from None


def study_from_canonical(data: dict[str, Any], output: str | Path) -> Study:
    """Rebuild the :class:`Study` a store records (its :meth:`Study.canonical` form)."""
    fig = data["figures"]
    raw = {
        "name": data["name"],
        "model": data["model"],
        "grid": data["grid"],
        "numerics": data["numerics"],
        "initial_state": data["initial_state"],
        "segment_points": data["segment_points"],
        "output": str(output),
        "classify": data["classify"],
        "report": data["report"],
        **({"census": data["census"]} if "census" in data else {}),
        "figures": {
            "bifurcation": {"zeta0": fig["bifurcation"][0], "p": fig["bifurcation"][1]},
            "detail": {"zeta0": fig["detail"][0], "p": fig["detail"][1], "s": fig["detail"][2]},
            "forces": {"zeta0": fig["forces"][0], "s": fig["forces"][1]},
            "detail_revs": fig["detail_revs"],
        },
    }
    return study_from_data(raw, force=True)
