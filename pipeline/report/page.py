"""``index.html``: one offline page with a table of contents, the provenance, Table 1, the model and
numerics, the census and comparison (if any), the audit (if any) and every figure with its caption.

The page has no timestamp of its own: the date it shows is the store's creation time (its CF
``history``), so the same store and settings give the same bytes.
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass

from ..stages.audit import AuditResult
from .figures.catalogue import FIGURES_DIR, FigureEntry
from ..study.study import Study
from .table import Table1, grid_decimals, window_text

#: Meaning of each model parameter (rotorkernel.params.ModelParams), shown next to its value.
MODEL_MEANINGS = {
    "Pm": "mass ratio m0/m2 (bearing housing over disk)",
    "Pk": "stiffness ratio k0/k2 (housing spring over shaft)",
    "Pr": "gravity parameter m2 g / (k2 δ)",
    "b": "unbalance ρ/δ",
    "alpha": "bearing parameter δ³ √(k2 m2) / (μ R L³)",
    "zeta2": "rotor external damping ratio c2 / (2 √(k2 m2))",
    "gamma": "velocity scale of the power-law damper, δ ω_n / β",
}
#: Meaning of each numerics setting (pipeline.study.study.Numerics).
NUMERICS_MEANINGS = {
    "steps_per_rev": "RK4 steps per revolution (step 2π / steps_per_rev)",
    "transient_revs": "revolutions discarded at each s before recording",
    "record_revs": "revolutions recorded on the stroboscopic section at each s",
    "lyapunov": "largest Lyapunov exponent estimated over the record",
    "max_steps_per_rev": "largest step count of per-point refinement (2x, 4x, ... steps_per_rev)",
    "tolerance": "error tolerance of a point over one revolution, clearance units δ",
    "after_divergence": "where a chain goes on after a point that diverged at every step count",
}
_STYLE = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
          "table{border-collapse:collapse}td,th{border:1px solid #999;padding:4px 8px;text-align:left}"
          "img{max-width:100%}figure{margin:2em 0}nav li{margin:0.1em 0}")
_H2 = re.compile(r'<h2 id="([^"]+)">(.*?)</h2>')


@dataclass(frozen=True)
class Provenance:
    """Who computed the store and when: the store's creation time (ISO, None if it has none), the
    rotorpipe version that created the store, and the one that wrote this report."""

    created: str | None
    store_version: str
    report_version: str


def _e(value) -> str:
    return html.escape(str(value))


def _rows(pairs) -> str:
    return "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td><td>{_e(m)}</td></tr>" for k, v, m in pairs)


def audit_section(audit: AuditResult | None, current: bool = True) -> str:
    """The audit's summary, links and every point that moved ("" without an audit).

    ``current`` False says that some audited point's stored label is no longer the store's label
    (the audit predates the classification settings of this report).
    """
    if audit is None:
        return ""
    moved = "".join(
        f"<li>zeta0 = {pt.zeta0:g}, p = {pt.p:g}, s = {pt.s:g}: {_e(pt.label)}; fine step "
        f"{_e(pt.label_fine_step)}; long transient {_e(pt.label_long_transient)}</li>"
        for pt in audit.moved)
    stale = ("" if current else "<p><strong>Stale:</strong> labels of audited points have changed since the "
             "audit; rerun <code>rotorpipe audit</code>.</p>\n")
    return ("<h2 id=\"audit\">Convergence audit</h2>\n"
            f"<p>{_e(audit.summary())}. Files: <a href=\"audit.json\">audit.json</a>, "
            "<a href=\"audit.md\">audit.md</a>.</p>\n" + stale
            + (f"<p>Boundaries that moved:</p><ul>{moved}</ul>\n" if moved else ""))


def picked_figures_note(study: Study) -> str:
    """One line naming the figure settings picked from the grid because the study left them out ("" if none)."""
    f = study.figures
    what = {"bifurcation": f"bifurcation cell zeta0 = {f.bifurcation.zeta0:g}, p = {f.bifurcation.p:g}",
            "detail": f"detail cell zeta0 = {f.detail.zeta0:g}, p = {f.detail.p:g} at s = "
                      + ", ".join(f"{v:g}" for v in f.detail.s),
            "forces": f"forces at zeta0 = {f.forces.zeta0:g}, s = {f.forces.s:g}"}
    if not f.picked:
        return ""
    picked = "; ".join(what[key] for key in f.picked)
    return f"<p>Picked from the grid by default (the study does not set them): {html.escape(picked)}.</p>\n"


def model_section(study: Study) -> str:
    """The model parameters, the grid, the initial state and the numerics of the study."""
    model = [(name, getattr(study.model, name), MODEL_MEANINGS[name]) for name in type(study.model).model_fields]
    n = study.numerics
    numerics = [(name, getattr(n, name), NUMERICS_MEANINGS[name]) for name in type(n).model_fields]
    s = study.s
    d = grid_decimals(s)
    step = f", step {s[1] - s[0]:.{d}f}" if len(s) > 1 else ""
    grid = [("zeta0", ", ".join(f"{z:g}" for z in study.zeta0), "power-law damper ratio c0 β^(p−1) / (2 √(k0 m0)) (rows of Table 1)"),
            ("p", ", ".join(f"{v:g}" for v in study.p), "damper exponent (columns of Table 1)"),
            ("s", f"{s[0]:.{d}f} to {s[-1]:.{d}f}{step} ({len(s)} points)", "speed ratio ω/ω_n, swept upward"),
            ("s_window", window_text(study.s_window, d), "range of s of Table 1"),
            ("segment_points", study.segment_points, "s-points per task (one chain of tasks per cell)"),
            ("initial_state", ", ".join(f"{x:.6g}" for x in study.initial_state),
             "state at the first s of every cell (x0, x0', y0, y0', x2, x2', y2, y2', ε, φ)")]
    head = "<tr><th>name</th><th>value</th><th>meaning</th></tr>"
    return ("<h2 id=\"model\">Model and numerics</h2>\n"
            "<p>Dimensionless model of docs/model.md: positions in units of the bearing's radial clearance δ, "
            "time as the rotor angle τ (one revolution is 2π), forces in units of k2 δ.</p>\n"
            f"<h3>Model parameters</h3>\n<table>{head}{_rows(model)}</table>\n"
            f"<h3>Grid</h3>\n<table>{head}{_rows(grid)}</table>\n"
            f"<h3>Numerics</h3>\n<table>{head}{_rows(numerics)}</table>\n")


def _provenance(study: Study, prov: Provenance) -> str:
    when = f"on {prov.created}" if prov.created else "at a time the store does not record"
    return (f"<p>Store created by rotorpipe {_e(prov.store_version)}, {_e(when)}; report written by rotorpipe "
            f"{_e(prov.report_version)}. Study identity hash <code>{study.identity_hash()}</code>. "
            "Files: <a href=\"table1.md\">table1.md</a>, <a href=\"table1.csv\">table1.csv</a>, "
            "<a href=\"table1.tex\">table1.tex</a>, <a href=\"table1.json\">table1.json</a>, "
            "<a href=\"labels.csv\">labels.csv</a>, <a href=\"manifest.json\">manifest.json</a>.</p>\n")


def table1_section(study: Study, note: str, tab: Table1) -> str:
    """Table 1 of the page, with the numerics note below it."""
    rows = "".join(
        "<tr><th>{}</th>{}</tr>".format(
            _e(f"{z:g}"), "".join(f"<td>{_e(tab.cell(i, j))}</td>" for j in range(len(study.p))))
        for i, z in enumerate(study.zeta0))
    head = "".join(f"<th>p = {p:g}</th>" for p in study.p)
    return (f"<h2 id=\"table1\">Table 1: periodic ranges of s in {window_text(tab.s_window, tab.decimals)}</h2>\n"
            f"<table><thead><tr><th>zeta0</th>{head}</tr></thead><tbody>{rows}</tbody></table>\n"
            + (f"<pre>{_e(note)}</pre>\n" if note else ""))


def figures_section(entries: list[FigureEntry], picked: str = "") -> str:
    """Every figure with its caption and SVG link, after the note on settings picked from the grid."""
    figs = "".join(
        f'<figure id="{e.stem}"><img src="{FIGURES_DIR}/{e.stem}.png" alt="Fig. {e.number}">'
        f'<figcaption>Fig. {e.number}. {_e(e.caption)} '
        f'(<a href="{FIGURES_DIR}/{e.stem}.svg">SVG</a>)</figcaption></figure>\n'
        for e in entries)
    return f"<h2 id=\"figures\">Figures</h2>\n{picked}{figs}"


def table_of_contents(body: str, entries: list[FigureEntry]) -> str:
    """A list of links to every ``<h2 id=...>`` of ``body``; the figures section lists each figure
    with its caption's first sentence."""
    items = []
    for anchor, title in _H2.findall(body):
        sub = ""
        if anchor == "figures" and entries:
            sub = "<ul>" + "".join(f'<li><a href="#{e.stem}">Fig. {e.number}</a>: '
                                   f'{_e(e.caption.split(". ")[0])}</li>' for e in entries) + "</ul>"
        items.append(f'<li><a href="#{anchor}">{title}</a>{sub}</li>')
    return "<nav id=\"contents\"><h2>Contents</h2><ul>" + "".join(items) + "</ul></nav>\n"


def index_html(study: Study, note: str, tab: Table1, entries: list[FigureEntry], prov: Provenance,
               audit: AuditResult | None = None, census: str = "", audit_current: bool = True) -> str:
    """The report page's HTML (no timestamps of its own: the same inputs give the same bytes).

    ``census``: the HTML section of Table 1's layers and the comparison (empty without them).
    """
    body = (table1_section(study, note, tab) + model_section(study) + census
            + audit_section(audit, audit_current) + figures_section(entries, picked_figures_note(study)))
    return page_html(study, prov, body, entries)


def page_html(study: Study, prov: Provenance, body: str, entries: list[FigureEntry]) -> str:
    """index.html around ``body`` (the sections' HTML in page order): title, provenance, contents."""
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>rotorpipe: {_e(study.name)}</title><style>{_STYLE}</style></head><body>\n"
        f"<h1>Study {_e(study.name)}</h1>\n" + _provenance(study, prov) + table_of_contents(body, entries)
        + body + "</body></html>\n"
    )
