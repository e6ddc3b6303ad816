"""``rotorpipe run`` end to end on jobs/smoke.yaml, in a subprocess: store layout, rerun, foreign stores."""

from __future__ import annotations

import shutil
from importlib.metadata import version

import numpy as np
import pytest
import xarray as xr
import yaml
import zarr

from conftest import (COMPARED_ARRAYS, SMOKE, describe, flat, read_arrays, run_cli, tree_digest,
                      write_study)
from pipeline.store.lock import LOCK_NAME
from pipeline.study.study import load_study, study_from_data
from rotorkernel import DIVERGED, NOT_RUN, OK, RESTARTED, STATE_VARS

#: The sweep's part of the store: what a rerun must leave untouched, byte for byte.
SWEEP_PARTS = ("section", "final_state", "start_state", "status", "lyapunov", "done", "kernel_seconds",
               "zeta0", "p", "s", "revolution", "var", "segment", "segment_start", "zarr.json")


def sweep_digest(store) -> dict[str, str]:
    return {k: v for k, v in tree_digest(store).items() if k.split("/")[0] in SWEEP_PARTS}


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """jobs/smoke.yaml run once by the CLI into a fresh output directory."""
    out = tmp_path_factory.mktemp("smoke") / "out"
    proc = run_cli("run", SMOKE, "--out", out)
    assert proc.returncode == 0, describe(proc)
    return out, proc


def test_smoke_store_layout(smoke_run):
    out, proc = smoke_run
    study = load_study(SMOKE)
    n_seg = -(-len(study.s) // study.segment_points)
    assert f"computed {2 * n_seg} segments (0 already stored)" in flat(proc.stdout), describe(proc)
    assert "Traceback" not in proc.stderr
    assert not (out / LOCK_NAME).exists(), "the run left its lock behind"
    for name in ("table1.md", "table1.csv", "table1.json", "labels.csv", "manifest.json", "index.html"):
        assert (out / name).is_file(), name

    store = out / "store.zarr"
    ds = xr.open_zarr(store, consolidated=False)
    for coord in ("zeta0", "p", "s", "revolution", "var"):
        assert coord in ds.coords, coord
    np.testing.assert_array_equal(ds["zeta0"].values, study.zeta0)
    np.testing.assert_array_equal(ds["p"].values, study.p)
    np.testing.assert_array_equal(ds["s"].values, study.s)
    np.testing.assert_array_equal(ds["revolution"].values, np.arange(1, study.numerics.record_revs + 1))
    assert [str(v) for v in ds["var"].values] == list(STATE_VARS)
    dims = {
        "section": ("zeta0", "p", "s", "revolution", "var"),
        "final_state": ("zeta0", "p", "s", "var"),
        "start_state": ("zeta0", "p", "s", "var"),
        "status": ("zeta0", "p", "s"),
        "lyapunov": ("zeta0", "p", "s"),
        "done": ("zeta0", "p", "segment"),
    }
    for name, want in dims.items():
        assert name in ds.data_vars, name
        assert ds[name].dims == want, (name, ds[name].dims)
    assert ds["section"].shape == (len(study.zeta0), len(study.p), len(study.s), study.numerics.record_revs, 10)
    assert ds.sizes["segment"] == n_seg

    status = ds["status"].values
    section = ds["section"].values
    assert not np.any(status == NOT_RUN), "a point of a finished run is still not-run"
    assert set(np.unique(status)) <= {OK, DIVERGED, RESTARTED}
    valid = (status == OK) | (status == RESTARTED)
    finite = np.isfinite(section).all(axis=(-2, -1))
    nowhere = ~np.isfinite(section).any(axis=(-2, -1))
    np.testing.assert_array_equal(finite, valid)  # finite exactly where the point is valid ...
    np.testing.assert_array_equal(nowhere, ~valid)  # ... and all-NaN everywhere else
    np.testing.assert_array_equal(np.isfinite(ds["final_state"].values).all(axis=-1), valid)
    assert np.all(ds["done"].values == 1)
    # continuation: every valid point after an OK point started where its predecessor ended
    start, final = ds["start_state"].values, ds["final_state"].values
    for iz in range(len(study.zeta0)):
        for ip in range(len(study.p)):
            np.testing.assert_array_equal(start[iz, ip, 0], study.initial_state)
            for i in range(1, len(study.s)):
                if status[iz, ip, i - 1] != DIVERGED:
                    np.testing.assert_array_equal(start[iz, ip, i], final[iz, ip, i - 1])

    meta = ds.attrs["rotorpipe"]
    assert meta["study"] == study.canonical()
    assert meta["identity_hash"] == study.identity_hash()
    for dist in ("rotorpipe", "numba", "numpy", "dask", "zarr"):
        assert meta["versions"][dist] == version(dist), dist


def test_rerun_recomputes_nothing(smoke_run):
    out, _ = smoke_run
    store = out / "store.zarr"
    before, arrays = sweep_digest(store), read_arrays(store, COMPARED_ARRAYS + ("kernel_seconds",))
    proc = run_cli("run", SMOKE, "--out", out)
    assert proc.returncode == 0, describe(proc)
    n = int(np.asarray(arrays["done"]).size)
    assert f"all {n} segments were already stored" in flat(proc.stdout), describe(proc)
    assert "computed" not in proc.stdout
    assert sweep_digest(store) == before, "a rerun of a complete store rewrote sweep data"
    after = read_arrays(store, COMPARED_ARRAYS + ("kernel_seconds",))
    for name in arrays:
        assert np.array_equal(after[name], arrays[name], equal_nan=True), name
    assert not (out / LOCK_NAME).exists()


def test_foreign_study_is_refused_then_overwritten(smoke_run, tmp_path):
    src, _ = smoke_run
    out = tmp_path / "out"
    shutil.copytree(src, out)
    store = out / "store.zarr"
    data = yaml.safe_load(SMOKE.read_text())
    old_transient = data["numerics"]["transient_revs"]
    data["numerics"]["transient_revs"] = new_transient = old_transient - 10
    other = write_study(tmp_path / "other.yaml", data)
    before = tree_digest(store)
    old = read_arrays(store)

    proc = run_cli("run", other, "--out", out)
    assert proc.returncode == 2, describe(proc)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, describe(proc)
    assert "numerics.transient_revs" in lines[0] and str(old_transient) in lines[0] and str(new_transient) in lines[0]
    assert "--overwrite" in lines[0]
    assert "Traceback" not in proc.stdout + proc.stderr
    assert tree_digest(store) == before, "a refused run changed the store"
    assert not (out / LOCK_NAME).exists(), "a refused run left its lock behind"

    proc = run_cli("run", other, "--out", out, "--overwrite")
    assert proc.returncode == 0, describe(proc)
    assert "(0 already stored)" in flat(proc.stdout), describe(proc)
    g = zarr.open_group(str(store), mode="r", zarr_format=3)
    want = study_from_data(data)
    assert g.attrs["rotorpipe"]["identity_hash"] == want.identity_hash()
    assert g.attrs["rotorpipe"]["study"]["numerics"]["transient_revs"] == new_transient
    new = read_arrays(store)
    assert np.all(new["done"] == 1)
    assert not np.array_equal(new["section"], old["section"], equal_nan=True), "the store was not recomputed"
    # the replaced store is now this study's: a rerun of it is a no-op, of the old study a refusal
    proc = run_cli("run", SMOKE, "--out", out)
    assert proc.returncode == 2 and "numerics.transient_revs" in proc.stderr, describe(proc)
