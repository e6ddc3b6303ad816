"""The ``rotorpipe`` command line: plan, run, report, verify, audit, cell."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from .execute.dask_logs import route_dask_logs
from .errors import UserError
from .execute.faults import DEBUG_ENV, FaultContext, stored_segments
from .execute.interrupts import EXIT_INTERRUPTED, NO_CONTEXT, guarded

# plain click help: flags without a <bool> metavar, -h beside --help, shell completion installable
app = typer.Typer(no_args_is_help=True, pretty_exceptions_enable=False, rich_markup_mode=None,
                  context_settings={"help_option_names": ["-h", "--help"]},
                  help="Distributed parameter sweeps of a rotor in short journal bearings on power-law dampers.")
#: Width for output that goes to a file or pipe (rich would use 80 and cut table cells).
PIPE_WIDTH = 160
err = Console(stderr=True, highlight=False, width=None if sys.stderr.isatty() else PIPE_WIDTH)
out = Console(highlight=False, width=None if sys.stdout.isatty() else PIPE_WIDTH)
#: Progress and notes on stderr (``--quiet`` silences it; errors always go to ``err``).
progress = Console(stderr=True, highlight=False, width=None if sys.stderr.isatty() else PIPE_WIDTH)

StudyArg = Annotated[Path, typer.Argument(help="study file (YAML), e.g. jobs/paper.yaml", show_default=False)]
ForceOpt = Annotated[bool, typer.Option("--force", help="accept a study larger than the sanity limit")]


def _print_version(value: bool) -> None:
    if value:
        from .versions import versions

        out.print(f"rotorpipe {versions()['rotorpipe']}")
        raise typer.Exit()


@app.callback()
def _options(
    version: Annotated[bool, typer.Option("--version", is_eager=True, callback=_print_version,
                                          help="print rotorpipe's version and exit")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="print only errors and results, no progress")] = False,
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="also print dask's log messages")] = False,
    debug: Annotated[bool, typer.Option("--debug", help=f"show the full traceback of a runtime fault "
                                        f"(or set {DEBUG_ENV}=1)")] = False,
) -> None:
    """Distributed parameter sweeps of a rotor in short journal bearings on power-law dampers."""
    if quiet and verbose:
        raise typer.BadParameter("--quiet and --verbose exclude each other")
    if debug:
        os.environ[DEBUG_ENV] = "1"  # read where a fault is reported
    if quiet:
        progress.quiet = True
    route_dask_logs(verbose)


def refinement_caveat(study) -> str:
    """What the estimate leaves out: refined points (their count depends on the results); "" at a fixed step."""
    n = study.numerics
    if n.max_steps_per_rev == n.steps_per_rev:
        return ""
    return (f"adds work, not in the estimate: a point refined to m x {n.steps_per_rev} "
            f"(up to {n.max_steps_per_rev}) costs about 2m - 1 times as much")


def _positive(name: str, value: int | None, low: int = 1) -> None:
    """Refuse an out-of-range integer option with the project's one-line message."""
    if value is not None and value < low:
        raise UserError(f"{name} = {value}: must be >= {low}")


def _guard(fn, interrupted: Callable[[], str] = lambda: "",
           context: Callable[[], FaultContext] = lambda: NO_CONTEXT) -> None:
    guarded(err, fn, interrupted, context)


def _load(study: Path, force: bool = False):
    from .study.study import load_study

    return load_study(study, force=force)


@app.command("plan")
def plan_cmd(study: StudyArg, workers: Annotated[int | None, typer.Option(
                 help="workers to predict for (default: the study's batch jobs, execution.workers or the cores)")] = None,
             force: ForceOpt = False) -> None:
    """Show cells, segments, tasks, RK4 steps, critical path, useful workers and predicted wall time; writes nothing."""

    def body():
        import os

        _positive("--workers", workers)
        the_study = _load(study, force)
        # imported once the study is valid: a refused study is answered without numba or dask
        from .commands.estimate import kernels_cached, stages_estimate
        from .commands.run import calibrate_ns_per_step
        from .stages.registry import study_stages

        cluster = the_study.execution.cluster
        batch_jobs = cluster.jobs if cluster.kind != "local" else None
        n_workers = workers or batch_jobs or the_study.execution.workers or os.cpu_count() or 1
        cached = kernels_cached()  # before the calibration, which compiles and fills the cache
        ns = calibrate_ns_per_step(the_study)
        parts = {stage.name: stage.plan_rows(the_study, ns, n_workers) for stage in study_stages(the_study)}
        whole = stages_estimate(the_study, {k: p.seconds for k, p in parts.items()}, ns_per_step=ns, cached=cached)
        t = Table(title=f"study {the_study.name}", show_header=False)
        for k, v in (*(row for p in parts.values() for row in p.work),
                     ("kernel speed here", f"{ns:.0f} ns per step"),
                     *(row for p in parts.values() for row in p.timing),
                     ("predicted wall time", f"{whole.text()} on {n_workers} workers"),
                     ("numba cache", "" if cached else "was empty: this plan compiled the kernels, so a run "
                                                       "now loads them from the cache"),
                     ("refinement", refinement_caveat(the_study)),
                     ("output", str(the_study.output))):
            if v:
                t.add_row(k, v)
        out.print(t)

    _guard(body)


