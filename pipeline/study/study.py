"""The validated, frozen :class:`Study` (a pydantic model over the sections of :mod:`pipeline.study.schema`),
its identity and canonical form, and how it is built from YAML data or a store's record.

Validation happens before anything runs. A study that fails it is refused with
one :class:`StudyError` that lists every problem, one line each: every schema
error (:mod:`pipeline.study.messages`) and every check across sections
(:mod:`pipeline.study.checks`). Where each job lives: the sections
(:mod:`pipeline.study.schema`), the figure defaults (:mod:`pipeline.study.figures`),
reading the file (:mod:`pipeline.study.file`) and grid helpers (:mod:`pipeline.study.grid`).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, ValidationError, field_validator, model_validator

from rotorkernel import N_STATE, static_state

from .census import Census
from .orbits import Orbits
from ..errors import StudyError
from .messages import pydantic_messages
from .schema import Classify, Execution, Figures, Floats, Frozen, Grid, Model, Numerics, Report
from .checks import cross_problems, section_problems
from .figures import default_figures, snapped
from .file import read_study_file

#: Names become directory names: keep them portable.
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
#: The top-level keys that determine the numbers in the store (the identity), census and orbits only if present.
IDENTITY_KEYS = ("model", "grid", "numerics", "initial_state", "segment_points", "census", "orbits")


def _path(value: Any) -> Any:
    return Path(value) if isinstance(value, str) else value


class Study(Frozen):
    """A validated study: the model, the (zeta0, p, s) grid, numerics, report and figure settings.

    ``grid.s`` is the speed-ratio grid, swept upward with continuation in every cell.
    ``initial_state`` is the state at the first s of every cell (10 values; ``static``:
    :func:`rotorkernel.static_state`). ``segment_points`` s-points per task (at most the
    grid's); never changes a computed number. ``output`` defaults to ``results/<name>``,
    ``report.s_window`` to the grid's s range, and the figure settings a study leaves out
    are picked from its grid (:mod:`pipeline.study.figures`).
    """

    name: str
    model: Model = Model()
    grid: Grid
    numerics: Numerics = Numerics()
    initial_state: Literal["static"] | Floats = Field("static", validate_default=True)
    segment_points: int = Field(10, ge=1)
    output: Annotated[Path, BeforeValidator(_path)] | None = None
    execution: Execution = Execution()
    classify: Classify = Classify()
    report: Report = Report()
    figures: Figures = Figures()
    census: Census | None = None
    orbits: Orbits | None = None

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not NAME_PATTERN.match(v):
            raise ValueError(f" = {v!r}: must be letters, digits, '_', '-' or '.', starting with a letter or digit")
        return v

    @field_validator("initial_state")
    @classmethod
    def _initial_state(cls, v: str | tuple[float, ...]) -> tuple[float, ...]:
        if v == "static":
            return tuple(float(x) for x in static_state())
        if len(v) != N_STATE:
            raise ValueError(f" has {len(v)} values: must be 'static' or {N_STATE} numbers "
                             "(x0, vx0, y0, vy0, x2, vx2, y2, vy2, eps, phi)")
        if not 0.0 < v[8] < 1.0:
            raise ValueError(f"[8] (eps) = {v[8]!r}: must lie in (0, 1), the oil-film model's domain")
        return v

    @model_validator(mode="wrap")
    @classmethod
    def _completed(cls, data: Any, handler) -> Study:
        """Fill what depends on other sections: segment_points, output, s_window, figure defaults."""
        study = handler(data)
        s = study.grid.s
        figures = snapped(default_figures(study.figures, study.grid), study.grid)
        return study.model_copy(update={
            "segment_points": min(study.segment_points, len(s)),
            "output": study.output if study.output is not None else Path(os.path.join("results", study.name)),
            "report": study.report if study.report.s_window is not None
            else study.report.model_copy(update={"s_window": (s[0], s[-1])}),
            "figures": figures,
        })

    @property
    def zeta0(self) -> tuple[float, ...]:
        return self.grid.zeta0

    @property
    def p(self) -> tuple[float, ...]:
        return self.grid.p

    @property
    def s(self) -> tuple[float, ...]:
        return self.grid.s

    @property
    def s_window(self) -> tuple[float, float]:
        """The s range of Table 1 (``report.s_window``)."""
        return self.report.s_window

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
        return self.model_dump(mode="json", include=set(IDENTITY_KEYS), exclude_none=True)

    def identity_hash(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`identity`."""
        return hashlib.sha256(canonical_json(self.identity()).encode()).hexdigest()

    def canonical(self) -> dict[str, Any]:
        """The whole study as plain JSON data (recorded in the store and the manifest): the JSON dump
        without ``output`` and ``execution``, the figure settings in their recorded form
        (:func:`canonical_figures`)."""
        data = self.model_dump(mode="json", exclude={"output", "execution"}, exclude_none=True)
        return {**data, "figures": canonical_figures(data["figures"])}

    def with_numerics(self, **changes: Any) -> Study:
        """A copy with some numerics replaced (for experiments; the values are not validated again)."""
        return self.model_copy(update={"numerics": self.numerics.model_copy(update=changes)})


def canonical_figures(figures: dict[str, Any]) -> dict[str, Any]:
    """The figure settings as stores record them: each point as a list (``bifurcation: [zeta0, p]``,
    ``detail: [zeta0, p, [s, ...]]``, ``forces: [zeta0, s]``), the form of every store so far;
    :class:`~pipeline.study.schema.Figures` reads both forms."""
    return {**figures, **{key: list(figures[key].values()) for key in ("bifurcation", "detail", "forces")}}


def canonical_json(data: Any) -> str:
    """Deterministic JSON: sorted keys, no whitespace, floats as repr."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _mapping(data: Any) -> dict:
    if data is None:
        raise StudyError("the study is empty: it must be a YAML mapping of keys (name, grid, ...)")
    if not isinstance(data, dict):
        raise StudyError(f"the study must be a YAML mapping of keys (name, grid, ...), got {type(data).__name__}")
    return data


def study_from_data(data: Any, *, force: bool = False, base: Path | None = None) -> Study:
    """Validate parsed YAML data and build the frozen :class:`Study`; :class:`StudyError` listing
    every problem, one line each, otherwise.

    ``base`` is the study file's folder, which ``report.published`` is relative to.
    """
    context = {"base": base}
    try:
        study = Study.model_validate(_mapping(data), context=context)
    except ValidationError as exc:
        problems = pydantic_messages(exc, Study) + section_problems(data, Study.model_fields, context, force=force)
    else:
        problems = cross_problems(study, force=force)
    if problems:
        raise StudyError("\n".join(problems))
    return study


def load_study(path: str | Path, *, force: bool = False) -> Study:
    """Read and validate a study file. Raises :class:`StudyError`, each line naming the file."""
    path = Path(path)
    data = read_study_file(path)
    try:
        return study_from_data(data, force=force, base=path.parent)
    except StudyError as exc:
        raise StudyError("\n".join(f"{path}: {line}" for line in str(exc).splitlines())) from None


def study_from_canonical(data: dict[str, Any], output: str | Path) -> Study:
    """The :class:`Study` a store records (its :meth:`Study.canonical` form), written to ``output``."""
    return Study.model_validate({**data, "output": str(output)})
