"""The census through the rotorpipe command: run, report artefacts, cell --json; identity without a census."""

from __future__ import annotations

import json

import pytest
import yaml
import zarr

from pipeline.census_store import GROUP
from pipeline.study import load_study, study_from_data
from tests.pipeline.conftest import REPO, describe, run_cli, study_data, write_study
from tests.pipeline.test_census import CENSUS_YAML, DATA

PUBLISHED = REPO / "jobs" / "paper-table1.json"


def test_a_study_without_census_keeps_its_identity():
    """jobs/paper-census.yaml without its census section hashes as jobs/paper.yaml: only the census adds."""
    study = load_study(REPO / "jobs" / "paper.yaml")
    assert study.census is None and "census" not in study.identity()
    data = yaml.safe_load((REPO / "jobs" / "paper-census.yaml").read_text())
    census = study_from_data(data, base=REPO / "jobs")
    del data["census"]
    without = study_from_data(data, base=REPO / "jobs")
    assert without.identity_hash() == study.identity_hash()
    assert census.identity()["census"]["ensemble"] == {"size": 16, "seed": 1}
    assert census.identity_hash() != study.identity_hash()
    assert {k: v for k, v in census.identity().items() if k != "census"} == study.identity()


@pytest.fixture(scope="module")
def census_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("census-cli")
    data = study_data(DATA, name="census-cli", report={"s_window": [2.9, 3.1], "published": str(PUBLISHED)},
                      census=CENSUS_YAML, segment_points=2)
    yml = write_study(root / "census.yaml", data)
    proc = run_cli("run", yml, "--out", root / "out", "--workers", "2", cwd=root, timeout=900)
    assert proc.returncode == 0, describe(proc)
    return root, yml, proc


def test_run_writes_the_census_and_its_report(census_run):
    root, _, proc = census_run
    out = root / "out"
    assert "census: 4 downward and 4 ensemble tasks" in " ".join(proc.stdout.split())
    g = zarr.open_group(str(out / "store.zarr"), mode="r")
    assert GROUP in g and int(g[GROUP]["ensemble_done"][...].min()) == 1
    manifest = json.loads((out / "manifest.json").read_text())
    for name in ("table1_layers.md", "table1_layers.csv", "table1_layers.tex", "table1_layers.json",
                 "compare.md", "compare.json"):
        assert name in manifest["artefacts"], name
    layers = json.loads((out / "table1_layers.json").read_text())
    assert [t["layer"] for t in layers["tables"]][0] == "upward, strict"
    page = (out / "index.html").read_text()
    assert "Table 1 in layers" in page and "Comparison with the published Table 1" in page
    figures = page.split('<h2 id="figures">Figures')[1]
    assert figures.count("upward (black) and downward (orange)") == 2 and "Multistability map" in figures


def test_cell_json_lists_the_attractors(census_run):
    root, yml, _ = census_run
    proc = run_cli("cell", yml, "--zeta0", "0.05", "--p", "2", "--s", "3.0", "--store", root / "out", "--json",
                   "--plot", root / "plots", cwd=root, timeout=600)
    assert proc.returncode == 0, describe(proc)
    (point,) = json.loads(proc.stdout)
    assert point["bitwise"] is True
    atts = point["attractors"]
    assert atts and {"label", "period", "share", "reached_by", "lyapunov", "size"} <= set(atts[0])
    assert "up" in atts[0]["reached_by"]
    assert sorted(p.name for p in (root / "plots").glob("*_attractors.*")) == [
        "cell_z0.05_p2_s3_attractors.png", "cell_z0.05_p2_s3_attractors.svg"]