@app.command("run")
def run_cmd(
    study: StudyArg,
    out_dir: Annotated[Path | None, typer.Option("--out", help="output directory (default: the study's output)")] = None,
    workers: Annotated[int | None, typer.Option(help="worker processes of the local cluster")] = None,
    scheduler: Annotated[str | None, typer.Option(help="address of a running dask scheduler")] = None,
    scheduler_file: Annotated[str | None, typer.Option(help="scheduler file of a running dask cluster")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="delete the existing store and compute everything again")] = False,
    force: ForceOpt = False,
) -> None:
    """Compute the study (resuming a partial store), classify, and write Table 1 and the figures."""

    target: list[Path] = []

    def body():
        _positive("--workers", workers)
        if workers is not None and (scheduler or scheduler_file):
            raise UserError("--workers sizes the embedded local cluster: it cannot be used with "
                            "--scheduler or --scheduler-file (size that cluster where it is started)")
        the_study = _load(study, force)
        if workers is not None and the_study.execution.cluster.kind != "local":
            raise UserError(f"--workers sizes the embedded local cluster; this study runs on a "
                            f"{the_study.execution.cluster.kind} cluster (set execution.cluster.jobs instead)")
        target.append(out_dir or the_study.output)
        # imported once the study is valid: a refused study never waits for numba, dask, zarr or matplotlib
        from .commands.run import RunOptions, run_study

        summary = run_study(the_study, RunOptions(target[0], workers, scheduler, scheduler_file, overwrite), progress)
        stats = summary.stats
        if stats is None:
            out.print(f"all {summary.skipped} segments were already stored; report rewritten")
        else:
            requested = f" ({stats.requested} requested)" if stats.requested != stats.workers else ""
            out.print(f"computed {summary.computed} segments ({summary.skipped} already stored) on "
                      f"{stats.workers} workers{requested} in {stats.wall_seconds:.1f} s: "
                      f"{stats.steps_per_second:.3g} RK4 steps/s, efficiency {stats.efficiency:.2f}")
        if summary.census is not None:
            c = summary.census
            out.print(f"census: {c.down_tasks} downward and {c.ensemble_tasks} ensemble tasks in {c.wall_seconds:.1f} s "
                      f"(kernel {c.kernel_seconds:.1f} s); at most {c.max_attractors} attractors at a point")
        if summary.orbits is not None:
            o = summary.orbits
            out.print(f"orbits: {o.cells} cells, {o.branches} branches ({o.seed_branches} from the sweep's periodic "
                      f"points), {o.bifurcations} bifurcations in "
                      f"{o.wall_seconds:.1f} s (tasks {o.kernel_seconds:.1f} s)"
                      + (f"; {o.seeds_not_solved} of the sweep's periodic points off every branch not solved (no "
                         "orbit of their period within Newton's reach)" if o.seeds_not_solved else "")
                      + (f"; {o.seeds_left} seeds off every branch left unfollowed (the store's branch slots are "
                         "full)" if o.seeds_left else "") + (f"; {o.census.describe()}" if o.census is not None else ""))
        if summary.chart is not None:
            c = summary.chart
            out.print(f"chart: {c.p_values} p values, {c.curves} bifurcation curves ({c.points} points) in "
                      f"{c.wall_seconds:.1f} s (tasks {c.kernel_seconds:.1f} s)")
        if summary.diverged:
            out.print(f"{summary.diverged} points diverged (status 'diverged' in the store and the tables)")
        out.print(f"total {summary.total_seconds:.1f} s; store {summary.store}; report {summary.manifest.parent}")

    def resume_hint() -> str:
        where = f"every finished segment is stored in {target[0]}; " if target else ""
        return f": {where}run the same command again to resume"

    def context() -> FaultContext:
        from .store.layout import store_path

        if not target:
            return NO_CONTEXT
        return FaultContext(f"writing {target[0]}", lambda: stored_segments(store_path(target[0]), target[0]))

    _guard(body, resume_hint, context)


