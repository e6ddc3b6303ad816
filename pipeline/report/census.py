"""Report artefacts of the census: Table 1 in layers, the comparison with the published table, figures.

Reads only the store (and the published table); writes ``table1_layers.{md,csv,tex,json}``,
``compare.{md,json}`` (when the study names a published table), ``multistability.{md,json}``
(when the store holds attractors) and the census figures, and
returns what it wrote so that the manifest and the report page list it.
"""

from __future__ import annotations

import csv
import html
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr

from rotorkernel import DIVERGED
from rotorkernel.classify import DEFAULT_SETTINGS, ClassifySettings, Label, classify_section
from rotorkernel.kinds import KIND_ORBIT

from .figures import census as cf
from ..errors import StoreError
from ..store.census import GROUP, REACHED_BITS
from .attractor_kinds import kind_names
from .compare import PublishedTable, compare_cell, compare_json, compare_markdown, interval_mask, layer_summary
from .figures.style import param_title
from .census_reach import reach_json, reach_markdown, reach_rows
from .layers import LAYERS, cell_evidence, layer_masks
from .orbit_evidence import OrbitInputs, point_evidence
from .multistability import count_columns, multistability_json, multistability_markdown, multistability_rows
from .record_drift import cell_drifts
from .table import Table1, grid_decimals, table1, table1_csv, table1_json, table1_latex, table1_markdown, window_text


@dataclass(frozen=True)
class CensusData:
    """What the report needs from a store with (or without) a census group; arrays (nz, np, ns, ...)."""

    up_code: np.ndarray
    up_section: np.ndarray
    band_k: np.ndarray
    band_width: np.ndarray
    down_code: np.ndarray | None
    down_section: np.ndarray | None
    n_attractors: np.ndarray | None
    attractor_label: np.ndarray | None
    attractor_share: np.ndarray | None
    refined: np.ndarray
    n_diverged: np.ndarray | None = None
    attractor_size: np.ndarray | None = None
    attractor_kind: np.ndarray | None = None
    attractor_orbit_period: np.ndarray | None = None
    attractor_reached: np.ndarray | None = None
    attractor_starts: np.ndarray | None = None
    #: The upward labels' periods (0 where not periodic); None where the caller has no labels' periods.
    up_period: np.ndarray | None = None

    @property
    def kinds(self) -> np.ndarray | None:
        """Per attractor slot its kind text (:func:`pipeline.report.attractor_kinds.kind_names`)."""
        if self.attractor_kind is None:
            return None
        return kind_names(self.attractor_kind, self.attractor_orbit_period)

    @property
    def identified_label(self) -> np.ndarray | None:
        """Per attractor slot the label the comparison reads (:func:`identified_codes`)."""
        if self.attractor_label is None:
            return None
        return identified_codes(self.attractor_kind, self.attractor_label)

    def reached_code(self, source: str) -> np.ndarray | None:
        """(nz, np, ns) the identified label of the attractor ``source`` reached (-1 where none)."""
        if self.attractor_reached is None:
            return None
        hit = (self.attractor_reached & REACHED_BITS[source]) > 0
        codes = np.where(hit, self.identified_label, -1)
        return codes.max(axis=-1, initial=-1).astype(np.int8)


def identified_codes(kind: np.ndarray, label: np.ndarray) -> np.ndarray:
    """Label codes as the identification has them: PERIODIC exactly where the attractor is a
    stable periodic orbit; a period-k record without one (a torus around an unstable orbit, a
    transient) reads NONPERIODIC; other labels as recorded; -1 in unused slots."""
    periodic = kind == KIND_ORBIT
    out = np.where(label == Label.PERIODIC, np.int8(Label.NONPERIODIC), label).astype(np.int8)
    out = np.where(periodic, np.int8(Label.PERIODIC), out)
    return np.where(kind >= 0, out, np.int8(-1)).astype(np.int8)


def _down_codes(g, settings: ClassifySettings) -> tuple[np.ndarray, np.ndarray] | tuple[None, None]:
    if "down_section" not in g or not np.any(np.asarray(g["down_done"][...])):
        return None, None
    sec, status, lyap = (np.asarray(g[n][...]) for n in ("down_section", "down_status", "down_lyapunov"))
    codes = np.full(status.shape, -1, np.int8)
    for idx in zip(*np.nonzero(status >= 0)):
        codes[idx] = classify_section(sec[idx], lyap[idx], settings, diverged=status[idx] == DIVERGED).code
    return codes, sec


