"""figure_bytes gives savefig's bytes with fewer passes: mathtext parsed once per process, the PNG's
layout run without a draw of its own (pipeline.report.figures.style, .mathtext_cache)."""

from __future__ import annotations

from io import BytesIO

import pytest
from matplotlib import rc_context
from matplotlib.font_manager import FontProperties
from matplotlib.mathtext import MathTextParser

from pipeline.report.figures import bifurcation_figure, param_title
from pipeline.report.figures.catalogue import figure_jobs
from pipeline.report.figures.jobs import FigureData
from pipeline.report.figures.mathtext_cache import shared_parses
from pipeline.report.figures.style import PNG_DPI, SVG_HASHSALT, figure_bytes
from pipeline.stages.classify import classify_points
from pipeline.stages.detail import check_details
from pipeline.store.layout import open_store, store_path, stored_study
from pipeline.study.study import study_from_canonical
from test_figures import synthetic_sweep

#: matplotlib's own parse, which every block of shared_parses must put back.
_savefig_parse = MathTextParser.parse


def _savefig_bytes(fig) -> tuple[bytes, bytes]:
    """The figure saved by matplotlib alone, PNG then SVG (what figure_bytes must reproduce)."""
    with rc_context({"svg.hashsalt": SVG_HASHSALT, "svg.fonttype": "path"}):
        png, svg = BytesIO(), BytesIO()
        fig.savefig(png, format="png", dpi=PNG_DPI, metadata={"Software": None})
        fig.savefig(svg, format="svg", dpi=PNG_DPI, metadata={"Date": None})
    return png.getvalue(), svg.getvalue()


def test_every_report_figure_has_savefigs_bytes(smoke_run):
    path = store_path(smoke_run)
    group = open_store(path, mode="r")
    study = study_from_canonical(stored_study(group), smoke_run)
    labels, data = classify_points(group, study), FigureData(path)
    jobs = figure_jobs(study, check_details(group, study))
    assert len(jobs) == 6
    for number, job in enumerate(jobs, start=3):
        reference = _savefig_bytes(job.draw(data, study, labels, *job.args)[0])
        png, svg = figure_bytes(job.draw(data, study, labels, *job.args)[0])
        assert png == reference[0], f"fig{number:02d}.png"
        assert svg == reference[1], f"fig{number:02d}.svg"


def test_figure_bytes_leaves_the_figure_as_savefig_does():
    """The layout engine, canvas and dpi are put back, and a second save starts from the state
    savefig's would (matplotlib's layout depends on where the Axes were)."""
    s, sec, status = synthetic_sweep()
    ours, theirs = (bifurcation_figure(s, sec, status, ("x0", "y2"), param_title(0.05, 3)) for _ in range(2))
    engine, canvas, dpi = ours.get_layout_engine(), ours.canvas, ours.dpi
    for _ in range(2):
        assert figure_bytes(ours) == _savefig_bytes(theirs)
        assert ours.get_layout_engine() is engine and ours.canvas is canvas and ours.dpi == dpi
        assert MathTextParser.parse is _savefig_parse


def test_parsers_share_one_parse_inside_the_block_only():
    prop = FontProperties(size=8, math_fontfamily="dejavusans")
    a, b = MathTextParser("path"), MathTextParser("path")
    text = r"$x_2'=\mathrm{d}x_2/\mathrm{d}\tau$"
    assert a.parse(text, 300, prop) is not b.parse(text, 300, prop)  # matplotlib: one cache per parser
    with shared_parses():
        shared = a.parse(text, 300, prop)
        assert b.parse(text, 300, prop) is shared
        assert b.parse(text, 72, prop) is not shared  # another dpi, another parse
        assert b.parse(text, 300, FontProperties(size=9, math_fontfamily="dejavusans")) is not shared
        assert MathTextParser("agg").parse(text, 300, prop) is not shared  # another output type
        with rc_context({"mathtext.default": "rm"}):
            assert b.parse(text, 300, prop) is not shared  # rc settings read while parsing
    assert MathTextParser.parse is _savefig_parse
    assert MathTextParser("path").parse(text, 300, prop) is not shared


def test_shared_parses_give_what_a_parser_gives():
    prop = FontProperties(size=8, math_fontfamily="dejavusans")
    text = r"$\zeta_0=0.05,\ p=3$"
    own = MathTextParser("path").parse(text, 72, prop)
    with shared_parses():
        assert MathTextParser("path").parse(text, 72, prop) == own


@pytest.mark.parametrize("output", ["path", "agg"])
def test_shared_parses_raise_a_parsers_error(output):
    with shared_parses(), pytest.raises(ValueError):
        MathTextParser(output).parse(r"$\frac{1}$", 72, FontProperties())
