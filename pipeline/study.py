"""Study files: YAML (safe loading only) -> validated, frozen :class:`Study`.

Validation happens before anything runs. Every refusal is a :class:`StudyError`
whose one-line message names the field path, the value and what is allowed.
The pydantic models below are the YAML edge only; the rest of rotorpipe sees
the frozen dataclasses.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from dataclasses import asdict, dataclass, fields
from decimal import Decimal
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from rotorkernel import N_STATE, ModelParams, static_state
from rotorkernel.classify import ClassifySettings

from .errors import StudyError

#: The RK4 stability interval on the imaginary axis is |h w| <= 2 sqrt(2); a
#: little margin keeps the step clearly inside it.
RK4_STABILITY_LIMIT = 2.7
#: A study above this many RK4 steps (about 4 core-hours at ~150 ns per step)
#: needs ``--force``: it is more likely a typo than an intent.
MAX_STEPS_WITHOUT_FORCE = 1e11
#: Refuse s-grids with more points than this outright (memory of the plan).
MAX_GRID_POINTS = 1_000_000
#: Upper bound of steps_per_rev: 100x the published 600 is far past any accuracy need.
MAX_STEPS_PER_REV = 100_000
#: Upper bound of detail_revs x steps_per_rev: rows of one detail trajectory (2e6 rows = 160 MB).
MAX_DETAIL_ROWS = 2_000_000
#: Cluster kinds: the embedded local cluster, and the dask-jobqueue batch systems.
CLUSTER_KINDS = ("local", "slurm", "pbs", "sge", "lsf", "htcondor", "moab", "oar")
#: Names become directory names: keep them portable.
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


Pos = Field(gt=0)


class ModelIn(_In):
    Pm: float = Field(ModelParams.Pm, gt=0)
    Pk: float = Field(ModelParams.Pk, gt=0)
    Pr: float = Field(ModelParams.Pr, ge=0)
    b: float = Field(ModelParams.b, ge=0)
    alpha: float = Field(ModelParams.alpha, gt=0)
    zeta2: float = Field(ModelParams.zeta2, ge=0)
    gamma: float = Field(ModelParams.gamma, gt=0)


class SRangeIn(_In):
    start: float = Field(gt=0)
    stop: float = Field(gt=0)
    step: float = Field(gt=0)


class GridIn(_In):
    zeta0: list[float] = Field(min_length=1)
    p: list[float] = Field(min_length=1)
    s: SRangeIn | list[float]


class NumericsIn(_In):
    steps_per_rev: int = Field(600, ge=4, le=MAX_STEPS_PER_REV)
    transient_revs: int = Field(1000, ge=0)
    record_revs: int = Field(100, ge=1)
    lyapunov: bool = True


class ClusterIn(_In):
    kind: str = "local"
    jobs: int = Field(1, ge=1)
    options: dict[str, Any] = Field(default_factory=dict)


class ExecutionIn(_In):
    workers: int | None = Field(None, ge=1)
    cluster: ClusterIn = Field(default_factory=ClusterIn)


class CellRefIn(_In):
    zeta0: float
    p: float


class DetailIn(_In):
    zeta0: float
    p: float
    s: list[float] = Field(min_length=1)


class ForcesIn(_In):
    zeta0: float
    s: float


class FiguresIn(_In):
    bifurcation: CellRefIn = CellRefIn(zeta0=0.05, p=3.0)
    detail: DetailIn = DetailIn(zeta0=0.05, p=3.0, s=[0.5, 0.55, 1.2, 2.35, 4.6])
    forces: ForcesIn = ForcesIn(zeta0=0.05, s=4.4)
    detail_revs: int = Field(100, ge=1)


class ReportIn(_In):
    s_window: list[float] = Field([2.35, 6.0], min_length=2, max_length=2)


class StudyIn(_In):
    name: str
    model: ModelIn = ModelIn()
    grid: GridIn
    numerics: NumericsIn = NumericsIn()
    initial_state: Literal["static"] | list[float] = "static"
    segment_points: int = Field(10, ge=1)
    output: str | None = None
    execution: ExecutionIn = ExecutionIn()
    classify: dict[str, Any] = Field(default_factory=dict)
    report: ReportIn = ReportIn()
    figures: FiguresIn = FiguresIn()


@dataclass(frozen=True)
class Numerics:
    """Integration settings shared by every point of a study.

    steps_per_rev : RK4 steps per revolution (step h = 2 pi / steps_per_rev).
    transient_revs : revolutions discarded at each s before recording.
    record_revs : revolutions recorded on the stroboscopic section at each s.
    lyapunov : estimate the largest Lyapunov exponent over the record.
    """

    steps_per_rev: int = 600
    transient_revs: int = 1000
    record_revs: int = 100
    lyapunov: bool = True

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
class Figures:
    """Which cells and points the figures show (numbering follows the published study).

    bifurcation : (zeta0, p) of the four-panel bifurcation figure (Fig. 3).
    detail : (zeta0, p, s-points) of the six-panel detail figures (Figs. 4-8).
    forces : (zeta0, s) of the force figures, one per p (Figs. 14-17).
    detail_revs : revolutions integrated for each detail trajectory.
    """

    bifurcation: tuple[float, float] = (0.05, 3.0)
    detail: tuple[float, float, tuple[float, ...]] = (0.05, 3.0, (0.5, 0.55, 1.2, 2.35, 4.6))
    forces: tuple[float, float] = (0.05, 4.4)
    detail_revs: int = 100


@dataclass(frozen=True)
class Study:
    """A validated study: the model, the (zeta0, p, s) grid, numerics and report settings.

    ``s`` is the speed-ratio grid, swept upward with continuation in every cell.
    ``initial_state`` is the state at the first s of every cell (10 values).
    ``segment_points`` s-points per task; never changes a computed number.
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
        }

    def identity_hash(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`identity`."""
        return hashlib.sha256(canonical_json(self.identity()).encode()).hexdigest()

    def canonical(self) -> dict[str, Any]:
        """The whole study as plain JSON data (recorded in the store and the manifest)."""
        return {
            "name": self.name,
            **self.identity(),
            "classify": asdict(self.classify),
            "report": {"s_window": list(self.s_window)},
            "figures": {
                "bifurcation": list(self.figures.bifurcation),
                "detail": [self.figures.detail[0], self.figures.detail[1], list(self.figures.detail[2])],
                "forces": list(self.figures.forces),
                "detail_revs": self.figures.detail_revs,
            },
        }

    def with_numerics(self, **changes: int) -> Study:
        """A copy with some numerics replaced (for experiments)."""
        return Study(**{**{f.name: getattr(self, f.name) for f in fields(self)},
                        "numerics": Numerics(**{**asdict(self.numerics), **changes})})


def canonical_json(data: Any) -> str:
    """Deterministic JSON: sorted keys, no whitespace, floats as repr."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses duplicate keys instead of keeping the last one."""


def _construct_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":  # '<<: *anchor', merged by SafeLoader below
            continue
        key = loader.construct_object(key_node, deep=True)  # keys are small; deep shows a bad one whole
        mark = key_node.start_mark
        try:
            hash(key)
        except TypeError:
            raise StudyError(
                f"key {key!r} at line {mark.line + 1}: keys must be plain names, not lists or mappings"
            ) from None
        if key in seen:
            raise StudyError(f"duplicate key {key!r} at line {mark.line + 1}: each key may appear once")
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _is_branch(part: Any) -> bool:
    """Whether a pydantic location part names a union branch (``SRangeIn``, ``list[float]``, ...)."""
    return isinstance(part, str) and (part.endswith("In") and part[:1].isupper() or "[" in part or part == "str")


def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _is_branch(part):
            continue
        else:
            out += f".{part}" if out else str(part)
    return out or "(top level)"


def _short_repr(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


#: What a value of each union field may be, for a value that fits none of its branches.
_UNION_ALLOWED = {
    "grid.s": "must be {start, stop, step} or a list of numbers",
    "initial_state": f"must be 'static' or a list of {N_STATE} numbers (x0, vx0, y0, vy0, x2, vx2, y2, vy2, eps, phi)",
}


def _pick_error(errors: list[dict]) -> dict:
    """The error to report: the first one, unless it only says a union branch did not fit.

    A value of a union field (``grid.s``, ``initial_state``) that is the right
    kind for one branch should be judged by that branch (e.g. ``grid.s: [0.5, x]``
    by the list branch, not by "not a mapping").
    """
    first = errors[0]
    loc = first["loc"]
    if not (loc and _is_branch(loc[-1])):
        return first
    base = tuple(p for p in loc if not _is_branch(p))
    for e in errors:
        eloc = e["loc"]
        if tuple(p for p in eloc[: len(loc)] if not _is_branch(p)) != base:
            continue
        if not _is_branch(eloc[-1]):  # an error inside the branch that fits the value's kind
            return e
    return {**first, "type": "union_mismatch"}


def _number_hint(text: str) -> str:
    """A hint for a number that YAML read as text (quoted, or 1e-3, which YAML 1.1 takes for a string)."""
    t = text.strip().lower()
    try:
        float(t)
    except ValueError:
        return ""
    if "nan" in t or "inf" in t:
        return ""
    try:
        plain = yaml.safe_load(text)
    except yaml.YAMLError:
        plain = None
    if "e" in t and not isinstance(plain, (int, float)):
        m, _, e = t.partition("e")
        fixed = f"{m if '.' in m else m + '.0'}e{e if e[:1] in '+-' else '+' + e}"
        return f" (YAML reads {text} as text; write {fixed})"
    return " (it is text in the file: remove the quotes)"


def _allowed_phrase(kind: str, ctx: dict, where: str, value: Any, allowed_keys: dict[str, list[str]]) -> str:
    bound = next((ctx[k] for k in ("gt", "ge", "lt", "le") if k in ctx), None)
    if isinstance(bound, float) and bound.is_integer():
        bound = int(bound)
    if kind == "union_mismatch":
        return _UNION_ALLOWED.get(where, "has the wrong type")
    if kind in ("int_type", "int_from_float", "int_parsing"):
        return "must be an integer" + (_number_hint(value) if isinstance(value, str) else "")
    if kind in ("float_type", "float_parsing"):
        return "must be a number" + (_number_hint(value) if isinstance(value, str) else "")
    if kind == "finite_number":
        return "must be a finite number (not .nan or .inf)"
    if kind == "bool_type":
        return "must be true or false"
    if kind == "string_type":
        return "must be a string"
    if kind == "list_type":
        return "must be a list of numbers, e.g. [0.05, 0.1]"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        keys = allowed_keys.get(where)
        return "must be a mapping of keys" + (f"; allowed keys: {', '.join(keys)}" if keys else "")
    if kind == "greater_than":
        return f"must be > {bound}"
    if kind == "greater_than_equal":
        return f"must be >= {bound}"
    if kind == "less_than":
        return f"must be < {bound}"
    if kind == "less_than_equal":
        return f"must be <= {bound}"
    if kind in ("too_short", "too_long"):
        lo, hi = ctx.get("min_length"), ctx.get("max_length")
        if where == "report.s_window":
            return "must be a list of two numbers, low then high"
        if kind == "too_short":
            return f"must have at least {lo} value{'s' if lo != 1 else ''}"
        return f"must have at most {hi} value{'s' if hi != 1 else ''}"
    if kind == "literal_error":
        return f"must be {ctx.get('expected', 'one of the allowed values')}"
    return "invalid: " + (ctx.get("error") and str(ctx["error"]) or kind.replace("_", " "))


def _pydantic_message(err: ValidationError, allowed_keys: dict[str, list[str]]) -> str:
    e = _pick_error(err.errors())
    loc = e["loc"]
    where = _loc(loc)
    kind = e["type"]
    if kind == "extra_forbidden":
        parent = _loc(loc[:-1]) if len(loc) > 1 else ""
        key = loc[-1]
        keys = allowed_keys.get(parent, [])
        name = f"{parent}.{key}" if parent else (key if isinstance(key, str) else repr(key))
        return f"{name}: unknown key; allowed here: {', '.join(keys)}"
    if kind == "missing":
        return f"{where}: required key is missing"
    value = e.get("input")
    allowed = _allowed_phrase(kind, e.get("ctx") or {}, where, value, allowed_keys)
    if where == "initial_state" and kind != "finite_number":
        allowed = _UNION_ALLOWED["initial_state"]
    return f"{where} = {_short_repr(value)}: {allowed}"


def _allowed_keys() -> dict[str, list[str]]:
    sections = {"": StudyIn, "model": ModelIn, "grid": GridIn, "grid.s": SRangeIn,
                "numerics": NumericsIn, "execution": ExecutionIn, "execution.cluster": ClusterIn,
                "report": ReportIn, "figures": FiguresIn, "figures.bifurcation": CellRefIn,
                "figures.detail": DetailIn, "figures.forces": ForcesIn}
    return {k: list(m.model_fields) for k, m in sections.items()}


def s_grid(start: float, stop: float, step: float) -> tuple[float, ...]:
    """start, start + step, ... <= stop, computed in decimal so 0.05 * k is exactly as written."""
    if stop < start:
        raise StudyError(f"grid.s.stop = {stop!r}: must be >= grid.s.start = {start!r}")
    d_start, d_stop, d_step = (Decimal(repr(float(x))) for x in (start, stop, step))
    n = int((d_stop - d_start) / d_step + Decimal("1e-9"))
    if n + 1 > MAX_GRID_POINTS:
        raise StudyError(f"grid.s has {n + 1} points: at most {MAX_GRID_POINTS} are allowed; use a larger step")
    return tuple(float(d_start + k * d_step) for k in range(n + 1))


def _unique(name: str, values: list[float]) -> tuple[float, ...]:
    seen = set()
    for i, v in enumerate(values):
        if v in seen:
            raise StudyError(f"{name}[{i}] = {v!r}: duplicate value; each value may appear once")
        seen.add(v)
    return tuple(float(v) for v in values)


def _check_range(name: str, values: tuple[float, ...], *, low: float, strict: bool, why: str) -> None:
    for i, v in enumerate(values):
        if (v <= low) if strict else (v < low):
            op = ">" if strict else ">="
            raise StudyError(f"{name}[{i}] = {v!r}: must be {op} {low:g} ({why})")


def max_frequency(model: ModelParams, s: float) -> float:
    """Upper bound of the undamped natural frequencies (rad per unit tau) at speed ratio s.

    Housing and disk coupled through a rigid journal (the oil film only adds
    compliance in series, which lowers the frequencies): eigenvalues of
    [[1, -1], [-1/(2 Pm), (Pk + 1/2)/Pm]] / s^2.
    """
    a = np.array([[1.0, -1.0], [-0.5 / model.Pm, (model.Pk + 0.5) / model.Pm]])
    return math.sqrt(max(np.linalg.eigvals(a).real)) / s


def min_steps_per_rev(model: ModelParams, s: float) -> int:
    """Fewest RK4 steps per revolution that keep h * w_max inside RK4's stability limit."""
    return math.ceil(2.0 * math.pi * max_frequency(model, s) / RK4_STABILITY_LIMIT)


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


def grid_index(grid: tuple[float, ...], value: float) -> int | None:
    """Index of ``value`` in ``grid`` (to round-off), or None when it is not a grid value."""
    for i, g in enumerate(grid):
        if math.isclose(g, value, rel_tol=1e-12, abs_tol=1e-12):
            return i
    return None


def nearest_text(grid: tuple[float, ...], value: float, n: int = 3) -> str:
    """The ``n`` grid values nearest to ``value``, ascending, for an error message."""
    return ", ".join(f"{g:g}" for g in sorted(sorted(grid, key=lambda g: abs(g - value))[:n]))


def _on_grid(name: str, value: float, grid: tuple[float, ...], axis: str) -> float:
    i = grid_index(grid, value)
    if i is None:
        raise StudyError(f"{name} = {value!r}: not on the grid's {axis} values; nearest: {nearest_text(grid, value)}")
    return grid[i]


def _figures(f: FiguresIn, zeta0, p, s) -> Figures:
    def on_grid(section: str, key: str, value: float, grid: tuple[float, ...], axis: str) -> float:
        try:
            return _on_grid(f"figures.{section}.{key}", value, grid, axis)
        except StudyError as exc:
            if section in f.model_fields_set:
                raise
            # the study did not write this section: say so, or the user hunts for a key they never wrote
            raise StudyError(f"{exc} (this is the default; set figures.{section} to points of your grid)") from None

    bz = on_grid("bifurcation", "zeta0", f.bifurcation.zeta0, zeta0, "zeta0")
    bp = on_grid("bifurcation", "p", f.bifurcation.p, p, "p")
    dz = on_grid("detail", "zeta0", f.detail.zeta0, zeta0, "zeta0")
    dp = on_grid("detail", "p", f.detail.p, p, "p")
    ds = tuple(on_grid("detail", f"s[{i}]", v, s, "s") for i, v in enumerate(f.detail.s))
    fz = on_grid("forces", "zeta0", f.forces.zeta0, zeta0, "zeta0")
    fs = on_grid("forces", "s", f.forces.s, s, "s")
    return Figures((bz, bp), (dz, dp, ds), (fz, fs), f.detail_revs)


def study_from_data(data: Any, *, force: bool = False) -> Study:
    """Validate parsed YAML data and build the frozen :class:`Study`."""
    if data is None:
        raise StudyError("the study is empty: it must be a YAML mapping of keys (name, grid, ...)")
    if not isinstance(data, dict):
        raise StudyError(f"the study must be a YAML mapping of keys (name, grid, ...), got {type(data).__name__}")
    try:
        raw = StudyIn.model_validate(data)
    except ValidationError as exc:
        raise StudyError(_pydantic_message(exc, _allowed_keys())) from None
    if not NAME_PATTERN.match(raw.name):
        raise StudyError(f"name = {raw.name!r}: must be letters, digits, '_', '-' or '.', starting with a letter or digit")
    model = ModelParams(**raw.model.model_dump())
    zeta0 = _unique("grid.zeta0", raw.grid.zeta0)
    _check_range("grid.zeta0", zeta0, low=0.0, strict=False, why="a damping coefficient cannot be negative")
    p = _unique("grid.p", raw.grid.p)
    _check_range("grid.p", p, low=0.0, strict=True, why="the exponent of F = c0 sgn(v)|v|^p")
    if isinstance(raw.grid.s, SRangeIn):
        s = s_grid(raw.grid.s.start, raw.grid.s.stop, raw.grid.s.step)
    else:
        if not raw.grid.s:
            raise StudyError("grid.s = []: give at least one s, or {start, stop, step}")
        s = _unique("grid.s", raw.grid.s)
        _check_range("grid.s", s, low=0.0, strict=True, why="the equations divide by s")
        for i in range(1, len(s)):
            if s[i] <= s[i - 1]:
                raise StudyError(f"grid.s[{i}] = {s[i]!r}: must be > grid.s[{i - 1}] = {s[i - 1]!r} (the sweep goes upward)")
    numerics = Numerics(**raw.numerics.model_dump())
    need = min_steps_per_rev(model, s[0])
    if numerics.steps_per_rev < need:
        raise StudyError(
            f"numerics.steps_per_rev = {numerics.steps_per_rev}: must be >= {need} for RK4 to be stable "
            f"at the lowest s = {s[0]:g}"
        )
    segment_points = min(raw.segment_points, len(s))
    lo, hi = raw.report.s_window
    if not lo <= hi:
        raise StudyError(f"report.s_window = {[lo, hi]}: the first value must be <= the second")
    kind = raw.execution.cluster.kind
    if kind not in CLUSTER_KINDS:
        raise StudyError(f"execution.cluster.kind = {kind!r}: must be one of {', '.join(CLUSTER_KINDS)}")
    rows = raw.figures.detail_revs * numerics.steps_per_rev
    if rows > MAX_DETAIL_ROWS:
        raise StudyError(
            f"figures.detail_revs = {raw.figures.detail_revs}: with {numerics.steps_per_rev} steps per revolution "
            f"that is {rows} stored states per trajectory; at most {MAX_DETAIL_ROWS} are allowed"
        )
    study = Study(
        name=raw.name,
        model=model,
        zeta0=zeta0,
        p=p,
        s=s,
        numerics=numerics,
        initial_state=_initial_state(raw.initial_state),
        segment_points=segment_points,
        output=Path(raw.output if raw.output is not None else os.path.join("results", raw.name)),
        execution=Execution(raw.execution.workers, Cluster(kind, raw.execution.cluster.jobs,
                                                          tuple(sorted(raw.execution.cluster.options.items())))),
        classify=_classify(raw.classify),
        s_window=(float(lo), float(hi)),
        figures=_figures(raw.figures, zeta0, p, s),
    )
    if study.total_steps > MAX_STEPS_WITHOUT_FORCE and not force:
        raise StudyError(
            f"grid: {study.n_points} points x {numerics.steps_per_point} steps = {study.total_steps:.3g} RK4 steps "
            f"exceeds {MAX_STEPS_WITHOUT_FORCE:.0e}; pass --force if you mean it"
        )
    return study


def load_study(path: str | Path, *, force: bool = False) -> Study:
    """Read and validate a study file. Raises :class:`StudyError` with a one-line message."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise StudyError(f"study file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise StudyError(f"study file {str(path)!r} cannot be read: {exc}") from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except StudyError as exc:
        raise StudyError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise StudyError(f"{path}: YAML syntax error{where}: {problem}") from None
    try:
        return study_from_data(data, force=force)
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
        "figures": {
            "bifurcation": {"zeta0": fig["bifurcation"][0], "p": fig["bifurcation"][1]},
            "detail": {"zeta0": fig["detail"][0], "p": fig["detail"][1], "s": fig["detail"][2]},
            "forces": {"zeta0": fig["forces"][0], "s": fig["forces"][1]},
            "detail_revs": fig["detail_revs"],
        },
    }
    return study_from_data(raw, force=True)
