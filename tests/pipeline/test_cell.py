"""`rotorpipe cell`: bitwise reruns of stored points, JSON output, off-grid errors, plots."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import zarr

from pipeline.study.study import load_study
from rotorkernel.classify import label_text

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "jobs" / "smoke.yaml"
ROTORPIPE = str(Path(sys.executable).parent / "rotorpipe")


def cell(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([ROTORPIPE, "cell", str(SMOKE), *args], capture_output=True, text=True, timeout=300)


def test_rerun_from_store_is_bitwise_and_agrees_with_store(smoke_run):
    res = cell("--zeta0", "0.05", "--p", "3", "--store", str(smoke_run), "--json")
    assert res.returncode == 0, res.stderr
    points = json.loads(res.stdout)
    g = zarr.open_group(str(smoke_run / "store.zarr"), mode="r")
    study = load_study(SMOKE)
    assert [pt["s"] for pt in points] == list(study.s)
    ip = study.p.index(3.0)
    lyap, label, period = g["lyapunov"][0, ip], g["label"][0, ip], g["period"][0, ip]
    band_k = g["band_k"][0, ip]
    for i, pt in enumerate(points):
        assert pt["bitwise"] is True
        assert pt["lyapunov"] == float(lyap[i])  # exactly: the same computation
        # the report stage's label, k-band included (a k-band record is quasi-periodic in label)
        expected = f"{band_k[i]}-band quasi-periodic" if band_k[i] else label_text(int(label[i]), int(period[i]))
        assert pt["label"] == expected
        sec = g["section"][0, ip, i]
        assert pt["eps_min"] == float(np.min(sec[:, 8])) and pt["eps_max"] == float(np.max(sec[:, 8]))
        assert pt["steps_per_rev"] == int(g["steps_per_rev"][0, ip, i])
        assert pt["error_estimate"] == float(g["error_estimate"][0, ip, i])
        assert pt["refined"] is bool(g["refined"][0, ip, i])


def test_without_store_continuation_reproduces_the_distributed_run(smoke_run):
    res = cell("--zeta0", "0.05", "--p", "1", "--s-range", "2.0", "2.6", "--json")
    assert res.returncode == 0, res.stderr
    points = json.loads(res.stdout)
    g = zarr.open_group(str(smoke_run / "store.zarr"), mode="r")
    s = list(g["s"][:])
    for pt in points:
        assert pt["bitwise"] is None
        i = s.index(pt["s"])
        assert pt["lyapunov"] == float(g["lyapunov"][0, 0, i])


def test_tampered_store_is_not_reported_bitwise(smoke_run, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(smoke_run, copy)
    g = zarr.open_group(str(copy / "store.zarr"), mode="r+")
    sec = g["section"][0, 0, 3]
    sec[5, 4] = np.nextafter(sec[5, 4], np.inf)  # one ULP in one number
    g["section"][0, 0, 3] = sec
    res = cell("--zeta0", "0.05", "--p", "1", "--s-range", "1.1", "1.7", "--store", str(copy), "--json")
    assert res.returncode == 0, res.stderr
    assert [pt["bitwise"] for pt in json.loads(res.stdout)] == [True, False, True]  # s = 1.4 tampered


@pytest.mark.parametrize(
    ("args", "field", "nearest"),
    [
        (["--zeta0", "0.06", "--p", "3"], "--zeta0 0.06", "0.05"),
        (["--zeta0", "0.05", "--p", "2"], "--p 2", "1, 3"),
        (["--zeta0", "0.05", "--p", "3", "--s", "2.35"], "--s 2.35", "2, 2.3, 2.6"),
        (["--zeta0", "0.05", "--p", "3", "--s-range", "0.5", "9"], "--s-range 9", "4.1, 4.4, 4.7"),
    ],
    ids=["zeta0", "p", "s", "s-range"],
)
def test_off_grid_values_exit_2_with_nearest(args, field, nearest):
    res = cell(*args)
    assert res.returncode == 2
    assert field in res.stderr and f"nearest: {nearest}" in res.stderr
    assert "Traceback" not in res.stderr + res.stdout
    assert len(res.stderr.strip().splitlines()) == 1


def test_plot_writes_detail_and_force_figures(tmp_path, smoke_run):
    res = cell("--zeta0", "0.05", "--p", "3", "--s", "2.3", "--store", str(smoke_run), "--plot", str(tmp_path))
    assert res.returncode == 0, res.stderr
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == [f"cell_z0.05_p3_s2.3_{k}.{e}" for k in ("detail", "forces") for e in ("png", "svg")]
    for f in tmp_path.iterdir():
        assert f.stat().st_size > 10_000
    assert (tmp_path / "cell_z0.05_p3_s2.3_detail.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_override_says_it_no_longer_matches_the_store(smoke_run):
    res = cell("--zeta0", "0.05", "--p", "3", "--s", "2.3", "--store", str(smoke_run), "--transient-revs", "5", "--json")
    assert res.returncode == 0, res.stderr
    assert "no longer match the store" in res.stderr
    assert json.loads(res.stdout)[0]["bitwise"] is None


def test_steps_per_rev_override_uses_that_step_and_is_not_compared(smoke_run):
    """--steps-per-rev 1200 integrates at 1200 (the error estimate of a smooth point shrinks) and says so."""
    base = cell("--zeta0", "0.05", "--p", "3", "--s", "0.5", "--store", str(smoke_run), "--json")
    res = cell("--zeta0", "0.05", "--p", "3", "--s", "0.5", "--store", str(smoke_run), "--steps-per-rev", "1200",
               "--json")
    assert base.returncode == 0 and res.returncode == 0, res.stderr
    assert "steps_per_rev = 1200 overrides the study" in res.stderr
    before, after = json.loads(base.stdout)[0], json.loads(res.stdout)[0]
    assert before["steps_per_rev"] == 600 and after["steps_per_rev"] == 1200 and after["refined"] is False
    assert after["bitwise"] is None
    assert after["error_estimate"] < before["error_estimate"] / 4  # RK4: ~16x smaller per halving of the step


def test_table_output_lists_every_requested_point(smoke_run):
    res = cell("--zeta0", "0.05", "--p", "3", "--s-range", "2.3", "2.9", "--store", str(smoke_run))
    assert res.returncode == 0, res.stderr
    text = res.stdout
    for column in ("status", "label", "period", "lambda", "spread", "eps range", "steps/rev", "error", "bitwise"):
        assert column in text
    rows = [line for line in text.splitlines() if line.strip("│ ").startswith(("2.3 ", "2.6 ", "2.9 "))]
    assert len(rows) == 3 and all("yes" in r for r in rows), text


def test_refused_request_leaves_no_plot_directory(tmp_path):
    plot = tmp_path / "a" / "b"
    res = cell("--zeta0", "0.06", "--p", "3", "--plot", str(plot))
    assert res.returncode == 2
    assert not (tmp_path / "a").exists()


def test_override_still_refuses_a_store_of_another_grid(smoke_run, tmp_path):
    """--transient-revs must not skip the identity check: the store's indices are another grid's."""
    import yaml

    data = yaml.safe_load(SMOKE.read_text())
    data["grid"]["p"] = [3, 1]  # the same points in another order: index 0 is another cell
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(data))
    res = subprocess.run([ROTORPIPE, "cell", str(other), "--zeta0", "0.05", "--p", "3", "--s", "2.3",
                          "--store", str(smoke_run), "--transient-revs", "5", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2, res.stdout + res.stderr
    message = " ".join(res.stderr.split())
    assert "was made for a different study" in message and "grid.p" in message
    assert res.stdout.strip() == ""


@pytest.mark.parametrize(
    ("args", "expect"),
    [
        (("--s", "2.3", "--s-range", "2.0", "2.6"), "--s and --s-range were both given"),
        (("--s-range", "2.6", "2.0"), "--s-range 2.6 2: the first value must be <= the second"),
    ],
    ids=["s-and-s-range", "reversed-s-range"],
)
def test_contradictory_point_selection_is_refused(args, expect, tmp_path):
    res = subprocess.run([ROTORPIPE, "cell", str(SMOKE), "--zeta0", "0.05", "--p", "3", *args,
                          "--plot", str(tmp_path / "plots")], capture_output=True, text=True, timeout=300)
    assert res.returncode == 2, res.stdout + res.stderr
    assert expect in " ".join(res.stderr.split()) and "Traceback" not in res.stderr
    assert res.stdout == "" and not (tmp_path / "plots").exists()  # nothing computed, nothing left behind
