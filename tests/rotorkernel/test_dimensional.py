"""An independent physics path: the dimensional machine, integrated in seconds.

Nothing here comes from the dimensionless equations of motion. The machine is
built from physical quantities (kg, N/m, m, Pa s, N (s/m)^p), Newton's law is
written for the housing and the disk, and the oil-film force is obtained by
integrating the short-bearing pressure numerically:

* Reynolds equation of a short bearing (axial pressure gradient dominates), in
  the bearing's fixed frame, journal spinning at +omega about +z (counter-
  clockwise, the same sense in which the unbalance turns):
  d/dz (h^3 dp/dz) = 6 mu omega dh/dtheta + 12 mu dh/dt, with p = 0 at z = +-L/2,
  h(theta) = c - e . n(theta), n = (cos theta, sin theta). Its solution is
  p = (3 mu / h^3) (z^2 - L^2/4) (omega dh/dtheta + 2 dh/dt).
* pi-film: the film is taken over the converging half of the bearing, from the
  widest to the narrowest gap in the direction of rotation (where the wedge
  pressure is positive); the other half is cavitated. The force on the journal
  is F = -integral(p n R dtheta dz), by Gauss-Legendre quadrature in theta and z
  (checked against adaptive scipy quadrature below).
* The journal is massless: the film force balances the shaft force each journal
  carries (half of k2 (X2 - X1), two bearings). F is linear in the journal
  velocity de/dt on a fixed film, so the balance is a 2x2 linear system for
  de/dt, built from three pressure integrations.

The result is scaled by the dimensionless groups computed from their
definitions (s, Pm, Pk, Pr, b, alpha, zeta2, zeta0 with beta^(p-1), gamma) and
compared with ``rotorkernel.trajectory`` revolution by revolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.special import roots_legendre

from rotorkernel import ModelParams, trajectory

G = 9.81  # m/s^2
BETA = 1.0  # m/s, reference velocity of the power-law damper (docs/model.md)
#: Quadrature nodes over the film arc (theta) and the bearing length (z: the
#: pressure is quadratic in z, so 3 Gauss nodes are exact).
N_THETA = 96
N_Z = 3
_TH_NODES, _TH_WEIGHTS = roots_legendre(N_THETA)
_Z_NODES, _Z_WEIGHTS = roots_legendre(N_Z)


@dataclass(frozen=True)
class Machine:
    """The dimensional rotor-bearing-damper machine (SI units)."""

    m2: float = 10.0  # disk mass, kg
    k2: float = 10.0 * 1143.1**2  # shaft stiffness, N/m (omega_n = 1143.1 rad/s)
    c2: float = 460.0  # disk external damping, N s/m
    rho: float = 12.0e-6  # unbalance eccentricity, m
    m0: float = 2.1  # bearing housing mass, kg
    k0: float = 0.48 * 10.0 * 1143.1**2  # housing spring, N/m
    c0: float = 0.0  # damper coefficient, N (s/m)^p
    p: float = 1.0  # damper exponent
    delta: float = 25.0e-6  # radial clearance, m
    R: float = 0.02  # journal radius, m
    L: float = 0.01  # bearing length, m
    mu: float = 0.012  # oil viscosity, Pa s

    @property
    def omega_n(self) -> float:
        return math.sqrt(self.k2 / self.m2)

    def groups(self) -> tuple[ModelParams, float]:
        """(ModelParams, zeta0) from the definitions of the dimensionless groups."""
        root = math.sqrt(self.k2 * self.m2)
        params = ModelParams(
            Pm=self.m0 / self.m2,
            Pk=self.k0 / self.k2,
            Pr=self.m2 * G / (self.k2 * self.delta),
            b=self.rho / self.delta,
            alpha=self.delta**3 * root / (self.mu * self.R * self.L**3),
            zeta2=self.c2 / (2.0 * root),
            gamma=self.delta * self.omega_n / BETA,
        )
        zeta0 = self.c0 * BETA ** (self.p - 1.0) / (2.0 * math.sqrt(self.k0 * self.m0))
        return params, zeta0


def film_arc(ex: float, ey: float) -> tuple[float, float]:
    """The converging half of the film: theta from the widest to the narrowest gap."""
    theta_min_gap = math.atan2(ey, ex)
    return theta_min_gap - math.pi, theta_min_gap


def pressure(m: Machine, omega, ex, ey, vex, vey, theta, z):
    """Short-bearing film pressure (Pa) at (theta, z) for journal offset e and velocity de/dt."""
    c, s = np.cos(theta), np.sin(theta)
    h = m.delta - ex * c - ey * s
    dh_dtheta = ex * s - ey * c
    dh_dt = -vex * c - vey * s
    return 3.0 * m.mu / h**3 * (z * z - 0.25 * m.L**2) * (omega * dh_dtheta + 2.0 * dh_dt)


def film_forces(m: Machine, omega, ex, ey, velocities):
    """Force (N) of the pi-film on the journal for each row (vex, vey) of ``velocities``."""
    a, b = film_arc(ex, ey)
    theta = 0.5 * (b - a) * _TH_NODES + 0.5 * (b + a)
    z = 0.5 * m.L * _Z_NODES
    wt = np.outer(0.5 * (b - a) * _TH_WEIGHTS, 0.5 * m.L * _Z_WEIGHTS)
    th, zz = theta[:, None], z[None, :]
    out = np.empty((len(velocities), 2))
    for i, (vex, vey) in enumerate(velocities):
        pw = pressure(m, omega, ex, ey, vex, vey, th, zz) * wt
        out[i] = -m.R * np.array([np.sum(pw * np.cos(th)), np.sum(pw * np.sin(th))])
    return out


def journal_velocity(m: Machine, omega, ex, ey, shaft_x, shaft_y):
    """de/dt (m/s) from the balance: film force + shaft force on the journal = 0."""
    v = m.delta * omega  # velocity scale for the linear probes (F is exactly linear in de/dt)
    f0, fx, fy = film_forces(m, omega, ex, ey, [(0.0, 0.0), (v, 0.0), (0.0, v)])
    jac = np.column_stack([(fx - f0) / v, (fy - f0) / v])
    return np.linalg.solve(jac, -np.array([shaft_x, shaft_y]) - f0)


def dimensional_rhs(m: Machine, omega):
    """dY/dt for Y = [X0, VX0, Y0, VY0, X2, VX2, Y2, VY2, ex, ey] (m, m/s; t in s)."""

    def f(t, y):
        X0, VX0, Y0, VY0, X2, VX2, Y2, VY2, ex, ey = y
        X1, Y1 = X0 + ex, Y0 + ey
        # each of the two journals carries half of the shaft's elastic force
        sx, sy = 0.5 * m.k2 * (X2 - X1), 0.5 * m.k2 * (Y2 - Y1)
        vex, vey = journal_velocity(m, omega, ex, ey, sx, sy)
        # the film pushes the housing with the reaction of its force on the journal (= shaft force)
        fx, fy = -film_forces(m, omega, ex, ey, [(vex, vey)])[0]
        damp_x = math.copysign(m.c0 * abs(VX0) ** m.p, VX0)
        damp_y = math.copysign(m.c0 * abs(VY0) ** m.p, VY0)
        ub = m.m2 * m.rho * omega**2
        ax0 = (-m.k0 * X0 - damp_x + fx) / m.m0
        ay0 = (-m.k0 * Y0 - damp_y + fy) / m.m0 - G
        ax2 = (-m.c2 * VX2 - m.k2 * (X2 - X1) + ub * math.cos(omega * t)) / m.m2
        ay2 = (-m.c2 * VY2 - m.k2 * (Y2 - Y1) + ub * math.sin(omega * t)) / m.m2 - G
        return [VX0, ax0, VY0, ay0, VX2, ax2, VY2, ay2, vex, vey]

    return f


def to_physical(m: Machine, omega, u):
    """Kernel state (lengths / clearance, d/dtau) -> dimensional state."""
    d, dv = m.delta, m.delta * omega
    x0, vx0, y0, vy0, x2, vx2, y2, vy2, eps, phi = u
    return np.array([x0 * d, vx0 * dv, y0 * d, vy0 * dv, x2 * d, vx2 * dv, y2 * d, vy2 * dv,
                     eps * math.sin(phi) * d, -eps * math.cos(phi) * d])


def observables_physical(m: Machine, omega, y):
    """Rows of dimensional states -> [x0, vx0, y0, vy0, x2, vx2, y2, vy2, ex, ey] / clearance."""
    scale = np.array([1, omega, 1, omega, 1, omega, 1, omega, 1, 1]) * m.delta
    return y / scale


def observables_kernel(u):
    """Kernel rows -> the same observables (the journal offset replaces eps, phi)."""
    eps, phi = u[:, 8], u[:, 9]
    return np.column_stack([u[:, :8], eps * np.sin(phi), -eps * np.cos(phi)])


def dimensional_run(m: Machine, omega, u0, revs):
    """Integrate the machine over ``revs`` revolutions; observables at t = 2 pi k / omega."""
    y0 = to_physical(m, omega, u0)
    t_end = 2.0 * math.pi * revs / omega
    d, dv = m.delta, m.delta * omega
    atol = 1e-12 * np.array([d, dv, d, dv, d, dv, d, dv, d, d])
    sol = solve_ivp(dimensional_rhs(m, omega), (0.0, t_end), y0, method="DOP853", rtol=1e-11,
                    atol=atol, t_eval=2.0 * math.pi * np.arange(revs + 1) / omega)
    assert sol.success, sol.message
    return observables_physical(m, omega, sol.y.T)


#: A state off the bearing wall with every velocity non-zero (kernel variables).
U0 = np.array([0.03, 0.2, -0.40, -0.15, 0.1, 0.3, -1.5, -0.2, 0.5, 1.0])
REVS = 3
#: (p, c0 in N (s/m)^p, s): c0 is chosen so that the damper force is comparable to the
#: housing spring force at the housing velocities of U0 (a few cm/s), so every term of
#: the damper law shapes the trajectory. The study's zeta0 <= 0.2 would make the p = 3
#: damper almost inert ((gamma s)^2 ~ 1e-3), and a wrong exponent would go unseen.
CASES = [(0.5, 40.0, 1.3), (1.0, 900.0, 1.7), (2.0, 3.0e4, 2.35), (3.0, 1.0e6, 1.2)]
#: Steps per revolution of the kernel run: RK4 truncation well below the tolerance
#: (p = 0.5 is not Lipschitz at zero velocity and converges more slowly).
STEPS = {0.5: 9600, 1.0: 2400, 2.0: 2400, 3.0: 2400}
#: Agreement required, in clearances (and clearances per radian for velocities).
#: Measured: 1.2e-7 (p = 0.5), 1.6e-11 (p = 1), 3.1e-9 (p = 2, |v| v is not smooth at
#: v = 0), 1.4e-11 (p = 3); a 1 % error in any one group moves the result by >= 4.6e-4.
TOL = {0.5: 1e-6, 1.0: 1e-9, 2.0: 3e-8, 3.0: 1e-9}


def _kernel_run(params, s, zeta0, p, u0=U0, revs=REVS):
    n = STEPS[p]
    return observables_kernel(trajectory(u0, s, zeta0, p, params, steps_per_rev=n, revs=revs).states[::n])


@pytest.fixture(scope="module")
def runs():
    """Reference runs, one per case: (machine, omega, params, zeta0, observables)."""
    out = {}
    for p, c0, s in CASES:
        m = Machine(c0=c0, p=p)
        omega = s * m.omega_n
        params, zeta0 = m.groups()
        out[p] = (s, params, zeta0, dimensional_run(m, omega, U0, REVS))
    return out


def test_quadrature_matches_adaptive_scipy():
    """The Gauss-Legendre film force equals scipy.integrate.quad over the same arc, wide and tight gaps."""
    m = Machine()
    omega = 1.5 * m.omega_n
    for eps, ang, v in [(0.3, -2.0, (0.01, -0.02)), (0.85, 0.7, (-0.03, 0.01)), (0.95, 2.5, (0.0, 0.0))]:
        ex, ey = eps * m.delta * math.cos(ang), eps * m.delta * math.sin(ang)
        a, b = film_arc(ex, ey)
        ref = []
        for comp in (np.cos, np.sin):
            def integrand(th):
                # z integral by adaptive quadrature too
                return quad(lambda z: pressure(m, omega, ex, ey, *v, th, z), -m.L / 2, m.L / 2,
                            epsabs=0, epsrel=1e-13)[0] * comp(th)
            ref.append(-m.R * quad(integrand, a, b, epsabs=0, epsrel=1e-12, limit=400)[0])
        got = film_forces(m, omega, ex, ey, [v])[0]
        np.testing.assert_allclose(got, ref, rtol=1e-9)


def test_film_pressure_positive_on_the_arc_of_a_steady_journal():
    """With no squeeze the pi-film arc is exactly where the pressure is positive."""
    m = Machine()
    ex, ey = 0.6 * m.delta * math.cos(-1.0), 0.6 * m.delta * math.sin(-1.0)
    a, b = film_arc(ex, ey)
    th = np.linspace(a, a + 2 * math.pi, 720, endpoint=False)[1:]
    p = pressure(m, m.omega_n, ex, ey, 0.0, 0.0, th, 0.0)
    inside = th < b - 1e-9
    outside = th > b + 1e-9
    assert np.all(p[inside] > 0) and np.all(p[outside] < 0)


def test_groups_of_the_machine():
    """The machine's groups by their definitions; the defaults of the study follow from it."""
    m = Machine(c0=900.0, p=1.0)
    params, zeta0 = m.groups()
    assert params.gamma == pytest.approx(0.0285775, rel=1e-6)
    assert params.Pr == pytest.approx(0.3003, abs=1e-4)
    assert zeta0 == pytest.approx(900.0 / (2.0 * math.sqrt(m.k0 * m.m0)))


