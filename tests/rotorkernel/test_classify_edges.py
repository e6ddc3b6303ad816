"""Classifier edges that mutation testing found untested: validation bounds, shapes, the
converged-creep shortcut and the recurrence reported for a disagreeing record."""

from __future__ import annotations

import numpy as np
import pytest

from rotorkernel import classify as C

S = C.ClassifySettings()


@pytest.mark.parametrize(
    ("field", "bad", "good"),
    [("size_floor", 0.0, 1e-9), ("creep_min_block", 1, 2), ("creep_ratio", 1.5, 0.999),
     ("creep_rtol", 1.0, 0.999), ("rtol", 1.0, 0.0), ("k_max", 0, 1), ("creep_blocks", 1, 2)],
)
def test_settings_bounds_are_exact(field, bad, good):
    """The first value outside each allowed range is refused; the nearest inside is accepted."""
    with pytest.raises(ValueError, match=field):
        C.ClassifySettings(**{field: bad})
    assert getattr(C.ClassifySettings(**{field: good}), field) == good


def test_section_features_keep_leading_axes():
    sec = np.random.default_rng(3).uniform(0.1, 0.9, size=(5, 6, 10))
    z = C.section_features(sec)
    assert z.shape == (5, 6, 7)
    np.testing.assert_array_equal(z[2, 4], C.section_features(sec[2, 4]))
    np.testing.assert_array_equal(z[..., 5], np.cos(sec[..., 9]))


def test_classify_cell_rejects_sections_of_wrong_rank():
    with pytest.raises(ValueError, match="sections has shape"):
        C.classify_cell(np.zeros((2, 3, 10, 10)), np.zeros(2), np.zeros(2, dtype=np.int8))


def _slow_creep(n=48, q=0.9949):
    """One feature creeping onto a fixed point: d_1(n) = c (1 - q) q^n, the last block just within tolerance."""
    tol = S.tolerance(S.size_floor)  # the record's spread is below size_floor
    length = (n - 1) // S.creep_blocks
    last_start = (n - 1) - length  # the blocks end with the record; d_1 peaks at a block's start
    c = 0.99 * tol / ((1.0 - q) * q**last_start)
    x = c * q ** np.arange(n)
    z = np.zeros((n, 3))
    z[:, 0] = x
    return z, tol


def test_creep_that_converged_within_the_record_is_periodic():
    """Blocks shrink by ~6 % each and the last is within tolerance: period-1 (creeping).

    The geometric extrapolation alone would refuse it (the remaining distance it predicts
    exceeds creep_rtol * size), so this checks the "converged within the record" rule.
    """
    z, tol = _slow_creep()
    d = np.abs(np.diff(z[:, 0]))
    length = d.size // S.creep_blocks
    peaks = d[d.size - S.creep_blocks * length:].reshape(S.creep_blocks, length).max(axis=1)
    assert peaks[0] > tol and peaks[-1] <= tol and np.all(peaks[1:] <= S.creep_ratio * peaks[:-1])
    contraction = (peaks[-1] / peaks[-2]) ** (1 / length)
    assert peaks[-1] / (1 - contraction) > S.creep_rtol * S.size_floor  # extrapolation says no
    c = C.classify_features(z, -0.01)
    assert (c.code, c.period, c.creeping) == (C.Label.PERIODIC, 1, True), c


def test_disagreeing_record_reports_its_recurrence():
    """Recurrent but lambda > tol: undetermined, with recurrence = max d_k / spread."""
    rng = np.random.default_rng(5)
    pts = rng.uniform(-0.5, 0.5, size=(2, 4))
    z = pts[np.arange(40) % 2] + rng.uniform(-1e-9, 1e-9, size=(40, 4))
    c = C.classify_features(z, 0.5)
    assert c.code == C.Label.UNDETERMINED
    size = max(np.ptp(z, axis=0).max(), S.size_floor)
    residual = np.abs(z[2:] - z[:-2]).max()
    assert c.spread == pytest.approx(size) and c.recurrence == pytest.approx(residual / size, rel=1e-12)


def test_periodic_label_without_a_period_is_plain_periodic():
    assert C.label_text(C.Label.PERIODIC, 0) == "periodic" and C.label_text(C.Label.PERIODIC, 1) == "period-1"


def test_section_features_refuse_a_wrong_state_length():
    for n in (9, 11):
        with pytest.raises(ValueError, match="section has shape"):
            C.section_features(np.zeros((3, n)))


def _creep_record(steps):
    """A 1-feature record whose successive distances d_1(n) are ``steps`` (monotone drift)."""
    z = np.zeros((len(steps) + 1, 2))
    z[1:, 0] = np.cumsum(steps)
    return z


def test_creep_test_runs_at_exactly_creep_min_block():
    """33 revolutions: blocks of exactly creep_min_block (8) samples are long enough to creep."""
    steps = 0.015 * 0.7 ** np.arange(32)
    c = C.classify_features(_creep_record(steps), -0.1)
    assert (c.code, c.period, c.creeping) == (C.Label.PERIODIC, 1, True), c


def test_every_pair_of_adjacent_blocks_must_shrink():
    """Blocks 1 -> 2 barely shrink (1.95e-4 after 2e-4): not creeping, although blocks two
    apart do shrink and the last block is within tolerance."""
    steps = np.concatenate([np.full(8, 1e-3), np.full(8, 2e-4), np.full(8, 1.95e-4), np.full(8, 1e-7)])
    c = C.classify_features(_creep_record(steps), -0.1)
    assert c.code != C.Label.PERIODIC, c
