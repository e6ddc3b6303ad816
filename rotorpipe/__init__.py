"""rotorpipe's Python API: run a study, open its results, draw its figures (for notebooks).

    import rotorpipe
    summary = rotorpipe.run("jobs/smoke.yaml", out="results/smoke", workers=2)
    ds = rotorpipe.open_results("results/smoke")
    fig = rotorpipe.bifurcation_figure(ds, zeta0=0.05, p=3)

This package is the public import. ``pipeline`` and ``rotorkernel`` are rotorpipe's
internal packages; importing ``rotorpipe`` first checks that the ``pipeline`` Python
finds is the one installed with it, not another distribution's package of that name.
"""

from __future__ import annotations

import importlib.util
from importlib.metadata import version as _version
from pathlib import Path


def _check_internal_package() -> None:
    """Refuse to run on a foreign top-level ``pipeline`` package that shadows rotorpipe's own."""
    spec = importlib.util.find_spec("pipeline")
    ours = Path(__file__).resolve().parent.parent / "pipeline" / "__init__.py"
    found = Path(spec.origin).resolve() if spec is not None and spec.origin else None
    if found != ours:
        raise ImportError(f"rotorpipe needs its internal package 'pipeline' at {ours.parent}, but Python "
                          f"finds {found or 'none'}: another package named 'pipeline' shadows it; install "
                          "rotorpipe in its own virtual environment")


_check_internal_package()

from pipeline.errors import StoreError, StudyError, UserError  # noqa: E402
from pipeline.commands.run import RunSummary  # noqa: E402
from pipeline.study.study import Study  # noqa: E402

from .plots import (  # noqa: E402
    bifurcation_figure,
    bifurcation_grid_figure,
    detail_figure,
    force_figure,
    save_figure,
)
from .results import SectionPoints, detail_trajectory, grid_value, open_results, section_points  # noqa: E402
from .runs import load_study, run  # noqa: E402

__version__ = _version("rotorpipe")

__all__ = [
    "RunSummary", "SectionPoints", "StoreError", "Study", "StudyError", "UserError", "__version__",
    "bifurcation_figure", "bifurcation_grid_figure", "detail_figure", "detail_trajectory", "force_figure",
    "grid_value", "load_study", "open_results", "run", "save_figure", "section_points",
]
