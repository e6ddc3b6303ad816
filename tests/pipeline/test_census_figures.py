"""The census figures by kind of attractor: the kind vocabulary and its names of the stored kind codes, the
multistability map (legend, one colour per kind in every panel, shared axes, the count on one scale,
bytes) and the attractors of one point (colours, markers, legend), all on real matplotlib figures."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_rgb, to_rgba

from pipeline.report import attractor_kinds as K
from pipeline.report.figures import census as cf
from pipeline.report.figures.style import figure_bytes
from rotorkernel.kinds import KIND_CHAOTIC, KIND_ORBIT, KIND_TORUS, KIND_TRANSIENT

S = np.round(np.linspace(1.0, 1.3, 7), 2)
ZETA0, P = [0.01, 0.05], [1.0, 3.0]
#: Resolution of the byte comparison: the bytes' determinism does not depend on it, the test's time does.
LOW_DPI = 60


def lightness(colour: str) -> float:
    """CIE L* of an sRGB colour (the greyscale a printer makes of it)."""
    c = np.array(to_rgb(colour))
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    y = float(lin @ [0.2126, 0.7152, 0.0722])
    return 116 * y ** (1 / 3) - 16 if y > 216 / 24389 else 24389 / 27 * y


@pytest.mark.parametrize("kind, period, name", [
    (KIND_ORBIT, 1, "period-1"), (KIND_ORBIT, 2, "period-2"), (KIND_ORBIT, 7, "period-7"),
    (KIND_TORUS, 3, "torus"), (KIND_TORUS, 0, "torus"), (KIND_CHAOTIC, 0, "chaotic"), (KIND_TRANSIENT, 2, "transient")])
def test_kind_name_of_a_stored_kind_code_and_period(kind, period, name):
    got = K.kind_names(np.array([kind], np.int8), np.array([period], np.int16))
    assert got.tolist() == [name]
    assert K.kind_period(name) == (period if kind == KIND_ORBIT else 0)


def test_kind_names_of_slots_and_the_vocabulary():
    kinds = np.array([[KIND_ORBIT, KIND_TORUS, -1], [KIND_CHAOTIC, KIND_TRANSIENT, -1]], np.int8)
    periods = np.array([[4, 2, -1], [0, 0, -1]], np.int16)
    assert K.kind_names(kinds, periods).tolist() == [["period-4", "torus", ""], ["chaotic", "transient", ""]]
    for bad in ("quasi-periodic", "period-0", "period-02", "Period-1", "period-", ""):
        with pytest.raises(ValueError, match="attractor kind"):
            K.kind_period(bad)
    assert [K.kind_class(f"period-{k}") for k in (4, 5, 8)] == ["period-4", K.LONG_PERIODS, K.LONG_PERIODS]
    assert sorted(["torus", "period-8", "transient", "period-2", "chaotic", "period-5"], key=K.kind_rank) == \
        ["period-2", "period-5", "period-8", "torus", "chaotic", "transient"]
    assert not K.is_attractor("transient") and not K.is_attractor("") and K.is_attractor("period-3")


def test_every_class_has_its_own_colour_and_marker_and_the_common_ones_differ_in_grey():
    colours = [c for c, _ in K.KIND_STYLE.values()]
    markers = [m for _, m in K.KIND_STYLE.values()]
    assert len(set(colours)) == len(colours) and len(set(markers)) == len(markers)
    common = sorted(lightness(K.kind_colour(k)) for k in ("period-1", "period-2", "torus", "chaotic", "transient"))
    assert min(np.diff(common)) > 13  # CIE L*: apart in a greyscale print (docs/census.md, Figures)


def map_data():
    """2 x 2 cells, 7 points, 3 slots; the torus sits in a different slot in each cell."""
    nz, npp, ns = 2, 2, S.size
    kinds = np.full((nz, npp, ns, 3), "", dtype=object)
    shares = np.full((nz, npp, ns, 3), np.nan)
    kinds[0, 0, :, 0], shares[0, 0, :, 0] = "torus", 1.0
    kinds[0, 1, :, :2], shares[0, 1, :, :2] = ["period-2", "torus"], [0.25, 0.75]
    kinds[1, 0, :, :3], shares[1, 0, :, :3] = ["period-6", "transient", "torus"], [0.125, 0.125, 0.75]
    kinds[1, 1, :, :3], shares[1, 1, :, :3] = ["period-2", "period-2", "chaotic"], [0.5, 0.25, 0.0]  # chaotic: up only
    n = np.where(kinds != "", 1, 0).sum(axis=-1)
    n[1, 1, 3] = -1  # not computed
    return n, shares, kinds


@pytest.fixture(scope="module")
def drawn_map():
    n, shares, kinds = map_data()
    return cf.multistability_figure(S, ZETA0, P, n, shares, kinds), (n, shares, kinds)


def _panels(fig):
    share = [ax for ax in fig.axes if ax.get_label() != cf.COUNT_AXES]
    count = [ax for ax in fig.axes if ax.get_label() == cf.COUNT_AXES]
    return share, count


def test_the_map_legend_lists_the_kinds_drawn_in_their_colours(drawn_map):
    fig, _ = drawn_map  # not the chaotic set reached by the run-up only: it has no share to draw
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["period-2", K.LONG_PERIODS, "torus", "transient"]
    assert [h.get_facecolor() for h in legend.legend_handles] == \
        [to_rgba(K.KIND_STYLE[c][0]) for c in ("period-2", K.LONG_PERIODS, "torus", "transient")]


def test_one_colour_per_kind_in_every_panel_stacked_by_kind(drawn_map):
    fig, (_, shares, kinds) = drawn_map
    share_axes, _ = _panels(fig)
    for ax, cell in zip(share_axes, [(0, 0), (0, 1), (1, 0), (1, 1)]):
        bars = [b for b in ax.patches if b.get_height() > 0]
        drawn = sorted((k for k in range(3) if shares[cell][0, k] > 0), key=lambda k: K.kind_rank(kinds[cell][0, k]))
        at_first = sorted((b for b in bars if abs(b.get_x() + b.get_width() / 2 - S[0]) < 1e-9),
                          key=lambda b: b.get_y())
        assert [b.get_facecolor() for b in at_first] == [to_rgba(K.kind_colour(kinds[cell][0, k])) for k in drawn]
        assert [b.get_height() for b in at_first] == [shares[cell][0, k] for k in drawn]
    torus = {b.get_facecolor() for ax in share_axes for b in ax.patches if b.get_height() == 0.75}
    assert torus == {to_rgba(K.kind_colour("torus"))}  # slot 1 in one cell, slot 2 in another: one colour
    # two period-2 attractors at one point are parted by a white line at their boundary
    (sep,) = share_axes[3].collections
    assert sep.get_colors().tolist() == [list(to_rgba(cf.SEPARATOR_COLOUR))] and len(sep.get_segments()) == S.size
    assert all(seg[0][1] == 0.5 for seg in sep.get_segments())


def test_the_map_shares_its_axes_and_counts_attractors_on_one_scale(drawn_map):
    fig, (n, _, kinds) = drawn_map
    share_axes, count_axes = _panels(fig)
    assert len(share_axes) == len(count_axes) == 4
    assert len({ax.get_xlim() for ax in fig.axes}) == 1
    np.testing.assert_allclose(fig.axes[0].get_xlim(), (S[0] - 0.025, S[-1] + 0.025), rtol=0, atol=1e-12)
    assert {ax.get_ylim() for ax in share_axes} == {(0.0, 1.0)}
    assert len({ax.get_ylim() for ax in count_axes}) == 1 and count_axes[0].get_ylim()[1] > 2
    # transients are not counted, the chaotic set that only the run-up reaches is
    expected = {(0, 0): 1.0, (0, 1): 2.0, (1, 0): 2.0, (1, 1): 3.0}
    for ax, (cell, count) in zip(count_axes, expected.items()):
        (line,) = ax.lines
        y = np.asarray(line.get_ydata(), float)
        want = np.where(n[cell] >= 0, count, np.nan)
        np.testing.assert_array_equal(y, want)


def test_the_map_is_the_same_bytes_when_drawn_again(drawn_map):
    fig, data = drawn_map
    again = cf.multistability_figure(S, ZETA0, P, *data)
    assert figure_bytes(fig, dpi=LOW_DPI) == figure_bytes(again, dpi=LOW_DPI)


def test_the_attractors_of_a_point_in_their_kinds_colours_with_share_and_reach():
    rng = np.random.default_rng(7)
    sections = rng.normal(size=(4, 6, 10))
    kinds = ["torus", "period-2", "period-2", "chaotic"]
    fig = cf.attractors_figure(sections, kinds, [0.5, 0.25, np.nan, 0.25],
                               ["up, ensemble", "ensemble", "down", "ensemble"],
                               intervals=[(0.28, 0.72), (0.1, 0.5), (0.0, 0.2), (0.1, 0.5)])
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [
        "torus, share 0.50 [0.28, 0.72], reached by up, ensemble",
        "period-2, share 0.25 [0.10, 0.50], reached by ensemble",
        "period-2, share - [0.00, 0.20], reached by down",
        "chaotic, share 0.25 [0.10, 0.50], reached by ensemble"]
    for ax in fig.axes:
        assert [(ln.get_color(), ln.get_marker()) for ln in ax.lines] == \
            [(K.kind_colour(k), K.kind_marker(k)) for k in kinds]
    first, second = fig.axes[0].lines[1:3]
    assert first.get_markerfacecolor() == K.kind_colour("period-2") and second.get_markerfacecolor() == "white"
