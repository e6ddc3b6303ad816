"""``index.html``: Table 1, the numerics note, the audit (if run) and every figure with its caption, on one page."""

from __future__ import annotations

import html

from .audit_report import AuditResult
from .figures.catalogue import FIGURES_DIR, FigureEntry
from .study import Study
from .table import Table1


def audit_section(audit: AuditResult | None) -> str:
    """The audit's summary, links and every point that moved ("" without an audit)."""
    if audit is None:
        return ""
    moved = "".join(
        f"<li>zeta0 = {pt.zeta0:g}, p = {pt.p:g}, s = {pt.s:g}: {html.escape(pt.label)}; fine step "
        f"{html.escape(pt.label_fine_step)}; long transient {html.escape(pt.label_long_transient)}</li>"
        for pt in audit.moved)
    return ("<h2>Convergence audit</h2>\n"
            f"<p>{html.escape(audit.summary())}. Files: <a href=\"audit.json\">audit.json</a>, "
            "<a href=\"audit.md\">audit.md</a>.</p>\n"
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


def index_html(study: Study, note: str, tab: Table1, entries: list[FigureEntry],
               audit: AuditResult | None = None, census: str = "") -> str:
    """The report page's HTML (no timestamps: the same inputs give the same bytes).

    ``census``: the HTML section of Table 1's layers and the comparison (empty without them).
    """
    rows = "".join(
        "<tr><th>{}</th>{}</tr>".format(
            html.escape(f"{z:g}"), "".join(f"<td>{html.escape(tab.cell(i, j))}</td>" for j in range(len(study.p))))
        for i, z in enumerate(study.zeta0))
    head = "".join(f"<th>p = {p:g}</th>" for p in study.p)
    figs = "".join(
        f'<figure id="{e.stem}"><img src="{FIGURES_DIR}/{e.stem}.png" alt="Fig. {e.number}">'
        f'<figcaption>Fig. {e.number}. {html.escape(e.caption)} '
        f'(<a href="{FIGURES_DIR}/{e.stem}.svg">SVG</a>)</figcaption></figure>\n'
        for e in entries)
    lo, hi = study.s_window
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>rotorpipe: {html.escape(study.name)}</title>"
        "<style>body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
        "table{border-collapse:collapse}td,th{border:1px solid #999;padding:4px 8px}"
        "img{max-width:100%}figure{margin:2em 0}</style></head><body>\n"
        f"<h1>Study {html.escape(study.name)}</h1>\n"
        f"<p>Study identity hash <code>{study.identity_hash()}</code>. "
        "Files: <a href=\"table1.md\">table1.md</a>, <a href=\"table1.csv\">table1.csv</a>, "
        "<a href=\"table1.tex\">table1.tex</a>, <a href=\"table1.json\">table1.json</a>, "
        "<a href=\"labels.csv\">labels.csv</a>, <a href=\"manifest.json\">manifest.json</a>.</p>\n"
        f"<h2>Table 1: periodic ranges of s in [{lo:g}, {hi:g}]</h2>\n"
        f"<table><thead><tr><th>zeta0</th>{head}</tr></thead><tbody>{rows}</tbody></table>\n"
        + (f"<pre>{html.escape(note)}</pre>\n" if note else "")
        + census
        + audit_section(audit)
        + f"<h2>Figures</h2>\n{picked_figures_note(study)}{figs}</body></html>\n"
    )
