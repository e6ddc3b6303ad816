"""Detail panels of one attractor (Figs. 4-8): orbit, phase portraits, Poincaré map, spectra."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from rotorkernel.refine import TOLERANCE
from rotorkernel.spectrum import amplitude_spectrum

from .style import (DETAIL_FIGSIZE, FREQ_LABEL, RASTER_THRESHOLD, STATE_INDEX, UNIT, annotate_diverged, as_states,
                    axis_label, equal_aspect, finite_prefix, new_figure, plot_curve, style)

#: Spread (clearance units) below which the Poincaré points are one point: the refinement's
#: error tolerance, the accuracy one revolution of the integration is held to. Two section
#: points of a period-1 orbit 1e-12 apart differ by integration noise, not by motion.
POINCARE_NOISE = TOLERANCE


def _draw_spectrum(ax, signal, steps_per_rev, f_max, name) -> None:
    freq, amp = amplitude_spectrum(signal, steps_per_rev)
    keep = freq <= f_max + 1e-12
    ax.vlines(freq[keep], 0.0, amp[keep], colors="k", linewidth=0.8)
    ax.set_xlim(0.0, f_max)
    ax.set_ylim(bottom=0.0)
    ax.set_xticks(np.arange(0.0, math.floor(f_max) + 1.0))
    ax.set_xticks(np.arange(0.5, f_max, 1.0), minor=True)
    ax.grid(True, which="minor", axis="x", alpha=0.15)
    ax.set_xlabel(FREQ_LABEL)
    ax.set_ylabel(_amplitude_label(name))


def _amplitude_label(name: str) -> str:
    return rf"amplitude of ${name}\ [{UNIT['x2']}]$"


def _poincare_panel(ax, sec: np.ndarray, box: tuple[np.ndarray, np.ndarray], noise: float) -> None:
    """Panel (d): the section points (x2, y2); a set spread less than ``noise`` is drawn as one point
    (their mean) in the frame of the rotor orbit ``box`` (lower, upper corner), with its spread stated."""
    pts = sec[:, [STATE_INDEX["x2"], STATE_INDEX["y2"]]]
    spread = float(np.max(np.ptp(pts, axis=0))) if pts.shape[0] else 0.0
    if pts.shape[0] and spread < noise:
        centre = pts.mean(axis=0)
        ax.plot([centre[0]], [centre[1]], linestyle="none", marker="o", markersize=3, color="k")
        lo, hi = box
        pad = 0.05 * float(np.max(hi - lo)) or 1.0
        ax.update_datalim([lo - pad, hi + pad])  # the orbit's frame, kept under the equal aspect
        ax.autoscale_view()
        if pts.shape[0] > 1:
            ax.text(0.03, 0.96, f"{pts.shape[0]} points within {spread:.1g} δ\n(below the noise {noise:g} δ)",
                    transform=ax.transAxes, ha="left", va="top", color="0.3")
    else:
        ax.plot(pts[:, 0], pts[:, 1], linestyle="none", marker=".", markersize=3, color="k",
                rasterized=pts.shape[0] > RASTER_THRESHOLD)


def _orbit_panels(axs, good: np.ndarray, spr: int, noise: float) -> None:
    """Panels (a)-(d): rotor orbit, the two phase portraits and the Poincaré map."""
    x2, vx2 = good[:, STATE_INDEX["x2"]], good[:, STATE_INDEX["vx2"]]
    y2, vy2 = good[:, STATE_INDEX["y2"]], good[:, STATE_INDEX["vy2"]]
    ax = axs[0]
    plot_curve(ax, x2, y2)
    ax.set_xlabel(axis_label("x2"))
    ax.set_ylabel(axis_label("y2"))
    ax.set_title("(a) rotor orbit")
    equal_aspect(ax)

    ax = axs[1]
    plot_curve(ax, x2, vx2)
    ax.set_xlabel(axis_label("x2"))
    ax.set_ylabel(axis_label("vx2"))
    ax.set_title("(b) phase portrait")

    ax = axs[2]
    plot_curve(ax, y2, vy2)
    ax.set_xlabel(axis_label("y2"))
    ax.set_ylabel(axis_label("vy2"))
    ax.set_title("(c) phase portrait")

    ax = axs[3]
    box = (np.array([x2.min(), y2.min()]), np.array([x2.max(), y2.max()])) if good.shape[0] else (
        np.zeros(2), np.ones(2))
    _poincare_panel(ax, good[::spr], box, noise)
    ax.set_xlabel(axis_label("x2", at_section=True))
    ax.set_ylabel(axis_label("y2", at_section=True))
    ax.set_title("(d) Poincaré map")
    equal_aspect(ax)


def _spectrum_panels(axs, x2: np.ndarray, y2: np.ndarray, n_ok: int, spr: int, f_max: float) -> None:
    """Panels (e)-(f): amplitude spectra of x2 and y2 up to ``f_max``."""
    # Spectra: whole revolutions of the finite part, without the repeated end sample.
    n_rev = (n_ok - 1) // spr if n_ok else 0
    for ax, sig, name, letter in ((axs[4], x2, "x_2", "e"), (axs[5], y2, "y_2", "f")):
        ax.set_title(f"({letter}) amplitude spectrum of ${name}$")
        if n_rev >= 1:
            _draw_spectrum(ax, sig[: n_rev * spr], spr, float(f_max), name)
        else:
            ax.set_xlim(0.0, f_max)
            ax.set_xlabel(FREQ_LABEL)
            ax.set_ylabel(_amplitude_label(name))
            ax.text(
                0.5, 0.5, "no complete revolution", transform=ax.transAxes,
                ha="center", va="center", color="0.4",
            )


def detail_figure(traj, steps_per_rev: int, title: str = "", f_max: float = 5.0,
                  noise: float = POINCARE_NOISE) -> Figure:
    """Six-panel detail of one attractor (Figs. 4-8).

    ``traj`` (n_steps + 1, 10): the state at every integration step, starting on the section
    (tau = 0 mod 2 pi); ``n_steps`` is a multiple of ``steps_per_rev``. Panels: (a) rotor orbit
    (x2, y2), (b) phase portrait (x2, x2'), (c) phase portrait (y2, y2'), (d) Poincare map
    (x2, y2) at every revolution, (e)/(f) amplitude spectra of x2/y2 up to ``f_max`` (units of
    the rotation frequency, see :func:`amplitude_spectrum`). Positions are in clearances delta,
    x2' = dx2/dtau. Poincaré points spread less than ``noise`` (clearance units; default
    :data:`POINCARE_NOISE`, the refinement tolerance) are drawn as one point in the rotor orbit's
    frame. A trajectory with non-finite rows (diverged) is drawn up to its first bad row and
    annotated "diverged".
    """
    u = as_states(traj)
    spr = int(steps_per_rev)
    if spr != steps_per_rev or spr < 1:
        raise ValueError(f"steps_per_rev = {steps_per_rev!r}: must be a positive integer")
    n_steps = u.shape[0] - 1
    if n_steps < spr or n_steps % spr:
        raise ValueError(
            f"traj has {n_steps} steps: must be a positive multiple of steps_per_rev = {spr} "
            "(plus the starting row)"
        )
    if not f_max > 0:
        raise ValueError(f"f_max = {f_max!r}: must be > 0")
    if not noise >= 0:
        raise ValueError(f"noise = {noise!r}: must be >= 0 (clearance units)")
    n_ok = finite_prefix(u)
    diverged = n_ok < u.shape[0]
    good = u[:n_ok]
    x2, y2 = good[:, STATE_INDEX["x2"]], good[:, STATE_INDEX["y2"]]

    with style():
        fig = new_figure(DETAIL_FIGSIZE)
        axs = [fig.add_subplot(2, 3, i + 1) for i in range(6)]

        _orbit_panels(axs, good, spr, float(noise))
        _spectrum_panels(axs, x2, y2, n_ok, spr, f_max)

        if diverged:
            for ax in axs:
                annotate_diverged(ax)
            note = f"diverged after {n_ok / spr:.3g} revolutions: finite part shown"
            title = f"{title}\n{note}" if title else note
        if title:
            fig.suptitle(title)
    return fig