@app.command("report")
def report_cmd(
    output: Annotated[Path, typer.Argument(help="output directory of a run (holds store.zarr)")],
    study: Annotated[Path | None, typer.Option(help="study file with new classify/report settings "
                                                    "(must describe the same computation)")] = None,
) -> None:
    """Redo classification, Table 1 and every figure from an existing store, without integrating."""

    def body():
        from .report.workers import figure_workers, start_fork_server, stored_study_or_none

        the_study = _load(study) if study else None
        # the figure workers' imports run beside this process's (report.workers)
        if figure_workers(the_study or stored_study_or_none(output)) > 1:
            start_fork_server()
        from .report.write import report_study

        manifest = report_study(output, the_study)
        out.print(f"report written: {manifest.parent} (manifest {manifest.name})")

    _guard(body, lambda: ": the previous artefacts may be incomplete; run the same command again",
           lambda: FaultContext(f"writing the report in {output}",
                                lambda: f"the store is unchanged; the report in {output} may be incomplete",
                                "rewrite the report"))


@app.command("verify")
def verify_cmd(
    output: Annotated[Path, typer.Argument(help="output directory of a run (holds store.zarr)")],
) -> None:
    """Read every chunk of a run's store and check its checksum; list each bad one with its cell and segment."""

    def body():
        from .errors import CorruptStore
        from .store.repair import unchecked_store
        from .store.layout import STORE_NAME, store_path
        from .store.verify import verify_store
        from .stages.registry import segment_flags

        path = store_path(output)
        if not (path / "zarr.json").exists():
            raise UserError(f"{output} holds no rotorpipe store ({STORE_NAME} with a zarr.json); "
                            "give the output directory of a run")
        result = verify_store(path, segment_flags())
        for bad in result.bad:
            out.print(escape(bad.describe()), soft_wrap=True)
        if result.unchecked:
            raise unchecked_store(path, result)
        if result.bad:
            n = len(result.bad)
            raise CorruptStore(f"{n} bad chunk{'s' if n != 1 else ''} in {path}; `rotorpipe run STUDY.yaml "
                               f"--out {output}` (the study it was made for) recomputes the segments they "
                               "belong to")
        out.print(f"{path}: {result.chunks} chunks in {result.nodes} metadata documents verified, none damaged")

    _guard(body)


@app.command("audit")
def audit_cmd(
    study: StudyArg,
    store: Annotated[Path, typer.Option(help="output directory of a run of the study (holds store.zarr)")],
    workers: Annotated[int | None, typer.Option(help="worker processes of the local cluster")] = None,
    scheduler: Annotated[str | None, typer.Option(help="address of a running dask scheduler")] = None,
    scheduler_file: Annotated[str | None, typer.Option(help="scheduler file of a running dask cluster")] = None,
) -> None:
    """Recompute the points next to label changes at a doubled step and transient; write audit.json/md."""

    def body():
        from .report.audit import audit_study

        _positive("--workers", workers)
        result = audit_study(_load(study), store, workers=workers, scheduler=scheduler,
                             scheduler_file=scheduler_file)
        out.print(result.summary())
        for pt in result.moved:
            out.print(f"moved: zeta0 = {pt.zeta0:g}, p = {pt.p:g}, s = {pt.s:g}: {pt.label} -> fine step "
                      f"{pt.label_fine_step}, long transient {pt.label_long_transient}")
        out.print(f"written: {store / 'audit.json'}, {store / 'audit.md'}")

    _guard(body)


def _cell_table(zeta0: float, p: float, points) -> Table:
    """The rich table ``rotorpipe cell`` prints: one row per point."""
    t = Table(title=f"cell zeta0 = {zeta0:g}, p = {p:g}")
    for col in ("s", "status", "label", "period", "lambda", "spread", "eps range", "steps/rev", "error", "bitwise"):
        t.add_column(col, justify="right")

    def f(x, fmt):
        return "-" if x is None else format(x, fmt)

    for pt in points:
        t.add_row(f"{pt.s:g}", pt.status, pt.label + (" (creeping)" if pt.creeping else ""),
                  str(pt.period), f(pt.lyapunov, "+.4f"), f(pt.spread, ".3g"),
                  "-" if pt.eps_min is None else f"{pt.eps_min:.4f}-{pt.eps_max:.4f}",
                  f"{pt.steps_per_rev}" + (" (refined)" if pt.refined else ""),
                  f(pt.error_estimate, ".2g"),
                  "-" if pt.bitwise is None else ("yes" if pt.bitwise else "NO"))
    return t


