"""open_results, detail_trajectory and section_points against the store and the report's own files."""

from __future__ import annotations

import csv
import json
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402
import zarr  # noqa: E402

import rotorpipe  # noqa: E402

#: The smoke study's report window (jobs/smoke.yaml).
SMOKE_WINDOW = (2.3, 4.7)


def _raw(out):
    return zarr.open_group(str(out / "store.zarr"), mode="r", zarr_format=3)


def _labels_csv(out) -> list[dict[str, str]]:
    with open(out / "labels.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_run_summary_counts_the_smoke_study(api_run):
    s = api_run.summary
    assert (s.computed, s.skipped, s.diverged) == (8, 0, 0)
    assert s.stats is not None and s.stats.workers == 2
    assert s.manifest == api_run.out.absolute() / "manifest.json" and s.manifest.is_file()
    assert s.store == api_run.out.absolute() / "store.zarr"


def test_labels_and_status_are_text_matching_the_report(api_run, results):
    raw = _raw(api_run.out)
    codes = np.asarray(raw["label"][...])
    meanings = raw["label"].attrs["flag_meanings"].split()
    values = raw["label"].attrs["flag_values"]
    expected = np.vectorize(lambda c: meanings[values.index(int(c))])(codes)
    assert results.label.dtype.kind == "U" and np.array_equal(results.label.values, expected)
    assert np.array_equal(results.label_code.values, codes)
    rows = _labels_csv(api_run.out)
    assert len(rows) == results.label.size
    for row in rows:
        at = {"zeta0": float(row["zeta0"]), "p": float(row["p"]), "s": float(row["s"])}
        motion = str(results.motion.sel(**at).values)
        assert motion.removesuffix(" (creeping)") == row["label"], at
        assert motion.endswith(" (creeping)") == (row["creeping"] == "1"), at
        assert str(results.status.sel(**at).values) == row["status"].replace("-", "_"), at
        assert int(results.period.sel(**at).values) == int(row["period"]), at


def test_table1_layers_match_table1_files(api_run, results):
    with open(api_run.out / "table1.csv", newline="", encoding="utf-8") as f:
        table = list(csv.reader(f))
    for row in table[1:]:
        for j, cell in enumerate(row[1:]):
            assert str(results.table1.isel(p=j).sel(zeta0=float(row[0])).values) == cell
    assert tuple(results.table1.attrs["s_window"]) == tuple(json.loads((api_run.out / "table1.json").read_text())["s_window"])
    rows = _labels_csv(api_run.out)
    lo, hi = SMOKE_WINDOW
    expected_periodic = {(float(r["zeta0"]), float(r["p"]), float(r["s"])): r["label"].startswith("period-")
                         for r in rows}
    for (z, p, s), periodic in expected_periodic.items():
        assert bool(results.periodic.sel(zeta0=z, p=p, s=s)) == periodic
        assert bool(results.table1_periodic.sel(zeta0=z, p=p, s=s)) == (periodic and lo <= s <= hi)
    assert results.periodic.any(), "the smoke study has a periodic point (s = 0.5) outside the window"


def test_detail_trajectories_are_selectable_by_grid_point(api_run, results):
    raw = _raw(api_run.out)["detail"]
    rows = list(zip(np.asarray(raw["kind"][:]).tolist(), raw["point_zeta0"][:], raw["point_p"][:], raw["point_s"][:]))
    for k, (kind, z, p, s) in enumerate(rows):
        got = results.trajectory.sel(kind=kind, point_zeta0=z, point_p=p, point_s=s)
        assert got.dims == ("step", "var")
        np.testing.assert_array_equal(got.values, raw["trajectory"][k])
        np.testing.assert_array_equal(rotorpipe.detail_trajectory(results, z, p, s).values, raw["trajectory"][k])
    forces = results.trajectory.sel(point_s=4.4)
    assert sorted(forces.point_p.values.tolist()) == [1.0, 3.0]
    spr = raw.attrs["rotorpipe"]["steps_per_rev"]
    assert results.trajectory.attrs["steps_per_rev"] == spr
    assert results.tau.values[spr] == pytest.approx(2 * math.pi, rel=1e-15)
    assert results.tau.attrs["units"] == "rad"


def test_open_results_accepts_the_store_path(api_run, results):
    via_store = rotorpipe.open_results(api_run.out / "store.zarr")
    xr.testing.assert_identical(via_store.drop_vars("trajectory"), results.drop_vars("trajectory"))


def test_section_points_are_the_finite_samples(api_run, results):
    section = np.asarray(_raw(api_run.out)["section"][0, 1])  # zeta0 = 0.05, p = 3: (s, revolution, var)
    s_grid = np.asarray(_raw(api_run.out)["s"][:])
    pts = rotorpipe.section_points(results, 0.05, 3, "y2")
    y2 = section[..., 6]
    ok = np.isfinite(y2)
    np.testing.assert_array_equal(pts.value, y2[ok])
    np.testing.assert_array_equal(pts.s, np.broadcast_to(s_grid[:, None], y2.shape)[ok])
    x1 = rotorpipe.section_points(results, 0.05, 3, "x1").value
    np.testing.assert_allclose(x1, (section[..., 0] + section[..., 8] * np.sin(section[..., 9]))[ok], rtol=1e-15)


def test_xarray_scatter_against_s_draws_every_sample(results):
    """The idiom docs/api.md documents: the coordinate as ``x="s"``, marker size as matplotlib's ``s=``."""
    da = results.section.sel(zeta0=0.05, p=3.0, var="y2")
    fig, ax = plt.subplots()
    try:
        drawn = da.plot.scatter(x="s", s=1, ax=ax)
        offsets = np.asarray(drawn.get_offsets(), dtype=float)
        assert len(offsets) == int(np.isfinite(da.values).sum())
        assert set(offsets[:, 0]) == set(results.s.values.tolist())
    finally:
        plt.close(fig)
