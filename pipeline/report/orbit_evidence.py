"""What the stored orbits say at a grid point, and the small-torus reading at the published onsets.

Evidence at a grid point s of a cell, from the store only (:mod:`pipeline.report.orbit_data`):

- the nearest point in s of each stored branch; a branch speaks for s when that point is within
  :data:`NEAREST_DS` (the largest advance in s of one continuation step, so a branch that passes
  s has one that near). Of those, a stable orbit is named first, then the lowest period, then the nearest;
- its largest multiplier modulus, and for a stable orbit whether the sweep's transient was too
  short to reach it: an offset of the orbit's size decays over the transient to
  ``max|mu| ** transient_revs * size``; the transient is slow when that is above the classifier's
  recurrence tolerance of a small attractor, ``max(rtol * size_floor, atol)`` (a point spiralling
  in that far from its orbit does not recur within it, so it is not labelled periodic);
- the nearest located bifurcation on that branch;
- the attractor's size relative to the orbit: the spread in x2 of the upward sweep's section
  record at s divided by the orbit's x2 peak-to-peak over its period. x2 (the rotor's horizontal
  displacement), because the orbit size the published study quotes ("about 1" for the T-periodic
  motion of its Fig. 14) is one; the orbits' y2 peak-to-peak agrees with it to 1e-4 on the paper's
  whirls, so the choice hardly matters, but it is this one everywhere.

The small-torus reading: at each published onset (an end of a published periodic range inside
Table 1's window, next to motion the paper calls not periodic), the ratio on the grid point just
inside the range and the one just outside. One threshold T on the ratio explains the onsets if
every inside ratio is below T and every outside one at or above it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rotorkernel.branches import S_STEP_MAX
from rotorkernel.classify import Label
from rotorkernel.params import IX2

from .orbit_data import CellOrbits

#: Farthest a branch point may lie from a grid point in s and still speak for it: the
#: continuation's largest advance in s of one step (rotorkernel.branches.S_STEP_MAX).
NEAREST_DS = S_STEP_MAX
#: The state variable of the attractor's spread and the orbit's size (module docstring), and its
#: column in the store's ``point_size``.
SIZE_VAR, SIZE_STATE_INDEX, SIZE_COLUMN = "x2", IX2, 0
#: How the bifurcation types read in text.
TYPE_TEXT = {"period-doubling": "period doubling", "neimark-sacker": "Neimark–Sacker", "fold": "fold"}


def label_text(code: int) -> str:
    """A label code as the tables write it (``quasi-periodic``)."""
    return Label(int(code)).name.lower().replace("_", "-")


@dataclass(frozen=True)
class OrbitEvidence:
    """What the stored orbits say at one grid point (module docstring). ``case``: ``stable orbit``,
    ``unstable orbit`` or ``no orbit``; NaN / None where there is nothing to name."""

    s: float
    case: str
    period: int
    max_mu: float
    nearest_s: float
    bifurcation: tuple[str, float] | None
    spread: float
    size: float
    label: str
    slow: bool
    transient_revs: int
    tolerance: float
    max_period: int

    @property
    def distance(self) -> float:
        return abs(self.nearest_s - self.s)

    @property
    def ratio(self) -> float:
        """The attractor's x2 spread over the orbit's x2 peak-to-peak (NaN without an orbit)."""
        return self.spread / self.size if self.case != "no orbit" and self.size > 0 else math.nan

    def text(self) -> str:
        if self.case == "no orbit":
            out = f"no orbit of period ≤ {self.max_period} on the continued branches"
            if not math.isnan(self.nearest_s):
                out += f" (nearest branch point s = {self.nearest_s:.4f}, Δs = {self.distance:.4f})"
            return out
        m = f"max|μ| = {self.max_mu:.3f}"
        if self.case == "stable orbit":
            left = self.max_mu ** self.transient_revs * self.size
            head = (f"stable period-{self.period} orbit, slow transient ({m}: an offset of the orbit's size decays "
                    f"to {left:.1e} over the sweep's {self.transient_revs}-revolution transient, above the periodic "
                    f"label's tolerance {self.tolerance:.0e})" if self.slow
                    else f"stable period-{self.period} orbit ({m})")
        else:
            head = f"period-{self.period} orbit unstable here ({m})"
        out = f"{head}; nearest branch point s = {self.nearest_s:.4f} (Δs = {self.distance:.4f})"
        if self.bifurcation is not None:
            out += f"; nearest bifurcation on it: {TYPE_TEXT[self.bifurcation[0]]} at s = {self.bifurcation[1]:.3f}"
        if math.isfinite(self.ratio):
            out += (f"; the attractor ({self.label}) is {100 * self.ratio:.1f} % of the orbit's size "
                    f"({SIZE_VAR}: {self.spread:.3g} of {self.size:.3g})")
        return out

    def as_json(self) -> dict:
        def num(x):
            return None if not math.isfinite(x) else float(x)
        return {"s": self.s, "case": self.case, "period": self.period or None, "max_abs_multiplier": num(self.max_mu),
                "nearest_branch_s": num(self.nearest_s), "distance": num(self.distance) if self.period else None,
                "nearest_bifurcation": None if self.bifurcation is None else
                {"type": self.bifurcation[0], "s": self.bifurcation[1]},
                "attractor": self.label, "attractor_spread_x2": num(self.spread), "orbit_size_x2": num(self.size),
                "size_ratio": num(self.ratio), "slow_transient": self.slow, "text": self.text()}


@dataclass(frozen=True)
class EvidenceSettings:
    """What the evidence needs from the study: the sweep's transient revolutions, the classifier's
    recurrence tolerance of a small attractor (clearance units, module docstring), the longest period."""

    transient_revs: int
    tolerance: float
    max_period: int


@dataclass(frozen=True)
class OrbitInputs:
    """The comparison's orbit inputs: each cell's stored orbits ((iz, ip) -> CellOrbits or None) and settings."""

    cells: dict
    settings: EvidenceSettings


def _nearest(orbits: CellOrbits, s: float):
    """(speaks, branch, point index): the branch that speaks for s (module docstring) with ``speaks``
    True, else the nearest point of any branch; (False, None, None) without branches."""
    near = []
    for br in orbits.branches:
        if br.s.size == 0:
            continue
        j = int(np.argmin(np.abs(br.s - s)))
        d = abs(float(br.s[j]) - s)
        near.append(((not bool(br.stable[j]), br.period, d, br.slot), d, br, j))
    inside = [c for c in near if c[1] <= NEAREST_DS]
    if inside:
        c = min(inside, key=lambda c: c[0])
        return True, c[2], c[3]
    if near:
        c = min(near, key=lambda c: (c[1], c[2].slot))
        return False, c[2], c[3]
    return False, None, None


def point_evidence(orbits: CellOrbits, s: float, section: np.ndarray, code: int,
                   settings: EvidenceSettings) -> OrbitEvidence:
    """The evidence at grid point ``s``; ``section`` (R, 10) the upward sweep's record there, ``code`` its label."""
    x = section[:, SIZE_STATE_INDEX]
    x = x[np.isfinite(x)]
    spread = float(np.ptp(x)) if x.size else math.nan
    speaks, br, j = _nearest(orbits, s)
    common = dict(s=float(s), spread=spread, label=label_text(code), transient_revs=settings.transient_revs,
                  tolerance=settings.tolerance, max_period=settings.max_period)
    if not speaks:
        nearest = math.nan if br is None else float(br.s[j])
        return OrbitEvidence(case="no orbit", period=0, max_mu=math.nan, nearest_s=nearest, bifurcation=None,
                             size=math.nan, slow=False, **common)
    mu, size = float(br.max_mu[j]), float(br.size[j, SIZE_COLUMN])
    stable = bool(br.stable[j])
    bifs = orbits.on_branch(br.slot)
    bif = min(bifs, key=lambda b: abs(b.s - s)) if bifs else None
    return OrbitEvidence(case="stable orbit" if stable else "unstable orbit", period=br.period, max_mu=mu,
                         nearest_s=float(br.s[j]), bifurcation=None if bif is None else (bif.type, bif.s),
                         size=size, slow=stable and mu ** settings.transient_revs * size > settings.tolerance,
                         **common)


