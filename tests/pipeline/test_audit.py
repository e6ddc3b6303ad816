"""`rotorpipe audit`: the boundary points of the smoke store recomputed at a doubled step and transient."""

from __future__ import annotations

import csv
import json
import re
import shutil

import numpy as np
import yaml

from conftest import SMOKE, describe, run_cli
from pipeline.stages.audit import boundary_points
from pipeline.report.write import report_study
from pipeline.study.study import study_from_data
from rotorkernel.status import NOT_RUN, OK


def test_boundary_points_are_both_sides_of_every_label_or_period_change():
    code = np.array([2, 2, 2, 3, 3, 4, 4])
    period = np.array([1, 1, 2, 0, 0, 0, 0])
    status = np.array([OK] * 6 + [NOT_RUN])
    # 1|2: period changes; 2|3: label changes; 4|5: label changes; 5|6: not run, no boundary
    assert boundary_points(code, period, status) == [1, 2, 3, 4, 5]
    assert boundary_points(np.zeros(4, int), np.zeros(4, int), np.zeros(4, int)) == []


def _strict(label: str) -> str:
    """labels.csv's label without the k-band refinement: the audit judges the strict labels."""
    return "quasi-periodic" if re.fullmatch(r"\d+-band quasi-periodic", label) else label


def _label_changes(rows: list[dict]) -> set[tuple[str, str, str]]:
    """(zeta0, p, s) of every labels.csv row next to a different (strict) label in its cell."""
    out = set()
    for a, b in zip(rows, rows[1:]):
        if (a["zeta0"], a["p"]) == (b["zeta0"], b["p"]) and _strict(a["label"]) != _strict(b["label"]):
            out |= {(a["zeta0"], a["p"], a["s"]), (b["zeta0"], b["p"], b["s"])}
    return out


def test_audit_of_the_smoke_store(smoke_run, tmp_path):
    out = tmp_path / "smoke"
    shutil.copytree(smoke_run, out)  # the shared run stays untouched
    res = run_cli("audit", SMOKE, "--store", out, "--workers", "2")
    assert res.returncode == 0, describe(res)
    data = json.loads((out / "audit.json").read_text())
    assert set(data) == {"points", "agreement"}
    keys = {"zeta0", "p", "s", "label", "label_fine_step", "label_long_transient", "agree"}
    assert data["points"] and all(set(pt) == keys for pt in data["points"])
    assert 0.0 <= data["agreement"] <= 1.0
    agree = [pt["label"] == pt["label_fine_step"] == pt["label_long_transient"] for pt in data["points"]]
    assert [pt["agree"] for pt in data["points"]] == agree
    assert data["agreement"] == sum(agree) / len(agree)
    rows = list(csv.DictReader((out / "labels.csv").open()))
    want = _label_changes(rows)
    got = {(f"{pt['zeta0']:g}", f"{pt['p']:g}", f"{pt['s']:.1f}") for pt in data["points"]}
    assert got == want and len(got) == len(data["points"])
    stored = {(r["zeta0"], r["p"], r["s"]): _strict(r["label"]) for r in rows}
    assert all(stored[(f"{pt['zeta0']:g}", f"{pt['p']:g}", f"{pt['s']:.1f}")] == pt["label"] for pt in data["points"])
    md = (out / "audit.md").read_text()
    for pt in data["points"]:
        assert (f"| {pt['s']:g} | {pt['label']} |" in md) is (not pt["agree"])  # every moved boundary named
    assert f"agreement {data['agreement']:.3f}" in res.stdout


def test_report_runs_the_audit_when_the_study_asks(smoke_run, tmp_path):
    out = tmp_path / "smoke"
    shutil.copytree(smoke_run, out)
    data = yaml.safe_load(SMOKE.read_text())
    data["report"] = {**data["report"], "audit": True}
    data["execution"] = {"workers": 2}
    manifest = report_study(out, study_from_data(data))
    page = (out / "index.html").read_text()
    assert 'href="audit.json"' in page and 'href="audit.md"' in page and "Convergence audit" in page
    artefacts = json.loads(manifest.read_text())["artefacts"]
    assert {"audit.json", "audit.md"} <= set(artefacts)
    assert 0.0 <= json.loads((out / "audit.json").read_text())["agreement"] <= 1.0