def _cell_orbits(the_study, zeta0: float, p: float, s: float | None, store: Path | None, as_json: bool) -> None:
    import json

    from .commands.cell_orbits import cell_orbits

    if s is None:
        raise UserError("--orbits needs --s (the speed ratio to list the orbits at)")
    found = cell_orbits(the_study, zeta0, p, s, store)
    if as_json:
        out.print_json(json.dumps(found.as_json()))
        return
    t = Table(title=f"orbits at zeta0 = {zeta0:g}, p = {p:g}, s = {s:g} ({found.source})")
    for col in ("period", "stable", "max |mu|", "multipliers (largest first)", "steps/rev"):
        t.add_column(col)
    for o in found.orbits:
        mus = ", ".join(f"{complex(*m):.4g}" for m in o["multipliers"][:4])
        t.add_row(str(o["period"]), "yes" if o["stable"] else "no", f"{o['max_abs_multiplier']:.4f}", mus + ", ...",
                  str(o["steps_per_rev"]))
    out.print(t if found.orbits else f"no orbit of the continued branches at s = {s:g} ({found.source})")


@app.command("cell")
def cell_cmd(
    study: StudyArg,
    zeta0: Annotated[float, typer.Option("--zeta0", help="suspension damping coefficient (on the grid)")],
    p: Annotated[float, typer.Option("--p", help="damping exponent (on the grid)")],
    s: Annotated[float | None, typer.Option("--s", help="one s-point (on the grid); without --s and --s-range, "
                                                        "the whole cell runs")] = None,
    s_range: Annotated[tuple[float, float] | None, typer.Option("--s-range", help="first and last s (on the grid)")] = None,
    store: Annotated[Path | None, typer.Option(help="output directory (or store.zarr) of a run: start each "
                                                    "point from the state the sweep used and compare")] = None,
    plot: Annotated[Path | None, typer.Option(help="write the detail and force figures of each point here")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of a table")] = False,
    orbits: Annotated[bool, typer.Option("--orbits", help="list the periodic orbits at --s (from the store's "
                                                          "orbits group if it holds the cell, else computed)")] = False,
    transient_revs: Annotated[int | None, typer.Option(help="override the study (experiment)")] = None,
    record_revs: Annotated[int | None, typer.Option(help="override the study (experiment)")] = None,
    steps_per_rev: Annotated[int | None, typer.Option(help="override the study's base step count (experiment)")] = None,
) -> None:
    """Rerun one cell (every s, unless --s or --s-range picks points) in-process, and show it closely."""

    def body():
        import json

        from .commands.cell import run_cell, write_plots

        _positive("--transient-revs", transient_revs, 0)
        _positive("--record-revs", record_revs, 1)
        _positive("--steps-per-rev", steps_per_rev, 4)
        the_study = _load(study)
        if orbits:
            return _cell_orbits(the_study, zeta0, p, s, store, as_json)
        changes = {k: v for k, v in (("transient_revs", transient_revs), ("record_revs", record_revs),
                                     ("steps_per_rev", steps_per_rev)) if v is not None}
        if changes:
            note = ", ".join(f"{k} = {v}" for k, v in changes.items())
            err.print(f"[yellow]note:[/] {note} overrides the study: the results no longer match "
                      f"{'the store' if store else 'a run of the study'}", soft_wrap=True)
        from .commands.run import check_output, remove_empty

        created = check_output(plot, "--plot") if plot else []
        try:
            run = run_cell(the_study, zeta0, p, s=s, s_range=s_range, store=store, changes=changes)
        except (UserError, KeyboardInterrupt):
            remove_empty(created)  # a refused request leaves no empty --plot directory behind
            raise
        if as_json:
            out.print_json(json.dumps([pt.as_json() for pt in run.points]))
        else:
            out.print(_cell_table(zeta0, p, run.points))
        if plot:
            paths = write_plots(the_study, run, plot, store)
            progress.print(f"{len(paths)} figure files written to {plot}")

    _guard(body)


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        err.print("interrupted")
        sys.exit(EXIT_INTERRUPTED)
