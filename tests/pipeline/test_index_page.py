"""The report page: provenance from the store (not the clock), model and numerics, an earlier audit shown."""

from __future__ import annotations

import csv
import json
import shutil

import zarr

from pipeline.stages.audit import audit_paths
from pipeline.report.manifest import verify_manifest
from pipeline.report.write import report_study
from pipeline.store.layout import store_path
from pipeline.store.meta import creation_time
from pipeline.study.study import load_study
from pipeline.versions import versions

from tests.pipeline.conftest import SMOKE


def test_page_shows_the_store_creation_time_versions_model_and_numerics(smoke_run):
    page = (smoke_run / "index.html").read_text(encoding="utf-8")
    attrs = zarr.open_group(str(store_path(smoke_run)), mode="r").attrs.asdict()
    created = creation_time(attrs)
    assert created is not None and created[:4].isdigit() and created.endswith("Z")
    assert f"on {created}" in page
    assert f"report written by rotorpipe {versions()['rotorpipe']}" in page
    study = load_study(SMOKE)
    for obj in (study.model, study.numerics):
        for name in type(obj).model_fields:
            assert f"<tr><th>{name}</th><td>{getattr(obj, name)}</td>" in page, name
    assert page.index('<nav id="contents">') < page.index('<h2 id="table1">')


def test_creation_time_reads_only_a_cf_history():
    assert creation_time({"history": "2026-01-02T03:04:05Z created by rotorpipe 0.1.0 (rotorpipe run)"}) \
        == "2026-01-02T03:04:05Z"
    assert creation_time({}) is None
    assert creation_time({"history": "yesterday created by rotorpipe"}) is None


def _labels(out) -> list[dict[str, str]]:
    with open(out / "labels.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _write_audit(out, points) -> None:
    js, md = audit_paths(out)
    js.write_text(json.dumps({"points": points, "agreement": None}), encoding="utf-8")
    md.write_text("# audit\n", encoding="utf-8")


def test_an_earlier_audit_is_shown_listed_and_marked_stale_when_labels_moved(smoke_run, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(smoke_run, copy)
    row = next(r for r in _labels(copy) if r["status"] == "ok" and r["label"].startswith("period-"))
    point = {"zeta0": float(row["zeta0"]), "p": float(row["p"]), "s": float(row["s"]),
             "label": row["label"], "label_fine_step": row["label"], "label_long_transient": "chaotic"}
    _write_audit(copy, [point])
    report_study(copy)
    page = (copy / "index.html").read_text(encoding="utf-8")
    assert '<h2 id="audit">' in page and "1 moved" in page and "Stale" not in page
    listed = json.loads((copy / "manifest.json").read_text())
    assert "audit.json" in json.dumps(listed) and verify_manifest(copy) == []

    _write_audit(copy, [dict(point, label="period-7")])
    report_study(copy)
    assert "<strong>Stale:</strong>" in (copy / "index.html").read_text(encoding="utf-8")
