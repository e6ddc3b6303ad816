"""What a run takes beside the sweep: cluster start-up, kernel compilation, detail and report stages.

The sweep's own time comes from the kernel speed measured in the calling process
(:func:`pipeline.commands.run.calibrate_ns_per_step`). The other parts are constants measured on the
project's 2-core machine with ``scripts/measure_overheads.py`` (medians of 3, the machine shared
with other work, load average 2 to 4); they scale with the machine, so treat them as the order of
magnitude they are. Whether the kernels compile or load depends on numba's cache, which
:func:`kernels_cached` looks up.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

#: Start-up of the ``rotorpipe`` command (Python, imports): a smoke run took 21.0 s of wall time
#: against the 18.0 s total it printed.
COMMAND_START_S = 3.0
#: Starting and closing the embedded local dask cluster (2 worker processes): 0.95 s measured.
CLUSTER_START_S = 1.0
#: A fresh worker's first task beyond its kernel time (importing the pipeline, loading the kernels
#: from the cache, the store's first chunks): the smoke run's sweep took 3.3 s where its kernel
#: estimate is 0.2 s. Workers start together, so this counts once.
WORKERS_READY_S = 3.1
#: First call of the sweep kernels in a fresh process, import included, for every damper exponent
#: of jobs/paper.yaml: 9.8 s with an empty numba cache (compilation), 0.71 s loading from it.
COMPILE_COLD_S = 9.8
COMPILE_WARM_S = 0.7
#: Report stage, measured on the paper study (2400 points, 15 figures; a whole report 25.7 s):
#: classification 0.52 ms per point, 1.49 s to draw and save one figure (PNG at 300 dpi and SVG),
#: and 2.1 s for the rest (reading the store, tables, labels.csv, layers, index.html, manifest).
CLASSIFY_S_PER_POINT = 0.52e-3
FIGURE_S = 1.5
REPORT_BASE_S = 2.1


@dataclass(frozen=True)
class RunEstimate:
    """Wall-time estimate of a run, in seconds, by part.

    startup : the command's start-up and the local cluster's (the command's only for a running
        scheduler or a batch system, whose queue time nobody can predict).
    compile : compiling (empty numba cache) or loading (filled cache) the kernels in the client;
        the workers load them from the cache the client filled, at the same time, once each.
    workers : the workers' first task beyond its kernel time (imports, kernels from the cache).
    sweep : the sweep's chains, list-scheduled on the workers (refined points not included).
    census : the census tasks (0 without a census).
    detail : the detail trajectories of the figures.
    report : classification, figures and the other artefacts.
    cached : whether the kernels were found in numba's cache.
    others : (name, seconds) of the stages other than the sweep and the census, after the census.
    """

    startup: float
    compile: float
    workers: float
    sweep: float
    census: float
    detail: float
    report: float
    cached: bool
    others: tuple[tuple[str, float], ...] = ()

    @property
    def total(self) -> float:
        return sum(v for _, v in self.parts())

    def parts(self) -> list[tuple[str, float]]:
        """(name, seconds) of every part, in the order a run goes through them."""
        kernels = "kernels (numba cache)" if self.cached else "kernels (compiled: numba cache empty)"
        return [("start-up", self.startup), (kernels, self.compile), ("workers ready", self.workers),
                ("sweep", self.sweep), ("census", self.census), *self.others, ("detail trajectories", self.detail),
                ("report", self.report)]

    def text(self, first: int = 0) -> str:
        """``"about 19 s: start-up 4.0 s, kernels (numba cache) 0.7 s, ..."``: the parts from number
        ``first`` on (2: what is left once the cluster answers and the client has its kernels);
        parts under 0.05 s are left out."""
        parts = self.parts()[first:]
        shown = ", ".join(f"{name} {_seconds(v)}" for name, v in parts if v >= 0.05)
        return f"about {_seconds(sum(v for _, v in parts))}: {shown}"


def _seconds(v: float) -> str:
    return f"{v:.0f} s" if v >= 10 else f"{v:.1f} s"


def kernels_cached() -> bool:
    """Whether numba's cache holds the sweep kernels compiled for this source (so a run loads them).

    Looks up the cache index of every ``cache=True`` kernel of ``rotorkernel.integrate`` (the
    sweep's) without compiling anything; an index written for another version of the source does
    not count.
    """
    from numba.core.caching import FunctionCache
    from numba.core.registry import CPUDispatcher

    from rotorkernel import integrate
    from rotorkernel.warmup import in_cache

    kernels = [f for f in vars(integrate).values()
               if isinstance(f, CPUDispatcher) and isinstance(f._cache, FunctionCache)
               and f.py_func.__module__ == integrate.__name__]
    return bool(kernels) and all(in_cache(k) for k in kernels)


def report_seconds(n_points: int, n_figures: int) -> float:
    """The report stage: classification of ``n_points``, ``n_figures`` figures, the rest."""
    return REPORT_BASE_S + CLASSIFY_S_PER_POINT * n_points + FIGURE_S * n_figures


def run_estimate(*, sweep: float, census: float, detail: float, n_points: int, n_figures: int,
                 local_cluster: bool, cached: bool) -> RunEstimate:
    """Put the parts together (all in seconds; ``sweep``/``census``/``detail`` from the kernel speed)."""
    startup = COMMAND_START_S + (CLUSTER_START_S if local_cluster else 0.0)
    return RunEstimate(startup, COMPILE_WARM_S if cached else COMPILE_COLD_S, WORKERS_READY_S,
                       sweep, census, detail, report_seconds(n_points, n_figures), cached)


def detail_steps(study) -> int:
    """RK4 steps of the detail trajectories at the study's step (a refined point takes more)."""
    from ..stages.detail import detail_points

    return len(detail_points(study)) * study.figures.detail_revs * study.numerics.steps_per_rev


def study_estimate(study, *, sweep: float, census: float, ns_per_step: float, cached: bool) -> RunEstimate:
    """The estimate of a whole run of ``study`` whose sweep and census take the given seconds."""
    from ..report.workers import figure_count

    local = study.execution.cluster.kind == "local"
    return run_estimate(sweep=sweep, census=census, detail=detail_steps(study) * ns_per_step * 1e-9,
                        n_points=len(study.zeta0) * len(study.p) * len(study.s), n_figures=figure_count(study),
                        local_cluster=local, cached=cached)


def stages_estimate(study, seconds: dict[str, float], *, ns_per_step: float, cached: bool) -> RunEstimate:
    """The estimate of a whole run whose stages take ``seconds`` (by stage name)."""
    whole = study_estimate(study, sweep=seconds.get("sweep", 0.0), census=seconds.get("census", 0.0),
                           ns_per_step=ns_per_step, cached=cached)
    return replace(whole, detail=seconds.get("detail", whole.detail),
                   others=tuple((k, v) for k, v in seconds.items() if k not in ("sweep", "census", "detail")))