# ------------------------------------------------------------------------- onsets
@dataclass(frozen=True)
class Onset:
    """A published onset: the range ``begins`` or ``ends`` at ``edge``, the evidence just inside and outside."""

    zeta0: float
    p: float
    edge: float
    side: str
    inside: OrbitEvidence
    outside: OrbitEvidence

    def as_json(self) -> dict:
        return {"zeta0": self.zeta0, "p": self.p, "edge": self.edge, "side": self.side,
                "inside": self.inside.as_json(), "outside": self.outside.as_json()}


def cell_onsets(zeta0: float, p: float, published, s: np.ndarray, window, evidence: list[OrbitEvidence],
                eps: float) -> list[Onset]:
    """The onsets of one cell's published ranges; ``s`` and ``evidence`` the grid points inside the window."""
    out = []
    for a, b in published:
        for edge, side, step in ((a, "begins", -1), (b, "ends", +1)):
            if abs(edge - window[0]) <= eps or abs(edge - window[1]) <= eps:
                continue  # an end of the window, not an onset
            i = int(np.argmin(np.abs(s - edge)))
            if abs(s[i] - edge) <= eps and 0 <= i + step < s.size:
                out.append(Onset(float(zeta0), float(p), float(edge), side, evidence[i], evidence[i + step]))
    return out


