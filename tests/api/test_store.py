"""The store describes itself: consolidated metadata, units, CF global attributes, detail coordinates."""

from __future__ import annotations

import json
import shutil
import warnings

import numpy as np
import xarray as xr
import zarr

from pipeline.report.write import report_study
from pipeline.store.meta import FORCE_UNITS, STATE_UNITS, consolidate
from pipeline.study.study import load_study, study_from_data

from .conftest import SMOKE


def _open_quietly(store, **kw) -> xr.Dataset:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the store must open with xarray's defaults and no warning
        return xr.open_zarr(store, **kw)


def test_store_opens_without_warnings_and_has_units(api_run):
    ds = _open_quietly(api_run.out / "store.zarr")
    for name in ("zeta0", "p", "s"):
        assert ds[name].attrs["units"] == "1", name
    assert ds.lyapunov.attrs["units"] == "1/revolution"
    assert [str(u) for u in ds.var_units.values] == list(STATE_UNITS.values())
    for name in ("section", "final_state", "start_state"):
        assert "var_units" in ds[name].coords and "see var_units" in ds[name].attrs["units"], name
    assert ds.attrs["Conventions"].startswith("CF-")
    assert "smoke" in ds.attrs["title"] and "rotorpipe" in ds.attrs["source"]
    assert "created by rotorpipe" in ds.attrs["history"]
    assert ds.attrs["rotorpipe"]["study"]["name"] == "smoke"


def test_detail_group_has_coordinates_units_and_forces(api_run):
    d = _open_quietly(api_run.out / "store.zarr", group="detail")
    for name in ("kind", "point_zeta0", "point_p", "point_s", "tau", "var_units"):
        assert name in d.coords, name
    assert d.tau.attrs["units"] == "rad" and d.point_s.attrs["units"] == "1"
    assert d.set_xindex("point_s").sel(point_s=2.3).trajectory.dims == ("step", "var")
    u = np.asarray(d.trajectory.values)
    x1 = u[..., 0] + u[..., 8] * np.sin(u[..., 9])
    y1 = u[..., 2] - u[..., 8] * np.cos(u[..., 9])
    expected = np.stack([(x1 - u[..., 4]) / 2, (y1 - u[..., 6]) / 2], axis=-1)
    np.testing.assert_allclose(d.force.values, expected, rtol=1e-12, atol=1e-15)
    assert d.force.attrs["units"] == FORCE_UNITS


def test_consolidated_metadata_follows_a_new_report(api_run, tmp_path):
    """A report with other classify settings rewrites the labels; the consolidated copy must follow."""
    out = tmp_path / "smoke"
    shutil.copytree(api_run.out, out)
    study = load_study(SMOKE)
    data = json.loads(json.dumps(zarr.open_group(str(out / "store.zarr"), mode="r").attrs["rotorpipe"]["study"]))
    raw = {**{k: data[k] for k in ("name", "model", "grid", "numerics", "initial_state", "segment_points")},
           "classify": {"rtol": 2.0e-3}, "report": data["report"],
           "figures": {"bifurcation": {"zeta0": 0.05, "p": 3}, "detail": {"zeta0": 0.05, "p": 3, "s": [0.5, 2.3]},
                       "forces": {"zeta0": 0.05, "s": 4.4}, "detail_revs": 8}}
    changed = study_from_data(raw)
    assert changed.identity_hash() == study.identity_hash()
    report_study(out, changed)
    ds = _open_quietly(out / "store.zarr")
    assert ds.label.attrs["classify_settings"]["rtol"] == 2.0e-3
    assert ds.attrs["rotorpipe"]["study"]["classify"]["rtol"] == 2.0e-3
    stored = json.loads((out / "store.zarr" / "zarr.json").read_text())["consolidated_metadata"]
    consolidate(out / "store.zarr")
    fresh = json.loads((out / "store.zarr" / "zarr.json").read_text())["consolidated_metadata"]
    assert stored == fresh
