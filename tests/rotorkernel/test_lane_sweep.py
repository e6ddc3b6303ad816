"""rotorkernel.lane_sweep: cells swept in SIMD lanes give the scalar sweep's bits, cell by cell.

One arithmetic (model.rk4_terms: no contraction, explicit FMAs, vecmath's sincos) in the
scalar kernel and the lanes: a cell computed alone, in a batch, or by the scalar sweep has the
same bits, in a process that compiled the kernels and in one that loaded them from the cache.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from rotorkernel import CONTINUED, DIVERGED, OK, RESTARTED, ModelParams, static_state, sweep
from rotorkernel.lane_sweep import sweep_lanes

FIELDS = ("section", "final_state", "start_state", "status", "lyapunov", "steps_per_rev", "error_estimate",
          "refined", "converged")
#: A few coarse points with refinement up to 8x: at p = 1.7 the first point of zeta0 = 0.01
#: needs 120 steps per revolution while its neighbours pass at 60 (found by running it).
S = [0.5, 1.0, 2.0, 4.4]
ZETAS = [0.01, 0.05, 0.2]
COARSE = dict(steps_per_rev=60, transient_revs=30, record_revs=5, max_steps_per_rev=480,
              after_divergence="continue")
#: A huge unbalance throws the journal through the wall at s = 1 (test_sweep.py's HUGE).
HUGE = ModelParams(b=1e5)


def _assert_same(a, b, what):
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f"{what}: {f}")
    assert a.status_code == b.status_code and a.steps == b.steps, what


@pytest.fixture(scope="module")
def batch():
    """The three cells of p = 1.7 swept together, and each by the scalar sweep alone."""
    u0 = static_state()
    lanes = sweep_lanes(np.tile(u0, (3, 1)), S, ZETAS, 1.7, **COARSE)
    scalar = [sweep(u0, S, z, 1.7, **COARSE) for z in ZETAS]
    return lanes, scalar


def test_lanes_equal_the_scalar_sweep_bit_for_bit(batch):
    lanes, scalar = batch
    for z, a, b in zip(ZETAS, lanes, scalar):
        _assert_same(a, b, f"zeta0 = {z}")


def test_per_lane_refinement_decision_is_the_scalar_one(batch):
    lanes, scalar = batch
    used = np.array([r.steps_per_rev for r in lanes])
    # the check is real: at one s one lane refined while another passed at the base level
    assert np.any(used[:, 0] > 60) and np.any(used[:, 0] == 60), used
    for a, b in zip(lanes, scalar):
        np.testing.assert_array_equal(a.steps_per_rev, b.steps_per_rev)
        np.testing.assert_array_equal(a.error_estimate, b.error_estimate)
        np.testing.assert_array_equal(a.refined, b.refined)


def test_a_cell_alone_equals_the_cell_in_a_batch(batch):
    lanes, _ = batch
    u0 = static_state()
    for idx in ([2], [2, 0], [1, 1, 0, 2]):
        part = sweep_lanes(np.tile(u0, (len(idx), 1)), S, [ZETAS[i] for i in idx], 1.7, **COARSE)
        for r, i in zip(part, idx):
            _assert_same(r, lanes[i], f"cells {idx}, zeta0 = {ZETAS[i]}")


#: Cells of every closed-form p and two zeta0 in one batch (the mixed lane kernel); at the first s
#: the p = 0.5 cell of zeta0 = 0.2 refines to 480 while others pass at 60 (found by running it).
MIXED_CELLS = [(0.01, 0.5), (0.05, 3.0), (0.2, 1.0), (0.05, 2.0), (0.2, 0.5)]


@pytest.fixture(scope="module")
def mixed():
    u0 = static_state()
    lanes = sweep_lanes(np.tile(u0, (len(MIXED_CELLS), 1)), S, [z for z, _ in MIXED_CELLS],
                        [p for _, p in MIXED_CELLS], **COARSE)
    return lanes, [sweep(u0, S, z, p, **COARSE) for z, p in MIXED_CELLS]


def test_cells_of_different_p_in_one_batch_equal_the_scalar_sweep_bit_for_bit(mixed):
    lanes, scalar = mixed
    used = np.array([r.steps_per_rev for r in lanes])
    assert used[4, 0] > 120 and np.any(used[:, 0] == 60), used  # lanes refine on their own
    for (z, p), a, b in zip(MIXED_CELLS, lanes, scalar):
        _assert_same(a, b, f"zeta0 = {z}, p = {p}")


def test_a_cell_of_a_mixed_batch_alone_and_with_one_p_has_the_same_bits(mixed):
    lanes, _ = mixed
    u0 = static_state()
    pair = sweep_lanes(np.tile(u0, (2, 1)), S, [0.01, 0.2], 0.5, **COARSE)  # the two p = 0.5 cells
    _assert_same(pair[0], lanes[0], "p = 0.5, zeta0 = 0.01")
    _assert_same(pair[1], lanes[4], "p = 0.5, zeta0 = 0.2")


@pytest.mark.parametrize(("p", "message"), [
    ([1.0, 1.7], "p = 1.7 in a batch of cells with different p"),
    ([1.0, 2.0, 3.0], "p has 3 values for 2 cells"),
    ([1.0, float("nan")], "p = nan: the damping exponent must be a finite number > 0"),
])
def test_a_batch_of_different_p_refuses_what_the_mixed_kernel_cannot_do(p, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        sweep_lanes(np.tile(static_state(), (2, 1)), S, [0.01, 0.05], p, **COARSE)


@pytest.mark.parametrize("after", ["continue", "initial"])
def test_divergence_and_restart_per_lane_equal_the_scalar_sweep(after):
    u0 = static_state()
    other = u0.copy()
    other[9] = 0.5
    kw = dict(transient_revs=5, record_revs=3, after_divergence=after)
    s = [1.0, 0.05, 0.05]
    lanes = sweep_lanes(np.array([u0, other]), s, [0.05, 0.2], 3.0, HUGE, restart_states=np.array([other, u0]),
                        restarted=[False, True], **kw)
    follow = CONTINUED if after == "continue" else RESTARTED
    assert list(lanes[0].status) == [DIVERGED, follow, OK]
    for k, (start, restart, z, flag) in enumerate([(u0, other, 0.05, False), (other, u0, 0.2, True)]):
        ref = sweep(start, s, z, 3.0, HUGE, restart_state=restart, restarted=flag, **kw)
        _assert_same(lanes[k], ref, f"lane {k}, after_divergence = {after}")


_BITS = textwrap.dedent("""
    import hashlib, numpy as np
    from rotorkernel import sweep, static_state
    from rotorkernel.lane_sweep import sweep_lanes
    u0 = static_state()
    kw = dict(steps_per_rev=60, transient_revs=30, record_revs=5, max_steps_per_rev=240)
    h = hashlib.sha256()
    runs = sweep_lanes(np.array([u0, u0]), [0.5, 2.0], [0.01, 0.2], 3.0, **kw)
    for r in runs + (sweep(u0, [0.5, 2.0], 0.05, 3.0, **kw),):
        for a in (r.section, r.final_state, r.lyapunov, r.error_estimate):
            h.update(np.ascontiguousarray(a).tobytes())
    bits = h.hexdigest()
