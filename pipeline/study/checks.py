"""Checks of a study across its sections, each problem one line (the schema checks each section alone).

:func:`cross_problems` checks a validated study. When some sections fail the schema,
:func:`section_problems` still runs every check whose sections are valid on their own, so a
refusal lists every problem at once.
"""

from __future__ import annotations

from typing import Any

from pydantic import TypeAdapter, ValidationError

from .grid import min_steps_per_rev
from .schema import Figures, Grid, Numerics, Report
from .figures import default_figures, off_grid_problems

#: A study above this many RK4 steps (about 4 core-hours at ~150 ns per step)
#: needs ``--force``: it is more likely a typo than an intent.
MAX_STEPS_WITHOUT_FORCE = 1e11
#: Upper bound of detail_revs x steps_per_rev: rows of one detail trajectory (2e6 rows = 160 MB).
MAX_DETAIL_ROWS = 2_000_000
#: The sections the checks read.
CHECKED = ("model", "grid", "numerics", "report", "figures")


def _numerics_problems(model, grid: Grid | None, n: Numerics) -> list[str]:
    out = []
    if model is not None and grid is not None:
        need = min_steps_per_rev(model.params, grid.s[0])
        if n.steps_per_rev < need:
            out.append(f"numerics.steps_per_rev = {n.steps_per_rev}: must be >= {need} for RK4 to be stable "
                       f"at the lowest s = {grid.s[0]:g}")
    if n.max_steps_per_rev < n.steps_per_rev:
        out.append(f"numerics.max_steps_per_rev = {n.max_steps_per_rev}: must be >= numerics.steps_per_rev = "
                   f"{n.steps_per_rev} (refinement only doubles the step count)")
    return out


def _checks(model, grid: Grid | None, numerics: Numerics | None, report: Report | None,
            figures: Figures | None, *, force: bool) -> list[str]:
    """Every problem across the given sections (None: a section that failed the schema, not checked)."""
    out = _numerics_problems(model, grid, numerics) if numerics is not None else []
    if report is not None and report.s_window is not None and not report.s_window[0] <= report.s_window[1]:
        out.append(f"report.s_window = {list(report.s_window)}: the first value must be <= the second")
    if figures is not None and numerics is not None:
        rows = figures.detail_revs * numerics.steps_per_rev
        if rows > MAX_DETAIL_ROWS:
            out.append(f"figures.detail_revs = {figures.detail_revs}: with {numerics.steps_per_rev} steps per "
                       f"revolution that is {rows} stored states per trajectory; at most {MAX_DETAIL_ROWS} "
                       "are allowed")
    if figures is not None and grid is not None:
        out += off_grid_problems(default_figures(figures, grid), grid)
    if grid is not None and numerics is not None and not force:
        points = len(grid.zeta0) * len(grid.p) * len(grid.s)
        total = points * numerics.steps_per_point
        if total > MAX_STEPS_WITHOUT_FORCE:
            out.append(f"grid: {points} points x {numerics.steps_per_point} steps = {total:.3g} RK4 steps "
                       f"exceeds {MAX_STEPS_WITHOUT_FORCE:.0e}; pass --force if you mean it")
    return out


def cross_problems(study, *, force: bool) -> list[str]:
    """Every problem across the sections of a validated :class:`~pipeline.study.study.Study`."""
    return _checks(study.model, study.grid, study.numerics, study.report, study.figures, force=force)


def section_problems(data: dict, fields: dict[str, Any], context: dict, *, force: bool) -> list[str]:
    """The checks of :func:`cross_problems` on the sections of ``data`` that are valid on their own
    (``fields``: the study's pydantic fields, for each section's type and default)."""
    parts = {}
    for name in CHECKED:
        field = fields[name]
        try:
            if name in data:
                parts[name] = TypeAdapter(field.annotation).validate_python(data[name], context=context)
            else:
                parts[name] = None if field.is_required() else field.get_default(call_default_factory=True)
        except ValidationError:
            parts[name] = None
    return _checks(**parts, force=force)
