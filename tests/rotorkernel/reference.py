"""Independent reference for the rotor-bearing-damper model (test helper, not a test file).

The right-hand side is written again from the model equations in plain Python
floats (it deliberately does not import ``rotorkernel.model``), and integrated
with scipy's adaptive DOP853 at tight tolerances. The kernel's fixed-step RK4
must agree with it to RK4's truncation error.

State order: [x0, x0', y0, y0', x2, x2', y2, y2', eps, phi], prime = d/dtau.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def _power(v: float, p: float) -> float:
    """sgn(v) |v|^p."""
    return math.copysign(abs(v) ** p, v)


def make_rhs(s: float, zeta0: float, p: float, params):
    """du/dtau as a function ``f(tau, u)`` for scipy, from the equations of motion."""
    Pm, Pk, Pr, b = params.Pm, params.Pk, params.Pr, params.b
    alpha, zeta2, gamma = params.alpha, params.zeta2, params.gamma
    C = (2.0 * zeta0 / s) * math.sqrt(Pk / Pm) * (gamma * s) ** (p - 1.0)
    s2 = s * s
    pi = math.pi

    def f(tau, u):
        x0, vx0, y0, vy0, x2, vx2, y2, vy2, eps, phi = (float(v) for v in u)
        sphi, cphi = math.sin(phi), math.cos(phi)
        dx = x2 - x0
        dy = y2 - y0
        gx = x2 - x0 - eps * sphi
        gy = y2 - y0 + eps * cphi
        V = dx * sphi - dy * cphi - eps
        W = dx * cphi + dy * sphi
        D = pi**2 * (1.0 + 2.0 * eps**2) - 16.0 * eps**2
        q = 1.0 - eps**2
        ax0 = -C * _power(vx0, p) - Pk / (Pm * s2) * x0 + gx / (2.0 * Pm * s2)
        ay0 = -C * _power(vy0, p) - Pk / (Pm * s2) * y0 + gy / (2.0 * Pm * s2) - Pr / s2
        ax2 = -(2.0 * zeta2 / s) * vx2 - gx / s2 + b * math.cos(tau)
        ay2 = -(2.0 * zeta2 / s) * vy2 - gy / s2 + b * math.sin(tau) - Pr / s2
        deps = alpha * (pi * q**2.5 * V + 4.0 * eps * q**2 * W) / (s * D)
        dphi = 0.5 + alpha * (4.0 * eps * q**2 * V + pi * (1.0 + 2.0 * eps**2) * q**1.5 * W) / (s * eps * D)
        return [vx0, ax0, vy0, ay0, vx2, ax2, vy2, ay2, deps, dphi]

    return f


def integrate_reference(u0, s, zeta0, p, params, revs, rtol=1e-11, atol=1e-12, dense=False):
    """Integrate from tau = 0 over ``revs`` revolutions with DOP853.

    Returns the states at tau = 2 pi k, k = 0..revs, as an array (revs + 1, 10);
    with ``dense=True`` returns scipy's dense-output solution object instead.
    """
    f = make_rhs(float(s), float(zeta0), float(p), params)
    t_end = 2.0 * math.pi * revs
    t_eval = None if dense else 2.0 * math.pi * np.arange(revs + 1)
    sol = solve_ivp(f, (0.0, t_end), np.asarray(u0, dtype=float), method="DOP853",
                    rtol=rtol, atol=atol, t_eval=t_eval, dense_output=dense)
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    if dense:
        return sol.sol
    return sol.y.T.copy()
