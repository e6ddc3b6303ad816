"""The data of a continuation: its settings, branch points, bifurcations and branches.

Shared by :mod:`rotorkernel.continuation` (which follows branches) and
:mod:`rotorkernel.bifurcations` (which detects and locates crossings on them),
so that neither imports the other's caller. Nothing here knows about the rotor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .newton import tangent


@dataclass(frozen=True)
class ContinuationSettings:
    """Numerics of one continuation run.

    Attributes
    ----------
    s_min, s_max : the branch stops where s leaves [s_min, s_max] (the end point is solved at the bound).
    ds, ds_min, ds_max : first, smallest and largest arclength step in (x, s). The default ds_max 0.1
        (twice the paper's s-grid step) is the rotor's at p < 1; for its smooth exponents
        :func:`rotorkernel.branches.continuation_settings` allows more (docs/orbits.md, "Measured").
    max_points : most points on one branch.
    tolerance : max-norm of f^k(x) - x a point must meet.
    s_tolerance : |s_hi - s_lo| of the bracket a bifurcation is located to.
    max_turn : largest angle (radians) between consecutive tangents.
    unstable_span : stop a branch ("left-stable") once it has run this far in s (summed |ds|)
        since its last stable point, or since its first point if none was stable; None: never.
    s_step_max : largest advance in s of one step's predictor (the arclength is shortened to it along
        the tangent; the corrector then moves normal to the tangent, by second order in the step);
        None: only ds_max bounds it.
    """

    s_min: float
    s_max: float
    ds: float = 0.02
    ds_min: float = 1e-5
    ds_max: float = 0.1
    max_points: int = 2000
    tolerance: float = 1e-10
    s_tolerance: float = 1e-3
    max_turn: float = 0.3
    unstable_span: float | None = None
    s_step_max: float | None = None


@dataclass(frozen=True)
class BranchPoint:
    """One fixed point of f^period on a branch.

    Attributes
    ----------
    s : the parameter.
    state : the point (the map's coordinates; rotor wrappers give the model's state layout).
    multipliers : (n,) complex eigenvalues of the Jacobian of f^period, largest modulus first.
    stable : all multipliers inside the unit circle.
    tangent : (n + 1,) unit tangent of the branch in (x, s), in the map's coordinates.
    bordered : (n, n + 1) [J - I, dG/ds] at the point (the map's coordinates), which the
        corrector of the next points reuses as its chord matrix.
    """

    s: float
    state: np.ndarray
    multipliers: np.ndarray
    stable: bool
    tangent: np.ndarray = field(repr=False)
    bordered: np.ndarray | None = field(default=None, repr=False)


@dataclass(frozen=True)
class Bifurcation:
    """A multiplier crossing the unit circle on a branch.

    Attributes
    ----------
    s : located parameter value (interpolated inside ``bracket``).
    type : "period-doubling" (real, through -1), "neimark-sacker" (complex pair), "fold" (through +1).
    period : period of the branch it lies on.
    multiplier : the critical multiplier at the bracket end nearer the crossing (Im >= 0).
    rotation_number : arg(multiplier) / 2 pi for a Neimark-Sacker point, NaN otherwise.
    bracket : (s_lo, s_hi), the two solved points the crossing lies between; |s_hi - s_lo| <= s_tolerance
        unless ``located`` is False.
    located : the bracket met the s tolerance.
    state : the point at ``s`` (linear interpolation between the bracket ends).
    index : the branch point after which it lies.
    """

    s: float
    type: str
    period: int
    multiplier: complex
    rotation_number: float
    bracket: tuple[float, float]
    located: bool
    state: np.ndarray = field(repr=False)
    index: int = -1


@dataclass(frozen=True)
class Branch:
    """A continued branch: its points in continuation order, the bifurcations on it, why it stopped."""

    period: int
    points: tuple[BranchPoint, ...]
    bifurcations: tuple[Bifurcation, ...]
    stop: str

    @property
    def s(self) -> np.ndarray:
        """The points' parameter values."""
        return np.array([pt.s for pt in self.points])

    def stable_intervals(self) -> list[tuple[float, float]]:
        """The s-intervals of stable stretches, cut at the located bifurcations (in continuation order)."""
        out: list[tuple[float, float]] = []
        start = None
        for i, pt in enumerate(self.points):
            if pt.stable and start is None:
                start = pt.s if i == 0 else self._boundary(i - 1)
            if not pt.stable and start is not None:
                out.append(tuple(sorted((start, self._boundary(i - 1)))))
                start = None
        if start is not None:
            out.append(tuple(sorted((start, self.points[-1].s))))
        return out

    def _boundary(self, i: int) -> float:
        """Where stability changes between points i and i + 1: the bifurcation there, else the midpoint."""
        for b in self.bifurcations:
            if b.index == i:
                return b.s
        return 0.5 * (self.points[i].s + self.points[i + 1].s)


def make_point(x, s, jac, g_s, previous) -> BranchPoint:
    """A branch point from a solved (x, s), its Jacobian and dG/ds; tangent oriented along ``previous``."""
    mu = np.linalg.eigvals(jac)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    return BranchPoint(float(s), np.array(x), mu, bool(np.max(np.abs(mu)) < 1.0),
                       tangent(jac, g_s, previous), np.hstack([jac - np.eye(jac.shape[0]), g_s[:, None]]))
