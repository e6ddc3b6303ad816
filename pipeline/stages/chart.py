"""The chart stage of ``rotorpipe run``: per p the curves of the bifurcations that bound stable orbits, in (zeta0, s).

It needs the orbits stage. Its start points are the orbits stage's located bifurcations that
bound a stable stretch of a period-1 or period-2 branch (an end of ``stable_from`` /
``stable_to``) and are period doublings or Neimark-Sacker points; folds (which bound the
period-2 stretches of the paper's cells) are not continued, nor are crossings inside unstable
stretches. Each start is continued in zeta0 over the chart's range
(:func:`rotorkernel.bifurcation_curves.rotor_curve`, from the orbit state of the branch point
nearest it, at that branch's step count).

One task per p, not per curve: the starts of one p in different cells usually lie on one
curve (the doubling near s = 0.51 exists at every zeta0), and a start that a curve computed
before it already passes through (:data:`COVERED_S`) is skipped, so the curves of a p depend on
one another in order. A task's result depends only on its p's stored orbits and the study,
never on the worker count.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rotorkernel import ModelParams
from rotorkernel.bifurcation_curves import CURVE_TYPES, BifurcationCurve, CurveSettings, rotor_curve, rotor_step_error

from ..store.chart import CHART_SEGMENTS, chart_group, write_p
from ..store.orbits import BIFURCATION_TYPES, orbits_group
from ..study.chart import Chart
from .base import Pending, PlanRows, Task

#: A start lies on a curve computed before it when the curve's s at the start's zeta0 is this close
#: to the start's s: far below the 0.015 between the neighbouring doublings near s = 0.51, above
#: the 1e-3 both are located to plus their step-count differences (the branches' levels differ).
COVERED_S = 5e-3
#: Wall seconds per curve point and per 1000 RK4 steps per revolution, for the estimate: the paper's
#: 4 p (6 curves, 355 points, nearly all at 4800 steps, with their step checks) took 22.4 s of tasks
#: on a quiet 2-core AMD EPYC with AVX2, numba's cache empty (docs/orbits.md, the chart): 0.0087 s
#: per point per 1000 steps over the estimate's 536 points (2 curves of 67 per p), rounded up. A
#: curve runs at its branch's step count; the estimate assumes the orbits section's max_steps_per_rev.
SECONDS_PER_POINT_PER_KSTEP = 0.01
#: Curves per p the estimate assumes (the paper's p: a doubling everywhere, a Neimark-Sacker point at some).
CURVES_PER_P = 2
#: Points of a curve besides range / max_step: the first steps are max_step / 4 growing by 1.5 (about 4 each way).
RAMP_POINTS = 8


@dataclass(frozen=True)
class Start:
    """A located bifurcation of the orbits stage that a curve starts from."""

    type: str
    period: int
    zeta0: float
    s: float
    state: np.ndarray
    steps_per_rev: int


@dataclass(frozen=True)
class ChartContext:
    """What every chart task of a study needs besides its p and starts."""

    model: ModelParams
    chart: Chart
    s_range: tuple[float, float]


@dataclass(frozen=True)
class ChartResult:
    name: str
    kernel_seconds: float
    n_curves: int
    n_points: int


@dataclass(frozen=True)
class ChartStats:
    """What the chart stage did: p values computed, curves and their points, seconds."""

    p_values: int
    curves: int
    points: int
    wall_seconds: float
    kernel_seconds: float


def _bounds(a: dict, iz: int, ip: int, k: int, s: float) -> bool:
    """The bifurcation at s is an end of a stable stretch of branch k of cell (iz, ip)."""
    ends = np.concatenate([a["stable_from"][iz, ip, k], a["stable_to"][iz, ip, k]])
    return bool(np.any(ends == s))


def p_starts(store: Path | str, ip: int, zeta0: tuple[float, ...]) -> list[Start]:
    """The starts of p index ``ip`` (module docstring), by type, period, zeta0 and s."""
    g = orbits_group(store)
    a = {n: np.asarray(g[n][:, ip:ip + 1]) for n in ("done", "bif_s", "bif_type", "bif_period", "bif_branch",
                                                     "stable_from", "stable_to", "point_s", "point_state",
                                                     "point_steps_per_rev")}
    out = []
    for iz, z0 in enumerate(zeta0):
        if not a["done"][iz, 0]:
            continue
        for j in np.nonzero(a["bif_type"][iz, 0] >= 0)[0]:
            kind, k = BIFURCATION_TYPES[a["bif_type"][iz, 0, j]], int(a["bif_branch"][iz, 0, j])
            s = a["bif_s"][iz, 0, j]
            if kind not in CURVE_TYPES or not _bounds(a, iz, 0, k, s):
                continue
            near = int(np.nanargmin(np.abs(a["point_s"][iz, 0, k] - s)))
            out.append(Start(kind, int(a["bif_period"][iz, 0, j]), float(z0), float(s),
                             a["point_state"][iz, 0, k, near].copy(), int(a["point_steps_per_rev"][iz, 0, k, near])))
    return sorted(out, key=lambda q: (CURVE_TYPES.index(q.type), q.period, q.zeta0, q.s))


def covered(curve: BifurcationCurve, start: Start) -> bool:
    """``curve`` (of the start's type and period) passes within COVERED_S of the start."""
    if curve.type != start.type or curve.period != start.period or not curve.points:
        return False
    z, s = curve.zeta0, curve.s
    return bool(z[0] <= start.zeta0 <= z[-1] and abs(np.interp(start.zeta0, z, s) - start.s) <= COVERED_S)


def p_curves(ctx: ChartContext, p: float, starts: list[Start]):
    """The curves of one p from ``starts`` in order, each start skipped that a curve before it covers.

    Returns the curves, the starts they came from and each curve's step error
    (:func:`rotorkernel.bifurcation_curves.rotor_step_error`).
    """
    settings = CurveSettings(ctx.chart.zeta0_range[0], ctx.chart.zeta0_range[1], ctx.s_range[0], ctx.s_range[1],
                             max_step=ctx.chart.max_step)
    curves, used, errors = [], [], []
    for st in starts:
        if any(covered(c, st) for c in curves):
            continue
        curve = rotor_curve(st.type, st.zeta0, st.s, st.state, p, ctx.model, period=st.period,
                            steps_per_rev=st.steps_per_rev, settings=settings)
        curves.append(curve)
        used.append(st)
        errors.append(rotor_step_error(curve, p, ctx.model, steps_per_rev=st.steps_per_rev, settings=settings))
    return curves, used, errors


def run_chart_p(store: str, ctx: ChartContext, ip: int, p: float, starts: list[Start]) -> ChartResult:
    """Compute and store one p's curves (idempotent: the same chunks each time)."""
    t0 = time.perf_counter()
    curves, used, errors = p_curves(ctx, p, starts)
    seconds = time.perf_counter() - t0
    write_p(store, ip, curves, [(st.zeta0, st.s, st.steps_per_rev) for st in used], errors, seconds)
    return ChartResult(f"p{ip}", seconds, len(curves), sum(len(c.points) for c in curves))


class ChartStage:
    """Bifurcation curves in (zeta0, s) from the orbits stage's bounding bifurcations: one task per p."""

    name = "chart"
    needs: tuple[str, ...] = ("orbits",)
    uses: tuple[str, ...] = ()
    summary = "chart"
    display = "lines"
    segments = CHART_SEGMENTS

    def applies(self, study) -> bool:
        return study.orbits is not None and study.orbits.chart is not None

    def pending(self, study, store: Path) -> Pending:
        done = np.asarray(chart_group(store)["done"][...]).astype(bool)
        todo = [ip for ip in range(len(study.p)) if not done[ip]]
        return Pending(todo, len(todo), len(study.p))

    def tasks(self, study, store: Path, pending: Pending) -> list[Task]:
        ctx = ChartContext(study.model.params, study.orbits.chart, study.orbits.cell_range(study.s))
        out = []
        for ip in pending.work:
            starts = p_starts(store, ip, study.zeta0)
            out.append(Task(f"chart-p{ip}", run_chart_p, (str(store), ctx, ip, float(study.p[ip]), starts),
                            f"chart p{ip} (p = {study.p[ip]:g}, {len(starts)} bounding bifurcations, zeta0 = "
                            f"{ctx.chart.zeta0_range[0]:g} to {ctx.chart.zeta0_range[1]:g})"))
        return out

    def seconds(self, study, pending: Pending, ns_per_step: float, workers: int) -> float:
        """Pending p at CURVES_PER_P curves of SECONDS_PER_POINT_PER_KSTEP per point, one p per worker at a time."""
        a, b = study.orbits.chart.zeta0_range
        points = (b - a) / study.orbits.chart.max_step + RAMP_POINTS
        per_point = SECONDS_PER_POINT_PER_KSTEP * study.orbits.max_steps_per_rev / 1000.0
        return CURVES_PER_P * points * per_point * -(-pending.n_pending // max(workers, 1))

    def stats(self, results: list, wall_seconds: float, workers: int, requested: int) -> ChartStats:
        return ChartStats(len(results), sum(r.n_curves for r in results), sum(r.n_points for r in results),
                          wall_seconds, sum(r.kernel_seconds for r in results))

    def plan_rows(self, study, ns_per_step: float, workers: int) -> PlanRows:
        """Its tasks (one per p) and its wall time at SECONDS_PER_POINT_PER_KSTEP."""
        n = len(study.p)
        seconds = self.seconds(study, Pending(list(range(n)), n, n), ns_per_step, workers)
        a, b = study.orbits.chart.zeta0_range
        work = (("chart tasks", f"{n} (one per p; curves over zeta0 {a:g} to {b:g})"),)
        timing = (("chart wall time", f"about {seconds:.0f} s on {workers} workers (measured seconds per curve point "
                                      f"at {study.orbits.max_steps_per_rev} steps per revolution)"),)
        return PlanRows(work, timing, seconds)
