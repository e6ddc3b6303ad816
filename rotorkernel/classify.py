"""Classification of stroboscopic (Poincaré) sections: periodic, quasi-periodic, chaotic.

A sweep point is recorded as ``R`` consecutive once-per-revolution states. Each state is
reduced to the features ``x0, y0, x2, y2, eps, cos(phi), sin(phi)`` (the attitude angle
``phi`` is unbounded, so only its cosine and sine are compared).

Rules
-----
*Size.* ``spread`` is the largest range (max - min) of any feature over the record,
floored at ``size_floor`` so that a period-1 record, whose spread is only noise, still has
a meaningful scale.

*Period-k.* With ``d_k(n) = max_j |z_j(n + k) - z_j(n)|`` (max norm over features), the
record is period-k for the smallest ``k <= k_max`` whose recurrence holds strictly,
``max_n d_k(n) <= atol + rtol * spread``, or that is *creeping*: the block maxima of
``d_k`` shrink steadily (each block <= ``creep_ratio`` times the previous one while above
the tolerance) and the geometric extrapolation of the remaining distance to the limit
cycle is ``<= creep_rtol * spread``. A slow transient towards a period-k cycle is thus
period-k with ``creeping=True``; an irrational rotation (constant ``d_k``) or chaos
(``d_k`` of the order of the spread) never creeps.

*No recurrence.* The largest Lyapunov exponent ``lam`` of the stroboscopic map (per
revolution, computed elsewhere) decides: ``lam > tol`` chaotic, ``|lam| <= tol``
quasi-periodic, ``lam`` NaN nonperiodic, ``lam < -tol`` undetermined (a contracting
orbit should have recurred).

*Disagreement.* A recurrent record with ``lam > tol`` is undetermined, not periodic.
Non-finite states or a diverged integration are ``Label.DIVERGED``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from . import status as status_codes
from .params import IEPS, IPHI, IX0, IX2, IY0, IY2, N_STATE

# ----------------------------------------------------------------------------- labels
class Label(IntEnum):
    """Motion class of a sweep point (stored as int8, CF ``flag_values``).

    ``NOT_RUN`` marks a point the sweep has not computed (status
    :data:`rotorkernel.status.NOT_RUN`); ``DIVERGED`` one whose integration
    diverged. The CF flag meaning is the lower-case name, the text the same with
    hyphens (``quasi-periodic``; ``period-k`` for ``PERIODIC``).
    """

    NOT_RUN = -1
    UNDETERMINED = 0
    PERIODIC = 1
    QUASI_PERIODIC = 2
    CHAOTIC = 3
    NONPERIODIC = 4
    DIVERGED = 5


#: CF ``flag_values`` / ``flag_meanings`` (same order).
FLAG_VALUES = tuple(int(label) for label in Label)
FLAG_MEANINGS = tuple(label.name.lower() for label in Label)
#: Label code -> CF flag meaning.
LABEL_NAMES = dict(zip(FLAG_VALUES, FLAG_MEANINGS))

#: Sweep status codes a cell may hold (rotorkernel.status).
STATUS_CODES = tuple(status_codes.STATUS_NAMES)

#: Names of the columns of :func:`section_features`.
FEATURE_NAMES = ("x0", "y0", "x2", "y2", "eps", "cos_phi", "sin_phi")


def label_text(code: int, period: int = 0) -> str:
    """Human-readable label: ``"period-2"``, ``"quasi-periodic"``, ``"chaotic"``, ``"not-run"``, ...

    Raises ``ValueError`` for an unknown code.
    """
    code = int(code)
    if code not in LABEL_NAMES:
        raise ValueError(f"label code {code!r}: must be one of {FLAG_VALUES}")
    if code == Label.PERIODIC:
        return f"period-{int(period)}" if period >= 1 else "periodic"
    return Label(code).name.lower().replace("_", "-")


# --------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class ClassifySettings:
    """Thresholds of the classifier (lengths in units of the bearing radial clearance).

    Attributes
    ----------
    k_max : largest period tested (revolutions). 8 covers the period-2/4 cascades and
        low-order locked tori seen in rotor-bearing systems; higher k on a few hundred
        revolutions is hard to tell from a torus.
    rtol : recurrence tolerance relative to the attractor size. 1e-3: the motion returns
        within 0.1 % of the attractor's size after k revolutions, at every revolution of
        the record, far above the section's integration noise (~1e-8). In the published
        study's 2T regions (weakly damped for large p) the 2-step distance stays at
        2e-5..5e-4 of the size, unchanged through 100 recorded revolutions; over such a
        record that cannot be told from a torus within ~1e-4 of the 1/2 resonance, and
        it is reported as period-2 (the stored ``recurrence`` says how tight it was).
    atol : absolute tolerance floor (clearance units). 1e-6: two orders of magnitude
        above the integration error, so a converged fixed point (spread = noise) recurs.
    size_floor : smallest attractor size (clearance units) used as the scale for ``rtol``
        and ``creep_rtol``. 1e-2: a period-1 record has spread ~ noise, and relative
        measures of it are meaningless; 1e-2 clearance is below what a bifurcation
        diagram resolves.
    creep_blocks : number of equal blocks the ``d_k`` series is split into to test for a
        steady decrease. 4: three successive decreases are required.
    creep_min_block : smallest block length (samples) for the creep test; shorter records
        are not tested for creep.
    creep_ratio : each block maximum of ``d_k`` (while above tolerance) must be at most
        this fraction of the previous one. 0.95 accepts slow creep (per-revolution
        contraction 0.999 over 64-revolution blocks gives 0.94) but rejects the
        essentially constant ``d_k`` of a torus.
    creep_rtol : largest extrapolated remaining distance to the limit cycle, relative to
        the attractor size, for a creeping record to count as period-k. 0.05: visually
        a k-point set in a bifurcation diagram.
    lyapunov_zero_tol : ``|lam|`` (per revolution) below which the largest Lyapunov
        exponent counts as zero. 0.03 suits 100 recorded revolutions: on the published
        study's non-recurrent points the finite-time estimate scatters from -0.025 to
        +0.003 (5th-95th percentile), the O(1/N) error of averaging a quasi-periodic
        local stretching rate; scale it down for longer records.
    """

    k_max: int = 8
    rtol: float = 1e-3
    atol: float = 1e-6
    size_floor: float = 1e-2
    creep_blocks: int = 4
    creep_min_block: int = 8
    creep_ratio: float = 0.95
    creep_rtol: float = 0.05
    lyapunov_zero_tol: float = 0.03

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in (int, "int"):
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                    raise ValueError(f"ClassifySettings.{f.name} = {value!r}: must be an integer")
            elif isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"ClassifySettings.{f.name} = {value!r}: must be a finite number")
        _require(self, "k_max", self.k_max >= 1, ">= 1")
        _require(self, "rtol", 0.0 <= self.rtol < 1.0, "in [0, 1)")
        _require(self, "atol", self.atol > 0.0, "> 0")
        _require(self, "size_floor", self.size_floor > 0.0, "> 0")
        _require(self, "creep_blocks", self.creep_blocks >= 2, ">= 2")
        _require(self, "creep_min_block", self.creep_min_block >= 2, ">= 2")
        _require(self, "creep_ratio", 0.0 < self.creep_ratio < 1.0, "in (0, 1)")
        _require(self, "creep_rtol", 0.0 < self.creep_rtol < 1.0, "in (0, 1)")
        _require(self, "lyapunov_zero_tol", self.lyapunov_zero_tol > 0.0, "> 0")

    def tolerance(self, size: float) -> float:
        """Recurrence tolerance ``atol + rtol * size`` for an attractor of the given size."""
        return self.atol + self.rtol * size


def _require(settings: ClassifySettings, name: str, ok: bool, allowed: str) -> None:
    if not ok:
        raise ValueError(f"ClassifySettings.{name} = {getattr(settings, name)!r}: must be {allowed}")


DEFAULT_SETTINGS = ClassifySettings()


# ---------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Classification:
    """Label of one sweep point.

    Attributes
    ----------
    code : the :class:`Label`.
    period : period in revolutions if ``code == Label.PERIODIC``, else 0.
    creeping : periodic only by extrapolating a steadily converging transient.
    spread : attractor size used for the tolerances (clearance units; NaN if none).
    recurrence : ``max_n d_k(n) / spread`` for the chosen k, or the smallest over the
        tested k if none recurs (NaN if not computed).
    lyapunov : the largest Lyapunov exponent used (per revolution; may be NaN).
    """

    code: Label
    period: int
    creeping: bool
    spread: float
    recurrence: float
    lyapunov: float

    @property
    def label(self) -> str:
        """Text label, e.g. ``"period-2"``."""
        return label_text(self.code, self.period)


class CellLabels(NamedTuple):
    """Labels of the points of one sweep cell (arrays of length ``n_s``)."""

    code: np.ndarray  # int8
    period: np.ndarray  # int16
    creeping: np.ndarray  # bool
    spread: np.ndarray  # float64
    recurrence: np.ndarray  # float64: max k-step distance / spread (see Classification)


# --------------------------------------------------------------------------- features
def section_features(section: np.ndarray) -> np.ndarray:
    """Features ``x0, y0, x2, y2, eps, cos(phi), sin(phi)`` of raw section rows.

    Parameters
    ----------
    section : array (..., 10) in ``STATE_VARS`` order.

    Returns
    -------
    float64 array (..., 7), columns :data:`FEATURE_NAMES`.
    """
    u = np.asarray(section, dtype=np.float64)
    if u.shape[-1:] != (N_STATE,):
        raise ValueError(f"section has shape {u.shape}: last axis must have length {N_STATE}")
    phi = u[..., IPHI]
    cols = (u[..., IX0], u[..., IY0], u[..., IX2], u[..., IY2], u[..., IEPS], np.cos(phi), np.sin(phi))
    return np.stack(cols, axis=-1)


# ------------------------------------------------------------------------- recurrence
def _k_distances(z: np.ndarray, k: int) -> np.ndarray:
    """``d_k(n) = max_j |z_j(n + k) - z_j(n)|`` for n = 0 .. len(z) - k - 1."""
    return np.max(np.abs(z[k:] - z[:-k]), axis=1)


def _creeps(d: np.ndarray, k: int, tol: float, size: float, settings: ClassifySettings) -> bool:
    """Whether ``d_k`` shrinks steadily towards a period-k cycle (see module docstring)."""
    nb = settings.creep_blocks
    length = d.size // nb
    if length < settings.creep_min_block:
        return False
    peaks = d[d.size - nb * length :].reshape(nb, length).max(axis=1)
    for before, after in zip(peaks[:-1], peaks[1:]):
        limit = settings.creep_ratio * before if before > tol else tol
        if after > limit:
            return False
    if peaks[-1] <= tol:  # converged within the record
        return True
    # d_k(n) ~ C q^n: remaining distance ~ d_end / (1 - q^k), q^length = block ratio.
    contraction = (peaks[-1] / peaks[-2]) ** (k / length)
    remaining = peaks[-1] / (1.0 - contraction)
    return bool(remaining <= settings.creep_rtol * size)


def _lyapunov_code(lyapunov: float, tol: float) -> int:
    """Label of a record without recurrence, from the Lyapunov exponent."""
    if math.isnan(lyapunov):
        return Label.NONPERIODIC
    if lyapunov > tol:
        return Label.CHAOTIC
    if lyapunov >= -tol:
        return Label.QUASI_PERIODIC
    return Label.UNDETERMINED


def _diverged(lyapunov: float) -> Classification:
    return Classification(Label.DIVERGED, 0, False, math.nan, math.nan, lyapunov)


def classify_features(
    features: np.ndarray, lyapunov: float, settings: ClassifySettings = DEFAULT_SETTINGS
) -> Classification:
    """Classify a record of section features.

    Parameters
    ----------
    features : array (n, m), one row per revolution, n >= 2.
    lyapunov : largest Lyapunov exponent of the stroboscopic map per revolution (NaN if
        unavailable).
    settings : thresholds.

    Returns
    -------
    Classification ; non-finite features give ``Label.DIVERGED``.
    """
    z = np.asarray(features, dtype=np.float64)
    lyapunov = float(lyapunov)
    if z.ndim != 2 or z.shape[0] < 2:
        raise ValueError(f"features has shape {z.shape}: must be (n, m) with n >= 2 revolutions")
    if not np.all(np.isfinite(z)):
        return _diverged(lyapunov)
    size = max(float(np.max(np.ptp(z, axis=0))), settings.size_floor)
    tol = settings.tolerance(size)
    lam_tol = settings.lyapunov_zero_tol
    best = math.inf
    for k in range(1, min(settings.k_max, z.shape[0] // 2) + 1):
        d = _k_distances(z, k)
        residual = float(d.max())
        best = min(best, residual / size)
        strict = residual <= tol
        if strict or _creeps(d, k, tol, size, settings):
            if lyapunov > lam_tol:
                return Classification(Label.UNDETERMINED, 0, False, size, residual / size, lyapunov)
            return Classification(Label.PERIODIC, k, not strict, size, residual / size, lyapunov)
    return Classification(_lyapunov_code(lyapunov, lam_tol), 0, False, size, best, lyapunov)


def classify_section(
    section: np.ndarray,
    lyapunov: float,
    settings: ClassifySettings = DEFAULT_SETTINGS,
    diverged: bool = False,
) -> Classification:
    """Classify raw section rows (n, 10); ``diverged`` or non-finite rows give ``Label.DIVERGED``.

    Every state variable is checked, including the velocities the features leave out.
    """
    u = np.asarray(section, dtype=np.float64)
    if diverged or not np.all(np.isfinite(u)):
        return _diverged(float(lyapunov))
    return classify_features(section_features(u), lyapunov, settings)


def classify_cell(
    sections: np.ndarray,
    lyapunov: np.ndarray,
    status: np.ndarray,
    settings: ClassifySettings = DEFAULT_SETTINGS,
) -> CellLabels:
    """Classify every point of a cell.

    Parameters
    ----------
    sections : array (n_s, R, 10) of section rows per point.
    lyapunov : array (n_s,), NaN where unavailable.
    status : int array (n_s,) of :data:`STATUS_CODES`: not run -> ``Label.NOT_RUN``,
        diverged -> ``Label.DIVERGED``, OK and restarted are classified.
    settings : thresholds.

    Returns
    -------
    CellLabels(code int8, period int16, creeping bool, spread float64, recurrence float64).
    """
    sections = np.asarray(sections, dtype=np.float64)
    lyapunov = np.asarray(lyapunov, dtype=np.float64)
    status = np.asarray(status)
    if sections.ndim != 3 or sections.shape[2] != N_STATE:
        raise ValueError(f"sections has shape {sections.shape}: must be (n_s, R, {N_STATE})")
    n_s = sections.shape[0]
    for name, arr in (("lyapunov", lyapunov), ("status", status)):
        if arr.shape != (n_s,):
            raise ValueError(f"{name} has shape {arr.shape}: must be ({n_s},) like sections")
    unknown = ~np.isin(status, STATUS_CODES)
    if unknown.any():
        raise ValueError(f"status has values {np.unique(status[unknown]).tolist()}: allowed {STATUS_CODES}")
    out = CellLabels(
        code=np.full(n_s, Label.NOT_RUN, dtype=np.int8),
        period=np.zeros(n_s, dtype=np.int16),
        creeping=np.zeros(n_s, dtype=bool),
        spread=np.full(n_s, np.nan),
        recurrence=np.full(n_s, np.nan),
    )
    for i in np.flatnonzero(status != status_codes.NOT_RUN):
        c = classify_section(sections[i], lyapunov[i], settings, diverged=status[i] == status_codes.DIVERGED)
        out.code[i], out.period[i], out.creeping[i] = c.code, c.period, c.creeping
        out.spread[i], out.recurrence[i] = c.spread, c.recurrence
    return out