def census_data(group: zarr.Group, labels, classify: ClassifySettings = DEFAULT_SETTINGS) -> CensusData:
    """Collect the report's inputs from the store and the classification stage's ``labels``.

    A point counts as refined where the store's ``refined`` says the upward sweep refined it.
    The census parts are None for a store without a census group.
    """
    up_section = np.asarray(group["section"][...])
    up_code, k, w, period = labels.code, labels.band_k, labels.band_width, np.asarray(labels.period)
    refined = np.asarray(group["refined"][...]).astype(bool)
    if GROUP not in group:
        return CensusData(up_code, up_section, k, w, None, None, None, None, None, refined, up_period=period)
    g = group[GROUP]
    down_code, down_section = _down_codes(g, classify)
    n = np.asarray(g["n_attractors"][...])
    if np.any(n >= 0) and "attractor_kind" not in g:
        raise StoreError(f"the census group of {group.store_path} has attractors without kinds: it was computed "
                         "before the identification by orbits; remove the store and run the study again")
    if not np.any(n >= 0):
        return CensusData(up_code, up_section, k, w, down_code, down_section, None, None, None, refined,
                          up_period=period)
    return CensusData(up_code, up_section, k, w, down_code, down_section, n,
                      np.asarray(g["attractor_label"][...]), np.asarray(g["attractor_share"][...]), refined,
                      np.asarray(g["n_diverged"][...]), np.asarray(g["attractor_size"][...]),
                      np.asarray(g["attractor_kind"][...]), np.asarray(g["attractor_orbit_period"][...]),
                      np.asarray(g["attractor_reached"][...]), np.asarray(g["attractor_starts"][...]), period)


def layer_tables(study, data: CensusData) -> list[tuple[str, Table1, np.ndarray]]:
    """(layer, its Table 1, its periodic mask) for every layer the data allow."""
    masks = layer_masks(data.up_code, data.band_k, data.down_code, data.identified_label)
    s, z, p = np.array(study.s), np.array(study.zeta0), np.array(study.p)
    return [(name, table1(s, z, p, masks[name], study.s_window), masks[name]) for name in LAYERS if name in masks]


def layers_markdown(tables) -> str:
    return "\n".join(f"## Layer: {name}\n\n{table1_markdown(t)}" for name, t, _ in tables)


def layers_csv(tables) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for k, (name, t, _) in enumerate(tables):
        rows = list(csv.reader(io.StringIO(table1_csv(t))))
        for r, row in enumerate(rows):
            if r > 0 or k == 0:
                w.writerow(["layer" if r == 0 else name] + row)
    return buf.getvalue()


def layers_latex(tables) -> str:
    return "\n".join(f"% Layer: {name}\n{table1_latex(t)}" for name, t, _ in tables)


def layers_json(tables) -> str:
    docs = [{"layer": name, **json.loads(table1_json(t))} for name, t, _ in tables]
    return json.dumps({"tables": docs}, indent=2, sort_keys=True)


def _orbit_evidence(orbits: OrbitInputs | None, iz: int, ip: int, s, inside, data: CensusData):
    """The orbit evidence at the cell's grid points inside the window; None without its stored orbits."""
    cell = None if orbits is None else orbits.cells.get((iz, ip))
    if cell is None:
        return None
    return [point_evidence(cell, float(s[i]), data.up_section[iz, ip, i], int(data.up_code[iz, ip, i]),
                           orbits.settings) for i in np.flatnonzero(inside)]


