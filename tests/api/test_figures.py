"""The API's figures are the report's figures: same data, same titles, same bytes."""

from __future__ import annotations

import numpy as np
import pytest

import rotorpipe

#: jobs/smoke.yaml's figures, in the report's numbering (Fig. 3 bifurcation, 4-5 detail, 6 grid, 7-8 forces).
REPORT_FIGURES = [
    ("fig03", lambda ds: rotorpipe.bifurcation_figure(ds, 0.05, 3)),
    ("fig04", lambda ds: rotorpipe.detail_figure(ds, 0.05, 3, 0.5)),
    ("fig05", lambda ds: rotorpipe.detail_figure(ds, 0.05, 3, 2.3)),
    ("fig07", lambda ds: rotorpipe.force_figure(ds, 0.05, 1, 4.4)),
    ("fig08", lambda ds: rotorpipe.force_figure(ds, 0.05, 3, 4.4)),
]


@pytest.mark.parametrize(("stem", "draw"), REPORT_FIGURES, ids=[s for s, _ in REPORT_FIGURES])
def test_figure_has_the_report_files_bytes(api_run, results, tmp_path, stem, draw):
    png, svg = rotorpipe.save_figure(draw(results), tmp_path / stem)
    report = api_run.out / "figures"
    assert png.read_bytes() == (report / f"{stem}.png").read_bytes()
    assert svg.read_bytes() == (report / f"{stem}.svg").read_bytes()


def test_bifurcation_grid_has_one_panel_per_p_with_every_sample(results):
    fig = rotorpipe.bifurcation_grid_figure(results, 0.05, "y2")
    axes = [ax for ax in fig.axes if ax.get_title(loc="left")]
    assert [ax.get_title(loc="left") for ax in axes] == ["(a) $p=1$", "(b) $p=3$"]
    for ax, p in zip(axes, (1.0, 3.0)):
        pts = rotorpipe.section_points(results, 0.05, p, "y2")
        x, y = ax.lines[0].get_data()
        np.testing.assert_array_equal(np.asarray(y), pts.value)
        np.testing.assert_array_equal(np.asarray(x), pts.s)


def test_detail_figure_draws_from_a_force_point_too(results):
    """Both figure families store the same kind of trajectory, so any stored point can be shown."""
    fig = rotorpipe.detail_figure(results, 0.05, 1, 4.4)
    assert len(fig.axes) == 6
    assert fig.get_suptitle().startswith("$\\zeta_0=0.05,\\ p=1,\\ s=4.4$: ")
