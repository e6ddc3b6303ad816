"""The study's sections as frozen pydantic models: the schema of the study file and the domain objects.

Each section is validated once, where it is read (a study file, or a store's
recorded study), and is then the object the rest of rotorpipe uses. Strict
types: a quoted number is text, a float is not an integer. Defaults are written
once: the model, classify and start-box defaults are rotorkernel's own.

The numerics kernels take rotorkernel's frozen dataclasses, not these models
(rotorkernel does not depend on pydantic). A :class:`KernelSection` is generated
from such a dataclass (same keys, types and defaults) and builds the dataclass
exactly once, in its validator, whose own checks are then the only value checks
(``Model.params``, ``Classify.settings``). A validator's ``ValueError`` text is
written relative to the field's path (``"[1] = 0.0: must be > 0"``, ``".Pm = ..."``):
:mod:`pipeline.study.messages` puts the path from pydantic's error location in front.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, PlainSerializer, PlainValidator, PrivateAttr, \
    ValidationInfo, create_model, field_validator, model_validator

from rotorkernel import ModelParams
from rotorkernel import defaults
from rotorkernel.bands import DEFAULT_FRACTION, BandSettings
from rotorkernel.classify import ClassifySettings

from .published import PublishedTable, load_published, published_data, published_from_data
from .grid import ascending, check_range, s_grid, unique_values

#: Upper bound of steps_per_rev: 100x the published 600 is far past any accuracy need.
MAX_STEPS_PER_REV = 100_000
#: Upper bound of numerics.max_steps_per_rev: 16x the default refinement cap
#: (rotorkernel.defaults.MAX_STEPS_PER_REV); a point that needs more is a real divergence.
MAX_REFINED_STEPS_PER_REV = 16 * defaults.MAX_STEPS_PER_REV
#: Cluster kinds: the embedded local cluster, and the dask-jobqueue batch systems.
CLUSTER_KINDS = ("local", "slurm", "pbs", "sge", "lsf", "htcondor", "moab", "oar")
#: Key of the k-band fraction inside the study's ``classify`` section.
BAND_KEY = "band_fraction"


def _as_tuple(value: Any) -> Any:
    """Lists (YAML, JSON) become tuples, so every section stays immutable and hashable."""
    return tuple(value) if isinstance(value, list) else value


#: A list of numbers, held as a tuple.
Floats = Annotated[tuple[float, ...], BeforeValidator(_as_tuple)]


class Frozen(BaseModel):
    """Base of every section: strict types, unknown keys refused, immutable, no NaN or infinity."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


def kernel_error(exc: ValueError, name: str, key: str | None = None) -> ValueError:
    """A rotorkernel refusal (``"ModelParams.Pm = -1: must be > 0"``) relative to the section
    (``".Pm = -1: must be > 0"``); ``key`` renames the field where the section calls it otherwise."""
    text = str(exc)
    if not text.startswith(name + "."):
        return ValueError(f": {text}")
    field, _, rest = text[len(name) + 1:].partition(" ")
    return ValueError(f".{key or field} {rest}")


class KernelSection(Frozen):
    """A section with the keys of one rotorkernel dataclass, which it builds once (``_kernel``)."""

    kernel_type: ClassVar[type]
    _kernel: Any = PrivateAttr()

    def kernel_values(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self.kernel_type)}

    @model_validator(mode="after")
    def _build_kernel(self):
        try:
            self._kernel = self.kernel_type(**self.kernel_values())
        except ValueError as exc:
            raise kernel_error(exc, self.kernel_type.__name__) from None
        return self


def kernel_fields(kernel_type: type) -> dict[str, Any]:
    """The fields of a rotorkernel dataclass as pydantic field definitions (type, default)."""
    hints = typing.get_type_hints(kernel_type)
    out = {}
    for f in dataclasses.fields(kernel_type):
        hint = hints[f.name]
        if typing.get_origin(hint) is tuple:
            hint = Annotated[hint, BeforeValidator(_as_tuple)]
        out[f.name] = (hint, f.default)
    return out


