"""The study file's schema: strict, frozen pydantic models of every section and key, with defaults.

This is the YAML edge: :func:`pipeline.study.study_from_data` validates parsed
YAML against :class:`StudyIn`, and :mod:`pipeline.messages` turns a refusal into
one line using the same models (key names, bounds, union branches).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from rotorkernel import ModelParams
from rotorkernel import refine
from rotorkernel.attractors import DEFAULT_EXTEND_REVS
from rotorkernel.starts import StartBox

#: Upper bound of steps_per_rev: 100x the published 600 is far past any accuracy need.
MAX_STEPS_PER_REV = 100_000
#: Upper bound of numerics.max_steps_per_rev: 16x the default refinement cap
#: (rotorkernel.refine.MAX_STEPS_PER_REV); a point that needs more is a real divergence.
MAX_REFINED_STEPS_PER_REV = 16 * refine.MAX_STEPS_PER_REV
#: Cluster kinds: the embedded local cluster, and the dask-jobqueue batch systems.
CLUSTER_KINDS = ("local", "slurm", "pbs", "sge", "lsf", "htcondor", "moab", "oar")


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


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
    max_steps_per_rev: int = Field(refine.MAX_STEPS_PER_REV, ge=4, le=MAX_REFINED_STEPS_PER_REV)
    tolerance: float = Field(refine.TOLERANCE, gt=0)
    after_divergence: Literal["continue", "initial"] = refine.AFTER_DIVERGENCE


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
    audit: bool = False
    published: str | dict[str, Any] | None = None


class EnsembleIn(_In):
    size: int = Field(16, ge=0)
    seed: int = Field(1, ge=0)


class BoxIn(_In):
    housing_position: float = Field(StartBox.housing_position, ge=0)
    housing_velocity: float = Field(StartBox.housing_velocity, ge=0)
    disk_position: float = Field(StartBox.disk_position, ge=0)
    disk_velocity: float = Field(StartBox.disk_velocity, ge=0)
    eps_range: list[float] = Field(list(StartBox.eps_range), min_length=2, max_length=2)
    perturbed: int = Field(StartBox.perturbed, ge=0)
    perturbation: float = Field(StartBox.perturbation, ge=0)


class CensusIn(_In):
    directions: list[Literal["up", "down"]] = Field(["up", "down"], min_length=1)
    ensemble: EnsembleIn = EnsembleIn()
    box: BoxIn = BoxIn()
    extend_revs: int = Field(DEFAULT_EXTEND_REVS, ge=1)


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
    census: CensusIn | None = None
