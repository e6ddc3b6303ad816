"""Model parameters, the state layout and the initial state.

All quantities are dimensionless (see ``docs/model.md``): lengths in units of
the bearing radial clearance, time as the rotor angle tau = omega * t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

#: Names of the 10 state variables, in the order the kernels use. ``v*`` are
#: derivatives with respect to tau; ``eps`` is the journal eccentricity ratio,
#: ``phi`` the (unbounded) attitude angle in radians.
STATE_VARS = ("x0", "vx0", "y0", "vy0", "x2", "vx2", "y2", "vy2", "eps", "phi")
N_STATE = len(STATE_VARS)

#: Index of each state variable in a state vector.
IX0, IVX0, IY0, IVY0, IX2, IVX2, IY2, IVY2, IEPS, IPHI = range(N_STATE)

# Rest state at s -> 0 quoted by the published study (housing and disk centre / clearance).
STATIC_Y0 = -0.42
STATIC_Y2 = -1.72
# The rest state has the journal on the bearing wall (eps = 1), where the oil-film
# model is singular; the sweep starts just inside it (our choice, configurable).
STATIC_EPS = 0.99


@dataclass(frozen=True)
class ModelParams:
    """Dimensionless groups of the rotor-bearing-damper model (defaults: published study).

    Attributes
    ----------
    Pm : mass ratio m0/m2 (bearing housing over disk).
    Pk : stiffness ratio k0/k2 (housing spring over shaft).
    Pr : gravity parameter m2 g / (k2 delta).
    b : unbalance rho/delta.
    alpha : bearing parameter delta^3 sqrt(k2 m2) / (mu R L^3).
    zeta2 : rotor (disk) external damping ratio c2 / (2 sqrt(k2 m2)).
    gamma : velocity scale of the power-law damper, delta omega_n / beta
        (delta = 0.025 mm, omega_n = 1143.1 rad/s, beta = 1 m/s).
    """

    Pm: float = 0.2
    Pk: float = 0.5
    Pr: float = 0.3
    b: float = 0.5
    alpha: float = 0.735
    zeta2: float = 0.02
    gamma: float = 0.0285775

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"ModelParams.{f.name} = {value!r}: must be a finite number")
        for name in ("Pm", "Pk", "alpha", "gamma"):
            if getattr(self, name) <= 0:
                raise ValueError(
                    f"ModelParams.{name} = {getattr(self, name)!r}: must be > 0 "
                    "(it divides or scales the equations of motion)"
                )
        for name in ("Pr", "b", "zeta2"):
            if getattr(self, name) < 0:
                raise ValueError(f"ModelParams.{name} = {getattr(self, name)!r}: must be >= 0")

    def as_dict(self) -> dict[str, float]:
        """The groups as a plain ``{name: float}`` mapping (for stores and manifests)."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}


def static_state(eps0: float = STATIC_EPS, phi0: float = 0.0) -> np.ndarray:
    """The published "static state": housing and disk at rest, journal at (eps0, phi0).

    Returns a float64 array of length 10 in :data:`STATE_VARS` order.
    """
    if not 0.0 < eps0 < 1.0:
        raise ValueError(f"eps0 = {eps0!r}: must lie in (0, 1), the oil-film model's domain")
    u = np.zeros(N_STATE)
    u[IY0] = STATIC_Y0
    u[IY2] = STATIC_Y2
    u[IEPS] = eps0
    u[IPHI] = phi0
    return u