def comparison(study, tables, data: CensusData, published: PublishedTable, orbits: OrbitInputs | None = None) -> list:
    """One CellComparison per cell of the study that the published table has (with ``orbits``, their evidence)."""
    s = np.array(study.s)
    inside = interval_mask(s, [published.s_window], published.s_window)
    labels, down = data.identified_label, data.reached_code("down")  # whole-grid arrays, once
    if down is None:
        down = data.down_code
    rows = []
    for iz, ip, z, p, ref in published.study_cells(study.zeta0, study.p):
        layers = {name: (t.intervals[iz][ip], mask[iz, ip]) for name, t, mask in tables}
        ev = None
        if ref is not None:
            share = None if data.attractor_share is None else data.attractor_share[iz, ip]
            ev = cell_evidence(s, inside, interval_mask(s, ref, published.s_window), data.up_code[iz, ip],
                               data.band_k[iz, ip], data.band_width[iz, ip],
                               None if down is None else down[iz, ip],
                               None if labels is None else labels[iz, ip],
                               share, data.refined[iz, ip])
        orb = None if ref is None else _orbit_evidence(orbits, iz, ip, s, inside, data)
        drifts = () if orb is None or data.up_period is None else cell_drifts(
            s[inside], np.where(ev.strict, data.up_period[iz, ip][inside], 0), orb, data.up_section[iz, ip][inside])
        rows.append(compare_cell(z, p, ref, s, published.s_window, layers, ev, orb, drifts))
    return rows


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(text.encode("utf-8"))
    return path


def write_layers_and_comparison(out: Path, study, data: CensusData, published: PublishedTable | None,
                                extra: tuple = (), orbits: OrbitInputs | None = None) -> tuple[list[Path], str]:
    """Write the layered tables and, with a published table, the comparison.

    ``extra``: further layers as (name, Table1, mask), after the census's (the stable-orbit layer);
    ``orbits``: the stored orbits the comparison's evidence names.
    Returns the paths written and the report page's HTML section for them.
    """
    tables = layer_tables(study, data) + list(extra)
    paths = [_write(out / "table1_layers.md", layers_markdown(tables)),
             _write(out / "table1_layers.csv", layers_csv(tables)),
             _write(out / "table1_layers.tex", layers_latex(tables)),
             _write(out / "table1_layers.json", layers_json(tables) + "\n")]
    rows = None
    if published is not None:
        rows = comparison(study, tables, data, published, orbits)
        md, doc = compare_markdown(rows, published, np.array(study.s)), compare_json(rows, published)
        if data.attractor_kind is not None:
            reach = reach_rows(study, data, published)
            md += reach_markdown(reach, grid_decimals(study.s))
            doc = json.dumps(json.loads(doc) | {"census_reach": reach_json(reach)}, indent=2, sort_keys=True)
        paths += [_write(out / "compare.md", md), _write(out / "compare.json", doc + "\n")]
    multi = None
    if data.n_attractors is not None:
        multi = multistability_rows(study, data, data.n_diverged)
        paths += [_write(out / "multistability.md", multistability_markdown(multi)),
                  _write(out / "multistability.json", multistability_json(multi) + "\n")]
    return paths, page_section(study, tables, rows, None if published is None else published.s_window) + \
        multistability_section(multi)


def _html_table(study, t: Table1) -> str:
    head = "".join(f"<th>p = {p:g}</th>" for p in study.p)
    body = "".join(f"<tr><th>{z:g}</th>" + "".join(f"<td>{html.escape(t.cell(i, j))}</td>"
                                                   for j in range(len(study.p))) + "</tr>"
                   for i, z in enumerate(study.zeta0))
    return f"<table><thead><tr><th>zeta0</th>{head}</tr></thead><tbody>{body}</tbody></table>\n"


def page_section(study, tables, rows, published_window: tuple[float, float] | None = None) -> str:
    """HTML: every layer of Table 1, then the comparison's summary over ``published_window`` (when there is one)."""
    d = grid_decimals(study.s)
    parts = ["<h2 id=\"layers\">Table 1 in layers</h2>\n"
             f"<p>Periodic ranges of s in {window_text(study.s_window, d)} by layer. "
             "Files: <a href=\"table1_layers.md\">md</a>, "
             "<a href=\"table1_layers.csv\">csv</a>, <a href=\"table1_layers.tex\">tex</a>, "
             "<a href=\"table1_layers.json\">json</a>.</p>\n"]
    parts += [f"<h3>{html.escape(name)}</h3>\n{_html_table(study, t)}" for name, t, _ in tables]
    if rows is not None:
        parts.append("<h2 id=\"comparison\">Comparison with the published Table 1</h2>\n<p>Jaccard index over grid "
                     f"points of s in {window_text(published_window, d)} "
                     "(<a href=\"compare.md\">compare.md</a>, <a href=\"compare.json\">compare.json</a>; "
                     "a report, not a target).</p>\n<table><thead><tr><th>layer</th><th>mean Jaccard</th>"
                     "<th>exact cells</th><th>readable cells</th></tr></thead><tbody>")
        for name, _, _ in tables:
            mean, exact, n = layer_summary(rows, name)
            parts.append(f"<tr><td>{html.escape(name)}</td><td>{mean:.3f}</td><td>{exact}</td><td>{n}</td></tr>")
        parts.append("</tbody></table>\n")
    return "".join(parts)