@dataclass(frozen=True)
class Threshold:
    """The best single threshold on the ratio: ``explained`` of ``n`` onsets have inside < T <= outside."""

    value: float
    explained: int
    n: int
    max_inside: float
    min_outside: float

    @property
    def all_explained(self) -> bool:
        return self.n > 0 and self.explained == self.n


def best_threshold(onsets: list[Onset]) -> Threshold | None:
    """The threshold explaining the most onsets (the smallest such), over those with both ratios."""
    pairs = [(o.inside.ratio, o.outside.ratio) for o in onsets
             if math.isfinite(o.inside.ratio) and math.isfinite(o.outside.ratio)]
    if not pairs:
        return None
    candidates = sorted({r for _, r in pairs} | {r for r, _ in pairs})
    best = max(candidates, key=lambda t: (sum(a < t <= b for a, b in pairs), -t))
    return Threshold(best, sum(a < best <= b for a, b in pairs), len(pairs), max(a for a, _ in pairs),
                     min(b for _, b in pairs))


# ----------------------------------------------------------------------- markdown
def _pct(x: float) -> str:
    return "–" if not math.isfinite(x) else f"{100 * x:.1f} %"


def evidence_markdown(rows, decimals: int) -> list[str]:
    """compare.md's section: every differing grid point of every cell with its orbit evidence."""
    lines = ["", "## What the periodic orbits say at the differing points", "",
             "Every grid point where the strict layer and the published table differ, with the stored orbits' "
             f"evidence there: the nearest branch point (within {NEAREST_DS:g} in s), its largest multiplier, the "
             f"nearest bifurcation on its branch, and the attractor's size: its {SIZE_VAR} spread on the section "
             f"over the orbit's {SIZE_VAR} peak-to-peak.", ""]
    missing = [r for r in rows if r.published is not None and r.orbit_evidence is None]
    for r in rows:
        if not r.orbit_evidence:
            continue
        lines += [f"### ζ0 = {r.zeta0:g}, p = {r.p:g}", "", "| s | published | ours (strict) | evidence |",
                  "|---|---|---|---|"]
        for e in r.orbit_evidence:
            published = "not periodic" if e.label == "periodic" else "periodic"
            lines.append(f"| {e.s:.{decimals}f} | {published} | {e.label} | {e.text()} |")
        lines.append("")
    if missing:
        lines.append("Orbits not computed for " + ", ".join(f"(ζ0 {r.zeta0:g}, p {r.p:g})" for r in missing) + ".")
    return lines


def small_torus_markdown(onsets: list[Onset], th: Threshold | None) -> list[str]:
    """compare.md's finding: the attractor-to-orbit ratio on both sides of every published onset."""
    lines = ["", "## Finding: the small-torus reading at the published onsets", "",
             f"At each end of a published periodic range inside the window: the ratio of the attractor's {SIZE_VAR} "
             f"spread on the section to its orbit's {SIZE_VAR} peak-to-peak, on the grid point just inside the "
             "range and the one just outside (our strict label in brackets). Computed from the store; the "
             "classifier is not changed by it.", "",
             "| ζ0 | p | onset | inside: s, ratio | outside: s, ratio |", "|---|---|---|---|---|"]
    for o in onsets:
        lines.append(f"| {o.zeta0:g} | {o.p:g} | range {o.side} at {o.edge:g} | {o.inside.s:g}: "
                     f"{_pct(o.inside.ratio)} ({o.inside.label}) | {o.outside.s:g}: {_pct(o.outside.ratio)} "
                     f"({o.outside.label}) |")
    lines.append("")
    if th is None:
        lines.append("No published onset has a stored orbit on both sides: the reading cannot be tested.")
        return lines
    skipped = len(onsets) - th.n
    note = f" ({skipped} onsets without an orbit on both sides left out)" if skipped else ""
    large = [o for o in onsets if math.isfinite(o.inside.ratio) and o.inside.ratio >= 1.0]
    ours = [o for o in onsets if o.inside.label == "periodic"]
    lines += [f"At {len(large)} of the {len(onsets)} onsets the attractor inside the published range is at least the "
              "orbit's size (not a small torus around it); at "
              f"{len(ours)} our own strict label is periodic inside.", ""]
    if th.all_explained:
        lines.append(f"One threshold explains all {th.n} onsets{note}: every inside ratio (at most "
                     f"{_pct(th.max_inside)}) lies below every outside one (at least {_pct(th.min_outside)}).")
    else:
        lines.append(f"No single threshold explains the {th.n} onsets{note}: the inside ratios reach "
                     f"{_pct(th.max_inside)} and the outside ones go down to {_pct(th.min_outside)}; the best "
                     f"threshold, {_pct(th.value)}, explains {th.explained} of them.")
    return lines
