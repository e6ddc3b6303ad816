"""Classification stage and the reproducible artefacts: Table 1, figures, labels, manifest, index.

Everything here reads the store (and writes the classification back to it);
nothing integrates except :func:`pipeline.detail.compute_details`, which ``run``
calls before this stage. The same store and software versions give the same
bytes: no timestamps, fixed figure metadata, sorted JSON.
"""

from __future__ import annotations

import csv
import hashlib
import html
import io
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import zarr

from rotorkernel import DIVERGED, STATE_VARS, STATUS_NAMES
from rotorkernel.classify import FLAG_MEANINGS, FLAG_VALUES, PERIODIC, classify_cell, label_text

from . import figures as fg
from .detail import check_details, detail_points, stored_detail
from .study import Study
from .table import grid_decimals, table1, table1_csv, table1_json, table1_latex, table1_markdown
from .versions import versions

#: Arrays the classification stage writes back to the store, with their meaning.
LABEL_ARRAYS = {
    "label": (np.int8, -1, "motion class (flag_values / flag_meanings)"),
    "period": (np.int16, 0, "period in revolutions (0 = not periodic)"),
    "creeping": (np.bool_, False, "periodic, still creeping towards its cycle"),
    "spread": (np.float64, np.nan, "attractor size used for the recurrence tolerance"),
    "recurrence": (np.float64, np.nan, "max k-step distance over the record / spread"),
}
FIGURES_DIR = "figures"


@dataclass(frozen=True)
class Labels:
    """Classification of every (zeta0, p, s) point, arrays (n_zeta0, n_p, n_s)."""

    code: np.ndarray
    period: np.ndarray
    creeping: np.ndarray
    spread: np.ndarray
    recurrence: np.ndarray

    def text(self, iz: int, ip: int, i_s: int) -> str:
        """Label of one point, e.g. ``period-2`` (``+creep`` when still creeping)."""
        t = label_text(int(self.code[iz, ip, i_s]), int(self.period[iz, ip, i_s]))
        return t + (" (creeping)" if self.creeping[iz, ip, i_s] else "")


def classify_store(group: zarr.Group, study: Study) -> Labels:
    """Classify every point from its section, status and Lyapunov exponent; write the labels back."""
    section = np.asarray(group["section"][...])
    status = np.asarray(group["status"][...])
    lyap = np.asarray(group["lyapunov"][...])
    nz, np_, ns = status.shape
    out = {k: np.full((nz, np_, ns), fill, dtype=dt) for k, (dt, fill, _) in LABEL_ARRAYS.items()}
    for iz in range(nz):
        for ip in range(np_):
            cell = classify_cell(section[iz, ip], lyap[iz, ip], status[iz, ip], study.classify)
            out["label"][iz, ip], out["period"][iz, ip] = cell.code, cell.period
            out["creeping"][iz, ip], out["spread"][iz, ip] = cell.creeping, cell.spread
            out["recurrence"][iz, ip] = cell.recurrence
    for name, (dt, fill, meaning) in LABEL_ARRAYS.items():
        attrs = {"long_name": meaning}
        if name == "label":
            attrs.update(flag_values=list(FLAG_VALUES), flag_meanings=" ".join(FLAG_MEANINGS),
                         classify_settings=asdict(study.classify))
        if name in group:
            del group[name]
        a = group.create_array(name, shape=(nz, np_, ns), chunks=(1, 1, ns), dtype=dt, fill_value=fill,
                               dimension_names=["zeta0", "p", "s"], attributes=attrs)
        a[...] = out[name]
    return Labels(out["label"], out["period"], out["creeping"], out["spread"], out["recurrence"])


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(text.encode("utf-8"))
    return path


def _labels_csv(study: Study, status: np.ndarray, lyap: np.ndarray, labels: Labels) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["zeta0", "p", "s", "status", "label", "period", "creeping", "lyapunov"])
    d = grid_decimals(np.array(study.s))
    for iz, z in enumerate(study.zeta0):
        for ip, p in enumerate(study.p):
            for i, s in enumerate(study.s):
                lam = lyap[iz, ip, i]
                w.writerow([f"{z:g}", f"{p:g}", f"{s:.{d}f}", STATUS_NAMES[int(status[iz, ip, i])],
                            label_text(int(labels.code[iz, ip, i]), int(labels.period[iz, ip, i])),
                            int(labels.period[iz, ip, i]), int(labels.creeping[iz, ip, i]),
                            "" if not np.isfinite(lam) else f"{lam:.6g}"])
    return buf.getvalue()


def diverged_note(study: Study, status: np.ndarray) -> str:
    """One line per cell listing its diverged s-points ("" if none): they break Table 1's intervals."""
    d = grid_decimals(np.array(study.s))
    lines = []
    for iz, z in enumerate(study.zeta0):
        for ip, p in enumerate(study.p):
            bad = [f"{study.s[i]:.{d}f}" for i in np.flatnonzero(status[iz, ip] == DIVERGED)]
            if bad:
                lines.append(f"zeta0 = {z:g}, p = {p:g}: s = {', '.join(bad)}")
    if not lines:
        return ""
    return ("Diverged points (eps left (0, 1), the oil-film model's domain; not periodic, so they end "
            "intervals):\n" + "\n".join(f"- {line}" for line in lines) + "\n")


@dataclass(frozen=True)
class FigureEntry:
    """One figure of the report: file stem and caption."""

    number: int
    stem: str
    caption: str