class _ModelBase(KernelSection):
    kernel_type = ModelParams

    @property
    def params(self) -> ModelParams:
        """The kernels' parameter object."""
        return self._kernel


#: ``model``: the dimensionless groups (:class:`rotorkernel.ModelParams`, defaults the published study's).
Model = create_model("Model", __base__=_ModelBase, __module__=__name__, **kernel_fields(ModelParams))


class _ClassifyBase(KernelSection):
    kernel_type = ClassifySettings
    _bands: BandSettings = PrivateAttr()

    @model_validator(mode="after")
    def _build_bands(self):
        try:
            self._bands = BandSettings(fraction=getattr(self, BAND_KEY))
        except ValueError as exc:
            raise kernel_error(exc, "BandSettings", BAND_KEY) from None
        return self

    @property
    def settings(self) -> ClassifySettings:
        """The classifier's thresholds."""
        return self._kernel

    @property
    def bands(self) -> BandSettings:
        """The k-band rule's settings (``band_fraction``)."""
        return self._bands


#: ``classify``: the classifier's thresholds (:class:`rotorkernel.classify.ClassifySettings`) and
#: ``band_fraction`` of the k-band rule (:mod:`rotorkernel.bands`).
Classify = create_model("Classify", __base__=_ClassifyBase, __module__=__name__,
                        **kernel_fields(ClassifySettings), **{BAND_KEY: (float, DEFAULT_FRACTION)})


class Numerics(Frozen):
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

    steps_per_rev: int = Field(600, ge=4, le=MAX_STEPS_PER_REV)
    transient_revs: int = Field(1000, ge=0)
    record_revs: int = Field(100, ge=1)
    lyapunov: bool = True
    max_steps_per_rev: int = Field(defaults.MAX_STEPS_PER_REV, ge=4, le=MAX_REFINED_STEPS_PER_REV)
    tolerance: float = Field(defaults.TOLERANCE, gt=0)
    after_divergence: Literal["continue", "initial"] = defaults.AFTER_DIVERGENCE

    @property
    def steps_per_point(self) -> int:
        """RK4 steps spent on one s-point (transient + record)."""
        return (self.transient_revs + self.record_revs) * self.steps_per_rev


class SRange(Frozen):
    """``grid.s`` as a decimal range: start, start + step, ... <= stop (upward only)."""

    start: float = Field(gt=0)
    stop: float = Field(gt=0)
    step: float


