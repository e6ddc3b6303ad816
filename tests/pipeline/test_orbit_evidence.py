"""compare.md and compare.json explain the strict layer's differences with the stored orbits (a real run
of a tiny study with a constructed published table), and read the published onsets against the
attractor's size relative to its orbit."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import zarr

from pipeline.report.orbit_evidence import NEAREST_DS
from rotorkernel.params import IX2

from tests.pipeline.conftest import describe, run_cli

#: The orbits demo's 2 cells over s 0.45 to 0.65 (period doubling near 0.507), branches continued only
#: to 0.52, so that 0.65 lies farther than the continuation's largest step (0.1) from every branch point.
STUDY = """name: orbits-compare
grid:
  zeta0: [0.05]
  p: [1, 3]
  s: {start: 0.45, stop: 0.65, step: 0.05}
numerics: {steps_per_rev: 600, transient_revs: 30, record_revs: 24}
segment_points: 2
orbits: {periods: [1, 2], max_steps_per_rev: 600, s_range: [0.45, 0.52]}
report: {s_window: [0.45, 0.65], published: table.json}
"""
#: p = 1 "never periodic" (every periodic point of ours differs), p = 3 periodic on 0.5-0.65 (an onset at 0.5).
TABLE = {"source": "constructed for the test", "s_window": [0.45, 0.65], "zeta0": [0.05], "p": [1, 3],
         "intervals": [[[], [[0.5, 0.65]]]]}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("orbit-evidence")
    (root / "study.yaml").write_text(STUDY)
    (root / "table.json").write_text(json.dumps(TABLE))
    res = run_cli("run", root / "study.yaml", "--out", root / "out", "--workers", "1", timeout=900)
    assert res.returncode == 0, describe(res)
    out = root / "out"
    return out, json.loads((out / "compare.json").read_text()), (out / "compare.md").read_text()


def _store(out: Path):
    g = zarr.open_group(str(out / "store.zarr"), mode="r")
    o = g["orbits"]
    return g, {n: np.asarray(o[n][...]) for n in o.array_keys()}


def _nearest(o, ip, s):
    """(distance, stable, period, slot, index) of each branch's nearest point to s, best first."""
    rows = []
    for k in np.flatnonzero(o["branch_period"][0, ip] >= 1):
        n = int(o["branch_n_points"][0, ip, k])
        j = int(np.argmin(np.abs(o["point_s"][0, ip, k, :n] - s)))
        d = abs(o["point_s"][0, ip, k, j] - s)
        rows.append((d, bool(o["point_stable"][0, ip, k, j] == 1), int(o["branch_period"][0, ip, k]), int(k), j))
    return rows


def test_every_differing_point_names_its_orbit_evidence(run):
    out, doc, md = run
    g, o = _store(out)
    grid = np.asarray(g["s"][...])
    labels = np.asarray(g["label"][...])
    for ip, cell in enumerate(doc["cells"]):
        published = np.zeros(grid.size, bool)
        for a, b in cell["published"]:
            published |= (grid >= a - 1e-9) & (grid <= b + 1e-9)
        strict = labels[0, ip] == 1
        assert [e["s"] for e in cell["orbit_evidence"]] == [float(x) for x in grid[published != strict]]
        for e in cell["orbit_evidence"]:
            i = int(np.argmin(np.abs(grid - e["s"])))
            near = _nearest(o, ip, e["s"])
            speaking = [r for r in near if r[0] <= NEAREST_DS]
            assert e["text"] in md
            if not speaking:
                assert e["case"] == "no orbit" and e["text"].startswith("no orbit of period ≤ 2 on the continued")
                assert e["nearest_branch_s"] == pytest.approx(e["s"] - min(r[0] for r in near), abs=1e-12)
                continue
            d, stable, period, k, j = min(speaking, key=lambda r: (not r[1], r[2], r[0], r[3]))
            mu = o["point_multipliers"][0, ip, k, j]
            max_mu = float(np.max(np.hypot(mu[0], mu[1])))
            size = float(o["point_size"][0, ip, k, j, 0])
            spread = float(np.ptp(np.asarray(g["section"][0, ip, i, :, IX2])))
            assert e["case"] == ("stable orbit" if stable else "unstable orbit") and e["period"] == period
            assert e["max_abs_multiplier"] == pytest.approx(max_mu, rel=1e-12)
            assert e["distance"] == pytest.approx(d, abs=1e-12)
            assert e["size_ratio"] == pytest.approx(spread / size, rel=1e-12)
            head = (f"stable period-{period} orbit" if stable else f"period-{period} orbit unstable here")
            assert e["text"].startswith(head) and f"max|μ| = {max_mu:.3f}" in e["text"]
            assert f"nearest branch point s = {o['point_s'][0, ip, k, j]:.4f} (Δs = {d:.4f})" in e["text"]
            assert f"is {100 * spread / size:.1f} % of the orbit's size" in e["text"]
            bifs = [(abs(s - e["s"]), s, t) for s, t, b in zip(o["bif_s"][0, ip], o["bif_type"][0, ip],
                                                                  o["bif_branch"][0, ip]) if t >= 0 and b == k]
            if bifs:
                _, s_b, t = min(bifs)
                name = ("period doubling", "Neimark–Sacker", "fold")[t]
                assert f"nearest bifurcation on it: {name} at s = {s_b:.3f}" in e["text"]
    p1 = {e["s"]: e for e in doc["cells"][0]["orbit_evidence"]}
    # below the doubling the period-1 orbit is stable; above it unstable, the doubling nearest; 0.65 has none
    assert p1[0.45]["case"] == "stable orbit" and p1[0.55]["case"] == "unstable orbit"
    bif = p1[0.55]["nearest_bifurcation"]
    assert bif["type"] == "period-doubling" and 0.5 < bif["s"] < 0.52
    assert p1[0.65]["case"] == "no orbit"