@pytest.mark.parametrize("p", [c[0] for c in CASES])
def test_kernel_matches_dimensional_machine(runs, p):
    s, params, zeta0, ref = runs[p]
    got = _kernel_run(params, s, zeta0, p)
    assert np.all(np.isfinite(got))
    err = np.abs(got - ref).max()
    assert err < TOL[p], err
    # the comparison is sensitive: the trajectory moved by far more than the tolerance
    assert np.abs(ref[-1] - ref[0]).max() > 1e4 * TOL[p]


GROUPS = ["Pm", "Pk", "Pr", "b", "alpha", "zeta2", "gamma", "zeta0", "s"]


@pytest.mark.parametrize("group", GROUPS)
def test_each_group_is_resolved(runs, group):
    """A 1 % error in any one group (the p = 3 and p = 0.5 cases) breaks the agreement.

    So a wrong definition of any group in docs/model.md (a missing factor, a
    swapped mass, R for L) cannot hide behind the tolerance of the comparison.
    """
    for p in (3.0, 0.5):
        s, params, zeta0, ref = runs[p]
        if group == "zeta0":
            zeta0 *= 1.01
        elif group == "s":
            s *= 1.01
        else:
            params = replace(params, **{group: getattr(params, group) * 1.01})
        err = np.abs(_kernel_run(params, s, zeta0, p) - ref).max()
        assert err > 10 * TOL[p], (group, p, err)
