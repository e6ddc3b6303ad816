"""Fourth-order convergence of the kernel's fixed-step RK4."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from rotorkernel import ModelParams, static_state, trajectory

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference import integrate_reference  # noqa: E402

PARAMS = ModelParams()
REVS = 2
OFF_WALL = np.array([0.02, 0.01, -0.40, -0.01, 0.1, 0.05, -1.5, 0.02, 0.5, 1.0])


def _error(u0, s, zeta0, p, n, ref_end):
    end = trajectory(u0, s, zeta0, p, PARAMS, steps_per_rev=n, revs=REVS).states[-1]
    d = np.abs(end - ref_end)
    # phi is compared through its value (it is only 2 revolutions, no wrap-around issue)
    return d.max()


# Analytic power laws only (p = 1, 3): |v|^p sgn(v) for p = 0.5, 1.7, 2 is not C^4 at v = 0,
# so RK4 loses order at every velocity reversal there. Measured ratios: 15.5 .. 16.2.
@pytest.mark.parametrize("start", ["static", "off_wall"])
@pytest.mark.parametrize("s,zeta0,p", [(1.2, 0.05, 3.0), (2.35, 0.05, 1.0), (4.4, 0.05, 1.0),
                                       (0.4, 0.2, 1.0), (2.35, 0.05, 3.0)])
def test_fourth_order(s, zeta0, p, start):
    u0 = static_state() if start == "static" else OFF_WALL
    ref_end = integrate_reference(u0, s, zeta0, p, PARAMS, REVS, rtol=1e-13, atol=1e-14)[-1]
    e100 = _error(u0, s, zeta0, p, 100, ref_end)
    e200 = _error(u0, s, zeta0, p, 200, ref_end)
    # well above the reference's and round-off's ~1e-12
    assert e200 > 1e-9, e200
    assert 12.0 <= e100 / e200 <= 20.0, (e100, e200, e100 / e200)
