"""The census through the rotorpipe command: run, report artefacts, cell --json; identity without a census."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
import zarr

from pipeline.store.census import GROUP
from pipeline.study.study import load_study, study_from_data
from tests.pipeline.conftest import REPO, describe, run_cli, study_data, write_study
from tests.pipeline.test_census import CENSUS_YAML, DATA

PUBLISHED = REPO / "jobs" / "paper-table1.json"


def test_a_study_without_census_keeps_its_identity():
    """jobs/paper-census.yaml without its census section hashes as jobs/paper.yaml without its orbits
    section: the census adds, and the paper's orbits are not part of the census study."""
    study = load_study(REPO / "jobs" / "paper.yaml")
    assert study.census is None and "census" not in study.identity() and study.orbits is not None
    study = study.model_copy(update={"orbits": None})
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
                 "compare.md", "compare.json", "multistability.md", "multistability.json"):
        assert name in manifest["artefacts"], name
    multi = json.loads((out / "multistability.json").read_text())["cells"]
    n = np.asarray(g[GROUP]["n_attractors"][...])
    assert [c["points"] for c in multi] == [int(np.sum(n[0, j] >= 0)) for j in range(n.shape[1])]
    assert [sum(c["by_count"].values()) for c in multi] == [c["points"] for c in multi]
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
    assert atts and set(atts[0]) == {"kind", "label", "period", "size", "share", "share_interval", "reached_by",
                                     "multipliers", "rotation_number"}
    assert "up" in atts[0]["reached_by"]
    assert sorted(p.name for p in (root / "plots").glob("*_attractors.*")) == [
        "cell_z0.05_p2_s3_attractors.png", "cell_z0.05_p2_s3_attractors.svg"]


def test_damaged_census_chunks_are_named_and_recomputed_by_run(census_run, tmp_path):
    """A deleted ensemble chunk and a flipped byte in a downward chunk: ``verify`` names both, ``run``
    withdraws exactly those census segments and writes the same bytes again."""
    import shutil

    from tests.pipeline.conftest import flat, tree_digest
    from tests.pipeline.test_integrity_cli import SEED, _chunk, _flip

    root, yml, _ = census_run
    out = tmp_path / "out"
    shutil.copytree(root / "out", out)
    store = out / "store.zarr"
    reference = tree_digest(root / "out" / "store.zarr" / GROUP)
    deleted = _chunk(store, f"{GROUP}/attractor_section", (0, 1, 1))
    deleted.unlink()
    flipped = _chunk(store, f"{GROUP}/down_section", (0, 0, 0))
    _flip(flipped, np.random.default_rng(SEED))

    verify = run_cli("verify", out)
    text = flat(verify.stdout)
    assert verify.returncode != 0, describe(verify)
    assert f"{deleted.relative_to(store).as_posix()} (zeta0 = 0.05, p = 3, segment 1): missing" in text, text
    assert f"{flipped.relative_to(store).as_posix()} (zeta0 = 0.05, p = 2, segment 0): checksum mismatch" in text, text

    run = run_cli("run", yml, "--out", out, "--workers", "2", cwd=root, timeout=900)
    text = flat(run.stdout + run.stderr)
    assert run.returncode == 0, describe(run)
    assert "no segment to recompute" in text and "recomputing 2 census segments" in text, text
    assert "census: 1 downward and 1 ensemble tasks" in text, text
    timing = "ensemble_seconds/"
    assert {k: v for k, v in tree_digest(store / GROUP).items() if not k.startswith(timing)} == \
        {k: v for k, v in reference.items() if not k.startswith(timing)}
    again = run_cli("verify", out)
    assert again.returncode == 0 and "none damaged" in flat(again.stdout), describe(again)