""")


def _bits(env=None) -> str:
    out = subprocess.run([sys.executable, "-c", _BITS + "print(bits)"], env=env, check=True,
                         capture_output=True, text=True)
    return out.stdout.strip().splitlines()[-1]


def test_a_fresh_cache_process_gives_the_bits_of_a_cache_loaded_one(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    fresh = _bits(env)  # compiles every kernel it uses
    assert any((tmp_path / "numba").rglob("*.nbc"))
    loaded = _bits(env)  # loads them from that cache
    assert fresh == loaded
    here: dict = {}
    exec(_BITS, here)  # and in this process, whatever its cache held
    assert here["bits"] == fresh


_MODE_BITS = textwrap.dedent("""
    import hashlib, sys, numpy as np
    from rotorkernel import static_state
    from rotorkernel.lane_sweep import sweep_lanes
    u0 = static_state()
    kw = dict(steps_per_rev=60, transient_revs=30, record_revs=5, max_steps_per_rev=120)
    for p in map(float, sys.argv[1:]):
        h = hashlib.sha256()
        for r in sweep_lanes(np.array([u0, u0]), [0.5, 2.0], [0.01, 0.2], p, **kw):
            for a in (r.section, r.final_state, r.lyapunov, r.error_estimate):
                h.update(np.ascontiguousarray(a).tobytes())
        print(p, h.hexdigest())
""")


def _mode_bits(env, *p: float) -> dict[str, str]:
    out = subprocess.run([sys.executable, "-c", _MODE_BITS, *map(str, p)], env=env, check=True,
                         capture_output=True, text=True)
    return dict(line.split() for line in out.stdout.strip().splitlines())


def test_kernels_of_each_mode_compiled_in_their_own_process_keep_their_bits_when_loaded_together(tmp_path):
    """Each power-law mode's lane and attempt kernels compiled alone, in processes that do the same
    things in the same order (so numba's per-process counters agree), into one cache; a process that
    loads them all must run each mode's own code. (With one name for the closures of every mode, the
    kernels of two modes got one symbol, and the loading process ran one mode's code for both.)"""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    alone = {}
    for p in (2.0, 3.0, 1.0):
        alone.update(_mode_bits(env, p))
    assert len(set(alone.values())) == 3
    assert _mode_bits(env, 2.0, 3.0, 1.0) == alone