def multistability_section(rows) -> str:
    """HTML: the multistability counts per cell (empty without attractors)."""
    if rows is None:
        return ""
    cols = count_columns(rows)
    head = "".join(f"<th>{h}</th>" for h in ("zeta0", "p", "points", *(f"{c} attractors" for c in cols),
                                             "kinds where 2 or more", "most at a point", "with transients",
                                             "up &ne; down", "diverged starts"))
    body = "".join(f"<tr><td>{r.zeta0:g}</td><td>{r.p:g}</td><td>{r.points}</td>"
                   + "".join(f"<td>{r.by_count.get(str(c), 0)}</td>" for c in cols)
                   + f"<td>{html.escape('; '.join(f'{k}: {v}' for k, v in r.by_kinds.items()))}</td>"
                   f"<td>{r.max_attractors}</td><td>{r.with_transients}</td>"
                   f"<td>{'&ndash;' if r.up_down_differ is None else r.up_down_differ}</td>"
                   f"<td>{r.diverged_starts}</td></tr>" for r in rows)
    return ("<h2>Multistability per cell</h2>\n<p>Points per number of attractors (stable periodic orbits, tori, "
            "chaotic sets; transients counted apart) "
            "(<a href=\"multistability.md\">multistability.md</a>, <a href=\"multistability.json\">json</a>).</p>\n"
            f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>\n")


def census_cells(study) -> list[tuple[int, int]]:
    """(iz, ip) of every cell in the order of its up/down figure: the bifurcation cell first."""
    first = (study.zeta0.index(study.figures.bifurcation.zeta0), study.p.index(study.figures.bifurcation.p))
    return [first] + [(i, j) for i in range(len(study.zeta0)) for j in range(len(study.p)) if (i, j) != first]


def updown_entry(study, data: CensusData, iz: int, ip: int):
    """(figure, caption) of cell (iz, ip)'s up/down overlay; None without a downward sweep."""
    if data.down_section is None:
        return None
    z, p = study.zeta0[iz], study.p[ip]
    return (cf.updown_figure(np.array(study.s), data.up_section[iz, ip], data.down_section[iz, ip],
                             title=f"Run-up and coast-down, {param_title(zeta0=z, p=p)}"),
            f"Bifurcation diagrams of the upward (black) and downward (orange) sweeps; zeta0 = {z:g}, p = {p:g}.")


def multistability_entry(study, data: CensusData):
    """(figure, caption) of the multistability map; None without attractors."""
    if data.n_attractors is None:
        return None
    return (cf.multistability_figure(np.array(study.s), study.zeta0, study.p, data.n_attractors,
                                     data.attractor_share, data.kinds),
            "Multistability map: per cell, the share of the random starts reaching each attractor along s "
            "(stacked bars, one colour per kind of attractor, the same in every panel; a white line parts two "
            "attractors of one kind) and, below, the number of attractors (period-k orbits, tori and chaotic "
            "sets, not transients; one scale for every cell). An attractor reached only by the run-up or the "
            "coast-down has no share of the starts and is counted, not drawn.")


def census_figures(study, data: CensusData):
    """(figure, caption) of the census figures, drawn one at a time: for every cell with a downward
    sweep the up/down overlay (bifurcation cell first, :func:`census_cells`), then the multistability map."""
    entries = (updown_entry(study, data, iz, ip) for iz, ip in census_cells(study))
    yield from (m for m in entries if m is not None)
    last = multistability_entry(study, data)
    if last is not None:
        yield last
