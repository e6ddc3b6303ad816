"""The kernels' defaults that a study file can change, in a module without numba.

The study schema (``pipeline.study``) takes its defaults and limits from here, so that a study
is read, checked and refused without importing numba or any kernel. The kernel modules that use
these values import them from here too: :mod:`rotorkernel.refine` (step refinement),
:mod:`rotorkernel.attractors` (the census's continued records) and :mod:`rotorkernel.branches`
(periodic-orbit branches).
"""

from __future__ import annotations

#: Default largest step count of refinement: 128 x the published 600 steps per
#: revolution; the worst false divergence probed in the published study at 600
#: steps needed 38400 (zeta0 = 0.2, p = 1, s = 5.6), so one level to spare.
MAX_STEPS_PER_REV = 76800
#: Default error tolerance (clearance units, on x0, y0, x2, y2 and eps): the
#: published study states an error tolerance below 1e-4 for its RK4.
TOLERANCE = 1e-4
#: Where the chain goes on after a point that diverged at every level:
#: "continue" from that point's start state (the last good state; status
#: CONTINUED), or "initial": restart from the study's initial state (RESTARTED).
AFTER_DIVERGENCE_CHOICES = ("continue", "initial")
#: The default for studies (the study schema takes it from here).
AFTER_DIVERGENCE = "continue"
#: Revolutions a periodic record is continued to see whether it visits another record of the same
#: period. 8000: the slow 2-band torus at zeta0 = 0.05, p = 2, s = 3.0 (rotorkernel.attractors'
#: docstring) changes the size of its 100-revolution windows over ~1000-2000 revolutions, and an
#: 8000-revolution orbit of one start passes within 3.1e-4 of all four others.
DEFAULT_EXTEND_REVS = 8000
#: Largest step count a stretch of a branch is refined to for a failing check (3 doublings of the
#: published 600; a stalled stretch may go to the sweep's 76800, rotorkernel.stretches). Above it,
#: at p = 0.5, the multipliers' n/2n floor decides as much as the step count and each stretch
#: costs 16 to 128 times more (with the sweep's limit the p = 0.5 cells at zeta0 0.01 and 0.02
#: took 320 and 270 s, against 161 and 138 s with whole branches refined to 4800).
BRANCH_MAX_STEPS_PER_REV = 4800
