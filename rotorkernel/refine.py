"""Per-point step refinement: one point integrated at the coarsest step count that passes.

The rule (one rule for every kernel that integrates a point):

* levels n = steps_per_rev, 2n, 4n, ... while n <= max_steps_per_rev;
* an attempt at level n integrates the point (transient, record and the
  Lyapunov companion) from the point's own start state;
* the error estimate of an attempt that did not diverge: from its final state
  (end of the record, forcing phase tau = 0) integrate one revolution with n
  steps and one with 2n steps; err = max over x0, y0, x2, y2, eps of the
  absolute difference (clearance units), inf if either revolution diverged;
* the same estimate is taken at the transient's checkpoints, revolution
  CHECK_FIRST and every CHECK_EVERY after it, before the Lyapunov companion
  starts (revolutions 100, 500 and 900 of the default 1000); an attempt that misses
  the tolerance at a checkpoint stops there, unless it is the last level;
* an attempt passes if it did not diverge and its estimate met the tolerance
  at every checkpoint and at the end; the first passing level is kept;
* if no level passes: the point is DIVERGED if the last attempt diverged,
  otherwise the last attempt is kept with its err > tolerance (unconverged);
* the error recorded is the end's estimate, or the largest checkpoint's where
  one missed the tolerance (so err <= tolerance exactly when the attempt passed).

The outcome depends only on the start state, s and the numerics, so a sweep
stays bitwise independent of how it is segmented. docs/model.md says why the
check is one revolution from the final state and what it does not catch.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# the refinement defaults live in the numba-free defaults module (the study schema reads them there);
# kernels and docs name them as refine's
from .defaults import AFTER_DIVERGENCE, AFTER_DIVERGENCE_CHOICES, MAX_STEPS_PER_REV, TOLERANCE
from .lyapunov import benettin_for
from .params import IEPS, IX0, IX2, IY0, IY2
from .revolution import advance, load_state, revolution, store_state
from .status import DIVERGED, OK

#: State components the error estimate compares (positions and eps; velocities
#: and phi are left out: phi is unbounded and carries no physical error scale).
ERROR_VARS = (IX0, IY0, IX2, IY2, IEPS)

#: The transient's checkpoints: at revolution CHECK_FIRST and every CHECK_EVERY after it, before the
#: Lyapunov companion starts (100, 500 and 900 of the default 1000). A checkpoint costs 3 revolutions
#: (one at n, one at 2n steps), 0.8 % of a default point for its three. On the paper study
#: (scripts/measure_checkpoints.py, results/numerics/checkpoints_paper.txt) no point's outcome changes,
#: and stopping failing attempts at these three saves 73 % of their steps, against 73 % with a
#: checkpoint every 100 revolutions (2.4 % per point) and 45 % with the first alone: most failing
#: attempts, and the costliest (near the wall at low s), miss the tolerance by revolution 100.
CHECK_FIRST = 100
CHECK_EVERY = 400

#: Benettin's method on the stroboscopic map (one RK4 revolution per iteration).
benettin_revolution = benettin_for(revolution)


def step_levels(steps_per_rev: int, max_steps_per_rev: int) -> int:
    """How many refinement levels steps_per_rev x 2^k stay <= ``max_steps_per_rev`` (>= 1)."""
    if int(max_steps_per_rev) != max_steps_per_rev or max_steps_per_rev < steps_per_rev:
        raise ValueError(f"max_steps_per_rev = {max_steps_per_rev!r}: must be an integer >= "
                         f"steps_per_rev = {steps_per_rev}")
    levels = 1
    while steps_per_rev << levels <= max_steps_per_rev:
        levels += 1
    return levels


@njit(cache=True, nogil=True, error_model="numpy")
def step_error(u, n, fc, fs, fc2, fs2, c, p, mode):
    """One revolution from ``u`` with n and with 2n steps: max abs difference of x0, y0, x2, y2, eps."""
    a, st_a = advance(u, 1, n, fc, fs, c, p, mode)
    b, st_b = advance(u, 1, 2 * n, fc2, fs2, c, p, mode)
    if st_a != OK or st_b != OK:
        return np.inf
    err = 0.0
    for i in ERROR_VARS:
        err = max(err, abs(a[i] - b[i]))
    return err


@njit(cache=True, nogil=True, error_model="numpy")
def attempt(u0, n, fc, fs, fc2, fs2, c, p, mode, transient, record, d0, warmup, direction, tolerance, last,
            orbit, work):
    """Integrate one point at ``n`` steps per revolution from ``u0``; returns (status, state, exponent, check).

    The first ``transient - warm`` revolutions run alone, with the error check
    (:func:`step_error`, forcing tables ``fc2``/``fs2`` for 2n) at the
    checkpoints (module docstring); over the last ``warm = min(warmup, transient)`` and
    the ``record`` recorded revolutions Benettin's companion runs alongside
    (``d0 <= 0``: none, and ``warm = 0``). ``check``: the largest checkpoint
    estimate above ``tolerance``, 0.0 if none missed it. One that missed it
    stops the attempt there (``state`` is the checkpoint's, nothing is
    recorded) unless ``last``. ``orbit`` (record, 10) receives the section;
    ``work`` is (4, 10) scratch.
    """
    warm = min(warmup, transient) if d0 > 0.0 else 0
    alone = transient - warm
    u = u0
    done = 0
    check = 0.0
    for r in range(CHECK_FIRST, alone, CHECK_EVERY):
        u, st = advance(u, r - done, n, fc, fs, c, p, mode)
        done = r
        if st != OK:
            return st, u, np.nan, check
        e = step_error(u, n, fc, fs, fc2, fs2, c, p, mode)
        if not e <= tolerance:
            check = max(check, e)
            if not last:
                return OK, u, np.nan, check
    u, st = advance(u, alone - done, n, fc, fs, c, p, mode)
    if st != OK:
        return st, u, np.nan, check
    x = work[0]
    store_state(u, x)
    st, lyap = benettin_revolution((n, fc, fs, c, p, mode), x, warm, record, d0, direction, orbit,
                                     work[1], work[2], work[3])
    return st, load_state(x), lyap, check


@njit(cache=True, nogil=True, error_model="numpy")
def refined_point(u0, n0, levels, fc_all, fs_all, offsets, c, p, mode, transient, record, d0, warmup,
                  direction, tolerance, orbit, work):
    """Apply the refinement rule (module docstring) to one point from ``u0``.

    Level k uses the forcing table ``fc_all[offsets[k]:offsets[k + 1]]`` (``offsets``
    covers ``levels + 1`` levels: the error check of the last level needs 2n).
    Returns (status, final state, exponent, steps per revolution used, error estimate);
    the error estimate is NaN when the kept attempt diverged.
    """
    n = n0
    for k in range(levels):
        fc = fc_all[offsets[k]:offsets[k + 1]]
        fs = fs_all[offsets[k]:offsets[k + 1]]
        fc2 = fc_all[offsets[k + 1]:offsets[k + 2]]
        fs2 = fs_all[offsets[k + 1]:offsets[k + 2]]
        last = k == levels - 1
        st, u, lyap, check = attempt(u0, n, fc, fs, fc2, fs2, c, p, mode, transient, record, d0, warmup,
                                     direction, tolerance, last, orbit, work)
        err = np.nan
        if st == OK and (last or check == 0.0):
            err = max(step_error(u, n, fc, fs, fc2, fs2, c, p, mode), check)
            if err <= tolerance:
                return st, u, lyap, n, err
        if last:
            return st, u, lyap, n, err
        n *= 2
    return DIVERGED, u0, np.nan, n, np.nan