class Grid(Frozen):
    """The (zeta0, p, s) grid. ``s`` is written as a list or an :class:`SRange` and held as its values,
    swept upward with continuation in every (zeta0, p) cell."""

    zeta0: Floats = Field(min_length=1)
    p: Floats = Field(min_length=1)
    s: SRange | Floats

    @field_validator("zeta0")
    @classmethod
    def _zeta0(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        check_range(unique_values(v), low=0.0, strict=False, why="a damping coefficient cannot be negative")
        return v

    @field_validator("p")
    @classmethod
    def _p(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        check_range(unique_values(v), low=0.0, strict=True, why="the exponent of F = c0 sgn(v)|v|^p")
        return v

    @field_validator("s")
    @classmethod
    def _s(cls, v: SRange | tuple[float, ...]) -> tuple[float, ...]:
        if isinstance(v, SRange):
            return s_grid(v.start, v.stop, v.step)
        if not v:
            raise ValueError(" = []: give at least one s, or {start, stop, step}")
        check_range(unique_values(v), low=0.0, strict=True, why="the equations divide by s")
        return ascending(v)


class Cluster(Frozen):
    """Where the tasks run: ``kind`` local or a dask-jobqueue batch system.

    jobs : batch jobs to start (one dask worker group each); ignored for local.
    options : keyword arguments for the dask-jobqueue cluster class (cores,
        memory, queue, account, walltime, ...).
    """

    kind: str = "local"
    jobs: int = Field(1, ge=1)
    options: dict[str, Any] = Field(default_factory=dict)

    @field_validator("kind")
    @classmethod
    def _kind(cls, v: str) -> str:
        if v not in CLUSTER_KINDS:
            raise ValueError(f" = {v!r}: must be one of {', '.join(CLUSTER_KINDS)}")
        return v


class Execution(Frozen):
    """How to execute; does not change any computed number."""

    workers: int | None = Field(None, ge=1)
    cluster: Cluster = Cluster()


def _from_stored(keys: tuple[str, ...]):
    """Accept a figure setting also in the positional form stores record (``[zeta0, p]``, see
    :func:`pipeline.study.study.canonical_figures`)."""
    def convert(value: Any) -> Any:
        return dict(zip(keys, value)) if isinstance(value, list) and len(value) == len(keys) else value
    return BeforeValidator(convert)


class CellRef(Frozen):
    """One cell of the grid: (zeta0, p)."""

    zeta0: float
    p: float


class DetailSpec(Frozen):
    """The cell (zeta0, p) and its s-points of the six-panel detail figures."""

    zeta0: float
    p: float
    s: Floats = Field(min_length=1)


class ForcesSpec(Frozen):
    """zeta0 and s of the force figures (one per p)."""

    zeta0: float
    s: float


#: Which figure settings a study may leave out (then picked from its grid: :mod:`pipeline.study.figures`).
FIGURE_POINTS = ("bifurcation", "detail", "forces")


class Figures(Frozen):
    """Which cells and points the figures show (numbering follows the published study).

    bifurcation : the cell of the four-panel bifurcation figure (Fig. 3).
    detail : the cell and s-points of the six-panel detail figures (Figs. 4-8).
    forces : zeta0 and s of the force figures, one per p (Figs. 14-17).
    detail_revs : revolutions integrated for each detail trajectory.
    picked : the settings of :data:`FIGURE_POINTS` the study left out, which were picked from
        its grid (recorded, so a report from the store says so too).

    A validated :class:`~pipeline.study.study.Study` has all three settings, on its grid.
    """

    bifurcation: Annotated[CellRef, _from_stored(("zeta0", "p"))] | None = None
    detail: Annotated[DetailSpec, _from_stored(("zeta0", "p", "s"))] | None = None
    forces: Annotated[ForcesSpec, _from_stored(("zeta0", "s"))] | None = None
    detail_revs: int = Field(100, ge=1)
    picked: tuple[Literal["bifurcation", "detail", "forces"], ...] = Field((), exclude_if=lambda v: not v)

    @field_validator("picked", mode="before")
    @classmethod
    def _picked(cls, v: Any) -> Any:
        return _as_tuple(v)


def _published(value: Any, info: ValidationInfo) -> PublishedTable:
    """The table ``report.published`` names: a JSON file, relative to the study file's folder
    (validation context ``base``; the working directory without one), or the table's data itself
    (a stored study)."""
    if isinstance(value, PublishedTable):
        return value
    if isinstance(value, dict):
        try:
            return published_from_data(value)
        except ValueError as exc:
            raise ValueError(f": not a published table ({exc})") from None
    if not isinstance(value, str):
        raise ValueError(f" = {value!r}: must be the name of a JSON file")
    base = (info.context or {}).get("base")
    path = Path(value) if base is None else Path(base) / value
    if not path.is_file():
        where = "the study file's folder" if base is not None else "the working directory"
        raise ValueError(f" = {value!r}: no such file (relative to {where})")
    try:
        return load_published(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f" = {value!r}: not a published table ({exc})") from None


#: ``report.published``: the published Table 1 to compare with, recorded as its data.
Published = Annotated[PublishedTable, PlainValidator(_published), PlainSerializer(published_data)]


class Report(Frozen):
    """Report settings (no computed number depends on them).

    s_window : the s range of Table 1 (low, high); default: the grid's s range.
    audit : the report stage also runs the convergence audit (:mod:`pipeline.stages.audit`).
    published : the published Table 1, for compare.md (:mod:`pipeline.report.compare`).
    """

    s_window: Annotated[Floats, Field(min_length=2, max_length=2)] | None = None
    audit: bool = False
    published: Published | None = None
