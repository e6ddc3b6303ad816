"""Report stage: determinism, manifest checksums, `rotorpipe report` == `run`, diverged points shown."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from pipeline.report.manifest import verify_manifest
from pipeline.commands.run import RunOptions, run_study
from pipeline.study.study import load_study, study_from_data

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "jobs" / "smoke.yaml"
ROTORPIPE = str(Path(sys.executable).parent / "rotorpipe")


def _artefacts(out: Path) -> dict[str, bytes]:
    return {p.relative_to(out).as_posix(): p.read_bytes()
            for p in sorted(out.rglob("*")) if p.is_file() and "store.zarr" not in p.parts and p.name[0] != "."}


def test_manifest_lists_every_artefact_and_verifies(smoke_run):
    manifest = json.loads((smoke_run / "manifest.json").read_text())
    files = set(_artefacts(smoke_run)) - {"manifest.json"}
    assert set(manifest["artefacts"]) == files
    assert {"table1.md", "table1.csv", "table1.tex", "table1.json", "index.html", "figures/fig03.png",
            "figures/fig03.svg"} <= files
    assert verify_manifest(smoke_run) == []
    assert manifest["identity_hash"] == load_study(SMOKE).identity_hash()
    assert {"rotorpipe", "numpy", "numba", "dask", "zarr", "matplotlib"} <= set(manifest["versions"])


def test_manifest_detects_a_changed_artefact(smoke_run, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(smoke_run, copy, ignore=shutil.ignore_patterns("store.zarr"))
    (copy / "table1.csv").write_text("tampered\n")
    assert verify_manifest(copy) == ["table1.csv"]


def test_report_command_reproduces_run_artefacts_byte_for_byte(smoke_run, tmp_path):
    copy = tmp_path / "again"
    shutil.copytree(smoke_run, copy)
    before = _artefacts(copy)
    for f in before:
        (copy / f).unlink()
    res = subprocess.run([ROTORPIPE, "report", str(copy)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert _artefacts(copy) == before


def test_figure_set_follows_the_study(smoke_run):
    study = load_study(SMOKE)
    n_detail = len(study.figures.detail.s)
    expected = 1 + n_detail + len(study.zeta0) + len(study.p)
    pngs = sorted((smoke_run / "figures").glob("fig*.png"))
    assert [p.stem for p in pngs] == [f"fig{k:02d}" for k in range(3, 3 + expected)]
    index = (smoke_run / "index.html").read_text()
    for p in pngs:
        assert f'src="figures/{p.name}"' in index
    assert "http://" not in index and "https://" not in index  # readable offline


def test_table1_json_matches_labels(smoke_run):
    tab = json.loads((smoke_run / "table1.json").read_text())
    study = load_study(SMOKE)
    assert tab["s_window"] == list(study.s_window)
    assert [(r["zeta0"], r["p"]) for r in tab["rows"]] == [(z, p) for z in study.zeta0 for p in study.p]
    ds = xr.open_zarr(smoke_run / "store.zarr", consolidated=False)
    lo, hi = study.s_window
    for row in tab["rows"]:
        periodic = ds.label.sel(zeta0=row["zeta0"], p=row["p"]).values == 1
        s = ds.s.values
        inside = [(a, b) for a, b in row["intervals"]]
        covered = np.zeros(s.size, bool)
        for a, b in inside:
            covered |= (s >= a - 1e-9) & (s <= b + 1e-9)
        window = (s >= lo - 1e-9) & (s <= hi + 1e-9)
        assert np.array_equal(covered, periodic & window)


def test_diverged_points_are_recorded_shown_and_the_study_goes_on(tmp_path):
    data = yaml.safe_load(SMOKE.read_text())
    data.update(name="diverging", model={"b": 1e5}, segment_points=2,
                grid={"zeta0": [0.05], "p": [1], "s": [0.05, 0.1, 1.0, 1.1, 1.2]},
                # capped at 2400 steps, s = 1.0 to 1.2 still diverge (the default cap rescues every point)
                numerics={"steps_per_rev": 600, "transient_revs": 5, "record_revs": 4, "max_steps_per_rev": 2400},
                report={"s_window": [0.05, 1.2]},
                figures={"bifurcation": {"zeta0": 0.05, "p": 1}, "detail": {"zeta0": 0.05, "p": 1, "s": [1.0]},
                         "forces": {"zeta0": 0.05, "s": 0.1}, "detail_revs": 1})
    study = study_from_data(data)
    out = tmp_path / "div"
    summary = run_study(study, RunOptions(out, workers=1))
    assert summary.diverged >= 1
    ds = xr.open_zarr(out / "store.zarr", consolidated=False)
    status = ds.status.values[0, 0]
    assert status[0] == 0 and 1 in status
    assert np.all(np.isnan(ds.section.values[0, 0][status == 1]))
    rows = list(csv.DictReader((out / "labels.csv").open()))
    assert [r["label"] for r in rows if r["status"] == "diverged"] == ["diverged"] * int(np.sum(status == 1))
    assert "diverged" in (out / "figures" / "fig03.svg").read_text()
    assert "diverged" in (out / "figures" / "fig04.svg").read_text()  # the detail point diverged
    i = int(np.flatnonzero(status == 1)[0])
    assert status[i + 1] in (1, 3)  # the next point goes on from the diverged point's start state
    assert ds.steps_per_rev.values[0, 0, i] == 2400 and ds.refined.values[0, 0, i]
    note = (out / "table1.md").read_text()
    assert "Diverged points" in note and "2400 per revolution" in note
    assert "Diverged points" in (out / "index.html").read_text()


def test_lyapunov_switched_off_gives_nonperiodic_not_quasi_or_chaotic(tmp_path):
    data = yaml.safe_load(SMOKE.read_text())
    data.update(name="nolyap", grid={"zeta0": [0.05], "p": [3], "s": [0.5, 1.4, 1.7, 2.0]},
                numerics={"steps_per_rev": 600, "transient_revs": 30, "record_revs": 24, "lyapunov": False},
                report={"s_window": [0.5, 2.0]},
                figures={"bifurcation": {"zeta0": 0.05, "p": 3}, "detail": {"zeta0": 0.05, "p": 3, "s": [2.0]},
                         "forces": {"zeta0": 0.05, "s": 2.0}, "detail_revs": 1})
    out = tmp_path / "nolyap"
    run_study(study_from_data(data), RunOptions(out, workers=1))
    ds = xr.open_zarr(out / "store.zarr", consolidated=False)
    assert np.all(np.isnan(ds.lyapunov.values))
    labels = [r["label"] for r in csv.DictReader((out / "labels.csv").open())]
    assert "nonperiodic" in labels
    assert not {"quasi-periodic", "chaotic", "undetermined"} & set(labels)


def test_rerun_with_other_figure_settings_updates_the_report(smoke_run, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(smoke_run, copy)
    data = yaml.safe_load(SMOKE.read_text())
    data["figures"]["detail"]["s"] = [0.5]  # one detail figure fewer: the numbering shifts by one
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump(data))
    res = subprocess.run([ROTORPIPE, "run", str(changed), "--out", str(copy)], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert "already stored" in res.stdout
    n_before = len(list((smoke_run / "figures").glob("fig*.png")))
    assert len(list((copy / "figures").glob("fig*.png"))) == n_before - 1  # no stale figure left
    assert verify_manifest(copy) == []
    again = subprocess.run([ROTORPIPE, "report", str(copy)], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr  # the store records the settings it was last run with
    assert len(list((copy / "figures").glob("fig*.png"))) == n_before - 1


def _tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_refused_report_study_leaves_store_and_artefacts_untouched(smoke_run, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(smoke_run, copy)
    before = _tree(copy)
    data = yaml.safe_load(SMOKE.read_text())
    data["figures"]["detail"]["s"] = [0.5, 2.3, 4.4]  # a detail point the run never integrated
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(data))
    res = subprocess.run([ROTORPIPE, "report", str(copy), "--study", str(other)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 2, res.stderr
    assert "detail trajectories do not match" in " ".join(res.stderr.split())
    assert _tree(copy) == before


def test_report_is_refused_while_a_run_holds_the_output(smoke_run, tmp_path):
    from pipeline.store.lock import output_lock

    copy = tmp_path / "copy"
    shutil.copytree(smoke_run, copy)
    before = _tree(copy)
    with output_lock(copy):
        res = subprocess.run([ROTORPIPE, "report", str(copy)], capture_output=True, text=True, timeout=300)
        after = {k: v for k, v in _tree(copy).items() if k != ".rotorpipe.lock"}
    assert res.returncode == 2 and "in use by another rotorpipe run" in " ".join(res.stderr.split())
    assert after == before


def test_report_checks_the_identity_only_under_the_lock(smoke_run, tmp_path):
    """The identity check runs under the output lock: while a run holds it, even a study of
    another computation is refused as "in use", never judged against a store about to be replaced."""
    from pipeline.store.lock import output_lock

    copy = tmp_path / "copy"
    shutil.copytree(smoke_run, copy)
    data = yaml.safe_load(SMOKE.read_text())
    data["numerics"]["record_revs"] = 25  # another computation
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(data))
    with output_lock(copy):
        res = subprocess.run([ROTORPIPE, "report", str(copy), "--study", str(other)], capture_output=True,
                             text=True, timeout=300)
    message = " ".join(res.stderr.split())
    assert res.returncode == 2 and "in use by another rotorpipe run" in message, message
    res = subprocess.run([ROTORPIPE, "report", str(copy), "--study", str(other)], capture_output=True,
                         text=True, timeout=300)
    message = " ".join(res.stderr.split())
    assert res.returncode == 2 and "was made for a different study" in message and "record_revs" in message


def _periods(labels_csv: Path) -> list[int]:
    with labels_csv.open(newline="") as f:
        return [int(row["period"]) for row in csv.DictReader(f)]


def test_report_applies_the_study_classify_settings(smoke_run, tmp_path):
    """A study's classify section reaches the labels: with k_max = 1 no point is period-2 or more."""
    copy = tmp_path / "copy"
    shutil.copytree(smoke_run, copy)
    assert max(_periods(copy / "labels.csv")) >= 2, "the smoke run needs a period >= 2 point for this test"
    data = yaml.safe_load(SMOKE.read_text())
    data["classify"] = {"k_max": 1}
    other = tmp_path / "k1.yaml"
    other.write_text(yaml.safe_dump(data))
    res = subprocess.run([ROTORPIPE, "report", str(copy), "--study", str(other)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    before, after = _periods(smoke_run / "labels.csv"), _periods(copy / "labels.csv")
    assert max(after) <= 1, after
    assert all(b == 1 for a, b in zip(before, after) if a == 1)  # period-1 points keep their label