def test_periodic_points_without_a_stable_orbit_say_how_their_record_repeats(run):
    """Every point of the window the strict layer calls periodic where no stored branch speaks for a
    stable orbit, with its record's repeat distances at its label's period, recomputed here from the
    store's section in (xi, eta) = (eps sin phi, -eps cos phi)."""
    from pipeline.report.record_drift import DRIFT_REVS

    out, doc, md = run
    g, o = _store(out)
    grid = np.asarray(g["s"][...])
    labels, periods = np.asarray(g["label"][...]), np.asarray(g["period"][...])
    listed = 0
    for ip, cell in enumerate(doc["cells"]):
        expected = [float(x) for i, x in enumerate(grid) if labels[0, ip, i] == 1
                    and not any(r[1] for r in _nearest(o, ip, float(x)) if r[0] <= NEAREST_DS)]
        got = cell["periodic_without_orbit"]
        assert [d["s"] for d in got] == expected
        for d in got:
            i = int(np.argmin(np.abs(grid - d["s"])))
            sec = np.asarray(g["section"][0, ip, i])
            z = sec.copy()
            z[:, 8], z[:, 9] = sec[:, 8] * np.sin(sec[:, 9]), -sec[:, 8] * np.cos(sec[:, 9])
            k = int(periods[0, ip, i])
            dist = np.max(np.abs(z[k:] - z[:-k]), axis=1)
            assert d["period"] == k
            assert d["first"] == pytest.approx(np.mean(dist[:DRIFT_REVS]), rel=1e-12)
            assert d["last"] == pytest.approx(np.mean(dist[-DRIFT_REVS:]), rel=1e-12)
        listed += len(got)
    assert listed > 0  # the branches end at 0.52: the periodic points above have none
    assert "## Periodic in the strict layer, without a stable orbit" in md


def test_the_onsets_are_read_against_the_ratio(run):
    out, doc, md = run
    onsets = [o for cell in doc["cells"] for o in cell["onsets"]]
    assert [(o["p"], o["edge"], o["side"], o["inside"]["s"], o["outside"]["s"]) for o in onsets] == \
        [(3.0, 0.5, "begins", 0.5, 0.45)]  # 0.65 is the window's end, not an onset
    st = doc["small_torus"]
    inside, outside = onsets[0]["inside"]["size_ratio"], onsets[0]["outside"]["size_ratio"]
    assert st["onsets"] == 1 and st["all_explained"] == (inside < outside)
    assert "## Finding: the small-torus reading at the published onsets" in md
    assert f"| 0.05 | 3 | range begins at 0.5 | 0.5: {100 * inside:.1f} %" in md


def test_the_report_draws_the_orbits_and_says_so(run):
    """The catalogue's Fig. 3 and Fig. 9 of the run: the overlay's legend in the files, the caption says it."""
    out, _, _ = run
    for stem in ("fig03", "fig07"):  # Fig. 3, and the one y2 grid of this single-zeta0 study (after 3 detail figures)
        svg = (out / "figures" / f"{stem}.svg").read_text()
        assert "period-1 orbit, stable" in svg and "period doubling" in svg, stem
    page = (out / "index.html").read_text()
    assert page.count("Lines: the continued periodic orbits") == 2


def test_a_store_without_the_orbit_shapes_is_refused_with_one_line(run, tmp_path):
    import shutil

    from pipeline.errors import StoreError
    from pipeline.report.orbit_data import cell_orbits

    out, _, _ = run
    copy = tmp_path / "store.zarr"
    shutil.copytree(out / "store.zarr", copy)
    shutil.rmtree(copy / "orbits" / "point_section")
    g = zarr.open_group(str(copy), mode="r", use_consolidated=False)
    with pytest.raises(StoreError, match="no point_section .*scripts/add_orbit_shapes.py"):
        cell_orbits(g, 0, 0)