def write_figures(group: zarr.Group, study: Study, labels: Labels, out: Path) -> list[FigureEntry]:
    """Draw every figure (numbering as in the published study); returns them in order."""
    fdir = out / FIGURES_DIR
    s = np.array(study.s)
    section = np.asarray(group["section"][...])
    status = np.asarray(group["status"][...])
    entries: list[FigureEntry] = []
    number = 3

    def save(fig, caption: str) -> None:
        nonlocal number
        stem = f"fig{number:02d}"
        fg.save_figure(fig, fdir / stem)
        entries.append(FigureEntry(number, stem, caption))
        number += 1

    bz, bp = study.figures.bifurcation
    iz, ip = study.zeta0.index(bz), study.p.index(bp)
    save(fg.bifurcation_figure(s, section[iz, ip], status[iz, ip], ("x0", "y0", "x2", "y2"),
                               f"Bifurcation diagrams, {fg.param_title(zeta0=bz, p=bp)}"),
         f"Bifurcation diagrams x0(nT), y0(nT), x2(nT), y2(nT) against s; zeta0 = {bz:g}, p = {bp:g}.")
    spr = study.numerics.steps_per_rev
    pts = detail_points(study)
    for pt in (p for p in pts if p.kind == "orbit"):
        iz, ip, i_s = study.zeta0.index(pt.zeta0), study.p.index(pt.p), study.s.index(pt.s)
        label = labels.text(iz, ip, i_s)
        save(fg.detail_figure(stored_detail(group, study, pt), spr,
                              f"{fg.param_title(zeta0=pt.zeta0, p=pt.p, s=pt.s)}: {label}"),
             f"Rotor orbit, phase portraits, Poincaré map and spectra; zeta0 = {pt.zeta0:g}, p = {pt.p:g}, "
             f"s = {pt.s:g} ({label}).")
    for iz, z in enumerate(study.zeta0):
        save(fg.bifurcation_grid_figure(s, [section[iz, ip] for ip in range(len(study.p))],
                                        [status[iz, ip] for ip in range(len(study.p))], study.p, "y2",
                                        f"Bifurcation diagrams of $y_2$, {fg.param_title(zeta0=z)}"),
             f"Bifurcation diagrams of y2(nT) against s for each p; zeta0 = {z:g}.")
    for pt in (p for p in pts if p.kind == "forces"):
        iz, ip, i_s = study.zeta0.index(pt.zeta0), study.p.index(pt.p), study.s.index(pt.s)
        label = labels.text(iz, ip, i_s)
        save(fg.force_figure(stored_detail(group, study, pt),
                             f"{fg.param_title(zeta0=pt.zeta0, p=pt.p, s=pt.s)}: {label}"),
             f"Bearing transmitted force, journal orbit and rotor orbit; zeta0 = {pt.zeta0:g}, p = {pt.p:g}, "
             f"s = {pt.s:g} ({label}).")
    # a previous report may have had more figures: remove those (only once the new set is written)
    keep = {f"{e.stem}{ext}" for e in entries for ext in (".png", ".svg")}
    for stale in sorted(fdir.glob("fig*.*")):
        if stale.suffix in (".png", ".svg") and stale.name not in keep:
            stale.unlink()
    return entries


def _index_html(study: Study, note: str, tab, entries: list[FigureEntry]) -> str:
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
        + f"<h2>Figures</h2>\n{figs}</body></html>\n"
    )


def write_report(group: zarr.Group, study: Study, out: Path) -> Path:
    """Classify, then write every artefact into ``out``; returns the manifest's path."""
    out = Path(out)
    check_details(group, study)  # refuse before anything is rewritten
    labels = classify_store(group, study)
    status = np.asarray(group["status"][...])
    lyap = np.asarray(group["lyapunov"][...])
    tab = table1(np.array(study.s), np.array(study.zeta0), np.array(study.p),
                 labels.code == PERIODIC, study.s_window)
    note = diverged_note(study, status)
    paths = [
        _write(out / "table1.md", table1_markdown(tab) + (f"\n{note}" if note else "")),
        _write(out / "table1.csv", table1_csv(tab)),
        _write(out / "table1.tex", table1_latex(tab)),
        _write(out / "table1.json", table1_json(tab) + "\n"),
        _write(out / "labels.csv", _labels_csv(study, status, lyap, labels)),
    ]
    entries = write_figures(group, study, labels, out)
    for e in entries:
        paths += [out / FIGURES_DIR / f"{e.stem}.png", out / FIGURES_DIR / f"{e.stem}.svg"]
    paths.append(_write(out / "index.html", _index_html(study, note, tab, entries)))
    manifest = {
        "study": study.name,
        "identity_hash": study.identity_hash(),
        "study_definition": study.canonical(),
        "versions": versions(),
        "state_vars": list(STATE_VARS),
        "artefacts": {p.relative_to(out).as_posix(): _sha256(p) for p in sorted(paths)},
    }
    return _write(out / "manifest.json", json.dumps(manifest, indent=2, sort_keys=True) + "\n")


def verify_manifest(out: Path) -> list[str]:
    """Artefacts whose SHA-256 no longer matches the manifest (empty when all verify)."""
    out = Path(out)
    manifest = json.loads((out / "manifest.json").read_text())
    return [name for name, digest in manifest["artefacts"].items()
            if not (out / name).is_file() or _sha256(out / name) != digest]
