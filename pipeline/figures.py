"""Figures of the study: bifurcation diagrams, detail panels and bearing forces.

Every builder takes plain numpy arrays (states in :data:`rotorkernel.params.STATE_VARS`
order), returns a :class:`matplotlib.figure.Figure` drawn with the Agg canvas and never
touches pyplot's global state. :func:`save_figure` writes a figure as PNG and SVG with
byte-deterministic output, so re-running a report on the same data gives identical files.

Conventions (see ``docs/model.md``):

- positions are in units of the bearing radial clearance, velocities are d/dtau with
  tau the rotor angle (one revolution is 2 pi);
- the journal centre is ``x1 = x0 + eps sin(phi)``, ``y1 = y0 - eps cos(phi)``;
- the oil-film force on one journal, in units of ``k2 delta``, is
  ``f = ((x1 - x2) / 2, (y1 - y2) / 2)``;
- sweep point status codes: 0 OK, 1 DIVERGED, 2 RESTARTED, -1 not computed.
"""

from __future__ import annotations

import math
import os
import sys
import uuid
from collections.abc import Sequence
from contextlib import contextmanager
from io import BytesIO
from pathlib import Path

import numpy as np
from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rotorkernel import DIVERGED, NOT_RUN, RESTARTED, bearing_force, journal_position
from rotorkernel.params import STATE_VARS

__all__ = [
    "PNG_DPI",
    "param_title",
    "save_figure",
    "amplitude_spectrum",
    "journal_position",
    "bearing_force",
    "bifurcation_figure",
    "bifurcation_grid_figure",
    "detail_figure",
    "force_figure",
]


#: Resolution of the PNG files (and of the rasterized layers inside the SVG files).
PNG_DPI = 130
#: Fixed salt for the ids matplotlib writes into SVG files (determinism).
SVG_HASHSALT = "rotorpipe"

BIFURCATION_FIGSIZE = (10.0, 7.0)
DETAIL_FIGSIZE = (12.0, 7.5)
FORCE_FIGSIZE = (12.0, 4.2)

#: Line plots with more points than this are rasterized in vector output.
_RASTER_THRESHOLD = 2000

_STYLE = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 7,
    "figure.titlesize": 11,
    "lines.linewidth": 0.6,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "mathtext.fontset": "dejavusans",
}

_S_LABEL = r"$s=\omega/\omega_n$"
_FREQ_LABEL = "frequency / rotation frequency"
_FORCE_UNIT = r"(in units of $k_2\delta$)"

_IDX = {name: i for i, name in enumerate(STATE_VARS)}

# Paper symbols (mathtext, without the "$" and the "(nT)" suffix).
_SYMBOL = {
    "x0": "x_0",
    "vx0": "x_0'",
    "y0": "y_0",
    "vy0": "y_0'",
    "x2": "x_2",
    "vx2": "x_2'",
    "y2": "y_2",
    "vy2": "y_2'",
    "eps": r"\varepsilon",
    "phi": r"\varphi",
    "x1": "x_1",
    "y1": "y_1",
}

#: Variables a bifurcation diagram can show: the state plus the journal centre.
#: ``phi`` is unbounded; it is shown wrapped into [0, 2 pi).
BIFURCATION_VARS = tuple(STATE_VARS) + ("x1", "y1")


# --------------------------------------------------------------------------- helpers


def _fmt_number(value: float) -> str:
    """Compact mathtext number: ``0.05``, ``3``, ``2.35``, ``1.5\\times10^{-5}``."""
    v = float(value)
    if not math.isfinite(v):
        return r"\infty" if v > 0 else (r"-\infty" if v < 0 else r"\mathrm{nan}")
    text = format(v, ".6g")
    if "e" in text:
        mant, exp = text.split("e")
        exp_i = int(exp)
        if mant in ("1", "-1"):
            return ("-" if mant.startswith("-") else "") + f"10^{{{exp_i}}}"
        return rf"{mant}\times10^{{{exp_i}}}"
    if text == "-0":
        text = "0"
    return text


def param_title(zeta0: float | None = None, p: float | None = None, s: float | None = None) -> str:
    """Mathtext title for the given parameters, e.g. ``$\\zeta_0=0.05,\\ p=3,\\ s=2.35$``.

    Parameters left as ``None`` are omitted; with none given the result is ``""``.
    """
    parts = []
    if zeta0 is not None:
        parts.append(r"\zeta_0=" + _fmt_number(zeta0))
    if p is not None:
        parts.append("p=" + _fmt_number(p))
    if s is not None:
        parts.append("s=" + _fmt_number(s))
    if not parts:
        return ""
    return "$" + r",\ ".join(parts) + "$"


@contextmanager
def _style():
    with rc_context(_STYLE):
        yield


def _new_figure(figsize: tuple[float, float]) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _as_states(traj, name: str = "traj") -> np.ndarray:
    a = np.asarray(traj, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != len(STATE_VARS):
        raise ValueError(f"{name} must have shape (n, {len(STATE_VARS)}), got {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} is empty")
    return a


def _finite_prefix(traj: np.ndarray) -> int:
    """Number of leading rows whose every entry is finite."""
    bad = ~np.all(np.isfinite(traj), axis=1)
    return int(np.argmax(bad)) if bad.any() else traj.shape[0]


def _plot_curve(ax, x, y, **kw):
    kw.setdefault("color", "k")
    kw.setdefault("rasterized", len(x) > _RASTER_THRESHOLD)
    return ax.plot(x, y, **kw)[0]


def _annotate_diverged(ax, text: str = "diverged") -> None:
    ax.text(
        0.98,
        0.96,
        text,
        transform=ax.transAxes,
        ha="right",
        va="top",
        color="tab:red",
        fontsize=8,
        fontweight="bold",
        bbox={"facecolor": "white", "edgecolor": "tab:red", "alpha": 0.8, "pad": 1.5},
    )


def _equal_aspect(ax) -> None:
    ax.set_aspect("equal", adjustable="datalim")


# ------------------------------------------------------------------------------ save


def _atomic_write(path: Path, data: bytes) -> None:
    # A unique sibling name opened with "xb" (so the file mode follows the umask).
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex}.tmp")
    try:
        with open(tmp, "xb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def save_figure(fig: Figure, stem: Path, dpi: int = PNG_DPI) -> list[Path]:
    """Write ``<stem>.png`` and ``<stem>.svg`` byte-deterministically and close the figure.

    The suffixes are appended to the full name (``fig05_s2.35`` gives ``fig05_s2.35.png``).
    The PNG carries no "Software" tag, the SVG no date and fixed element ids, so the same
    figure always gives the same bytes. Files are written atomically; parent folders are
    created. Returns ``[png_path, svg_path]``. The figure must not be used afterwards.
    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    png = stem.with_name(stem.name + ".png")
    svg = stem.with_name(stem.name + ".svg")
    try:
        with rc_context({"svg.hashsalt": SVG_HASHSALT, "svg.fonttype": "path"}):
            buf = BytesIO()
            fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
            png_bytes = buf.getvalue()
            buf = BytesIO()
            fig.savefig(buf, format="svg", dpi=dpi, metadata={"Date": None})
            svg_bytes = buf.getvalue()
        _atomic_write(png, png_bytes)
        _atomic_write(svg, svg_bytes)
    finally:
        _close(fig)
    return [png, svg]


def _close(fig: Figure) -> None:
    # Only figures created through pyplot are registered anywhere; release those.
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None and fig.canvas.manager is not None:
        plt.close(fig)


# ------------------------------------------------------------------------- spectrum


def amplitude_spectrum(x, steps_per_rev: int) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of a signal sampled ``steps_per_rev`` times per revolution.

    With ``N`` samples covering ``R = N / steps_per_rev`` revolutions, bin ``k`` has frequency
    ``k / R`` in units of the rotation frequency (T-periodic motion: lines at integers; 2T
    motion: also at halves). The amplitude is ``2 |FFT| / N`` of the mean-removed signal, so
    ``A cos(f tau)`` on a bin gives amplitude ``A`` at ``f`` (the Nyquist bin of an even ``N``
    is not doubled). Pass a whole number of revolutions without the repeated end sample
    (e.g. ``traj[:-1]`` of a trajectory that starts and ends on the section) for exact bins.

    Returns ``(freq, amp)``, both of length ``N // 2 + 1``; ``amp[0]`` is 0 by construction.
    """
    spr = int(steps_per_rev)
    if spr != steps_per_rev or spr < 1:
        raise ValueError(f"steps_per_rev = {steps_per_rev!r}: must be a positive integer")
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise ValueError(f"x must be one-dimensional, got shape {a.shape}")
    n = a.shape[0]
    if n < 2:
        raise ValueError(f"x needs at least 2 samples, got {n}")
    if not np.all(np.isfinite(a)):
        raise ValueError("x contains non-finite values (diverged); pass the finite part")
    spec = np.fft.rfft(a - a.mean())
    amp = 2.0 * np.abs(spec) / n
    amp[0] = 0.0
    if n % 2 == 0:
        amp[-1] *= 0.5
    freq = np.arange(spec.shape[0], dtype=np.float64) * spr / n
    return freq, amp


# ----------------------------------------------------------------------- bifurcation


def _var_values(section: np.ndarray, var: str) -> np.ndarray:
    """Values of ``var`` in a (..., 10) array of states."""
    if var in _IDX:
        v = section[..., _IDX[var]]
        if var == "phi":
            v = np.mod(v, 2.0 * np.pi)
        return v
    if var in ("x1", "y1"):
        eps = section[..., _IDX["eps"]]
        phi = section[..., _IDX["phi"]]
        if var == "x1":
            return section[..., _IDX["x0"]] + eps * np.sin(phi)
        return section[..., _IDX["y0"]] - eps * np.cos(phi)
    raise ValueError(f"unknown variable {var!r}; expected one of {BIFURCATION_VARS}")


def _section_label(var: str) -> str:
    if var == "phi":
        return r"$\varphi(nT)\ \mathrm{mod}\ 2\pi$"
    return "$" + _SYMBOL[var] + "(nT)$"


def _check_bifurcation_inputs(s, section, status):
    s = np.asarray(s, dtype=np.float64)
    if s.ndim != 1:
        raise ValueError(f"s must be one-dimensional, got shape {s.shape}")
    sec = np.asarray(section, dtype=np.float64)
    if sec.ndim != 3 or sec.shape[0] != s.shape[0] or sec.shape[2] != len(STATE_VARS):
        raise ValueError(
            f"section must have shape (n_s={s.shape[0]}, R, {len(STATE_VARS)}), got {sec.shape}"
        )
    st = np.asarray(status)
    if st.shape != s.shape:
        raise ValueError(f"status must have shape {s.shape}, got {st.shape}")
    return s, sec, st.astype(np.int64)


def _draw_bifurcation(ax, s, sec, status, var) -> None:
    values = _var_values(sec, var)  # (n_s, R)
    xs = np.broadcast_to(s[:, None], values.shape).ravel()
    ys = values.ravel()
    ok = np.isfinite(ys)
    ax.plot(
        xs[ok],
        ys[ok],
        linestyle="none",
        marker=".",
        markersize=1.0,
        markeredgewidth=0.0,
        color="k",
        rasterized=True,
    )
    restarted = s[status == RESTARTED]
    if restarted.size:
        ax.vlines(
            restarted,
            0.0,
            1.0,
            transform=ax.get_xaxis_transform(),
            colors="tab:blue",
            linestyles="dotted",
            linewidth=0.7,
            label="restarted",
        )
    diverged = s[status == DIVERGED]
    if diverged.size:
        ax.plot(
            diverged,
            np.full(diverged.shape, 0.03),
            transform=ax.get_xaxis_transform(),
            linestyle="none",
            marker="x",
            markersize=5,
            markeredgewidth=1.2,
            color="tab:red",
            clip_on=False,
            label="diverged",
        )
    missing = s[status == NOT_RUN]
    if missing.size:
        ax.plot(
            missing,
            np.full(missing.shape, 0.03),
            transform=ax.get_xaxis_transform(),
            linestyle="none",
            marker="|",
            markersize=5,
            color="0.6",
            clip_on=False,
            label="not computed",
        )
    if restarted.size or diverged.size or missing.size:
        # Above the panel, outside the data (titles of grid panels sit on the left).
        ax.legend(
            loc="lower right",
            bbox_to_anchor=(1.0, 1.0),
            ncols=3,
            frameon=False,
            handlelength=1.2,
            borderaxespad=0.2,
            columnspacing=1.0,
        )
    if s.size:
        lo, hi = float(np.min(s)), float(np.max(s))
        pad = 0.01 * (hi - lo) if hi > lo else 0.05
        ax.set_xlim(lo - pad, hi + pad)
    if not ok.any():
        ax.text(
            0.5, 0.5, "no finite samples", transform=ax.transAxes, ha="center", va="center",
            color="0.4",
        )
    ax.set_xlabel(_S_LABEL)
    ax.set_ylabel(_section_label(var))


def _grid_shape(n: int) -> tuple[int, int]:
    if n <= 1:
        return 1, 1
    ncols = 2 if n <= 4 else 3
    return math.ceil(n / ncols), ncols


def bifurcation_figure(
    s,
    section,
    status,
    vars: Sequence[str] = ("x0", "y0", "x2", "y2"),
    title: str = "",
) -> Figure:
    """Bifurcation diagrams (Fig. 3): every section sample of each variable against ``s``.

    ``s`` (n_s,), ``section`` (n_s, R, 10) raw stroboscopic samples, ``status`` (n_s,) sweep
    status codes. One panel per name in ``vars`` (state names, or ``x1``/``y1`` for the journal).
    Diverged points are marked by red crosses on the bottom axis, restarted points by dotted
    vertical lines, points not computed by grey ticks; whatever finite samples a point has
    are drawn.
    """
    vars = tuple(vars)
    if not vars:
        raise ValueError("vars is empty")
    for v in vars:
        if v not in BIFURCATION_VARS:
            raise ValueError(f"unknown variable {v!r}; expected one of {BIFURCATION_VARS}")
    s, sec, st = _check_bifurcation_inputs(s, section, status)
    with _style():
        fig = _new_figure(BIFURCATION_FIGSIZE)
        nrows, ncols = _grid_shape(len(vars))
        for i, var in enumerate(vars):
            ax = fig.add_subplot(nrows, ncols, i + 1)
            _draw_bifurcation(ax, s, sec, st, var)
        if title:
            fig.suptitle(title)
    return fig


def bifurcation_grid_figure(
    s,
    sections_by_p: Sequence[np.ndarray],
    statuses_by_p: Sequence[np.ndarray],
    p_values: Sequence[float],
    var: str = "y2",
    title: str = "",
) -> Figure:
    """Bifurcation diagrams of ``var`` against ``s``, one panel per damping exponent (Figs. 9-13).

    ``s`` (n_s,) is shared; ``sections_by_p[i]`` (n_s, R, 10) and ``statuses_by_p[i]`` (n_s,)
    belong to ``p_values[i]``. Four values give the paper's 2x2 layout.
    """
    if var not in BIFURCATION_VARS:
        raise ValueError(f"unknown variable {var!r}; expected one of {BIFURCATION_VARS}")
    p_values = [float(p) for p in p_values]
    if not p_values:
        raise ValueError("p_values is empty")
    if len(sections_by_p) != len(p_values) or len(statuses_by_p) != len(p_values):
        raise ValueError(
            f"got {len(sections_by_p)} sections and {len(statuses_by_p)} statuses "
            f"for {len(p_values)} p values"
        )
    checked = [_check_bifurcation_inputs(s, sec, st) for sec, st in zip(sections_by_p, statuses_by_p)]
    with _style():
        fig = _new_figure(BIFURCATION_FIGSIZE)
        nrows, ncols = _grid_shape(len(p_values))
        first = None
        for i, (p, (s_i, sec, st)) in enumerate(zip(p_values, checked)):
            ax = fig.add_subplot(nrows, ncols, i + 1, sharex=first)
            first = first or ax
            _draw_bifurcation(ax, s_i, sec, st, var)
            ax.set_title(f"({chr(ord('a') + i)}) " + param_title(p=p), loc="left")
        if title:
            fig.suptitle(title)
    return fig


# ---------------------------------------------------------------------------- detail


def _draw_spectrum(ax, signal, steps_per_rev, f_max, name) -> None:
    freq, amp = amplitude_spectrum(signal, steps_per_rev)
    keep = freq <= f_max + 1e-12
    ax.vlines(freq[keep], 0.0, amp[keep], colors="k", linewidth=0.8)
    ax.set_xlim(0.0, f_max)
    ax.set_ylim(bottom=0.0)
    ax.set_xticks(np.arange(0.0, math.floor(f_max) + 1.0))
    ax.set_xticks(np.arange(0.5, f_max, 1.0), minor=True)
    ax.grid(True, which="minor", axis="x", alpha=0.15)
    ax.set_xlabel(_FREQ_LABEL)
    ax.set_ylabel(f"amplitude of ${name}$")


def detail_figure(traj, steps_per_rev: int, title: str = "", f_max: float = 5.0) -> Figure:
    """Six-panel detail of one attractor (Figs. 4-8).

    ``traj`` (n_steps + 1, 10): the state at every integration step, starting on the section
    (tau = 0 mod 2 pi); ``n_steps`` is a multiple of ``steps_per_rev``. Panels: (a) rotor orbit
    (x2, y2), (b) phase portrait (x2, x2'), (c) phase portrait (y2, y2'), (d) Poincare map
    (x2, y2) at every revolution, (e)/(f) amplitude spectra of x2/y2 up to ``f_max`` (units of
    the rotation frequency, see :func:`amplitude_spectrum`). A trajectory with non-finite rows
    (diverged) is drawn up to its first bad row and annotated "diverged".
    """
    u = _as_states(traj)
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
    n_ok = _finite_prefix(u)
    diverged = n_ok < u.shape[0]
    good = u[:n_ok]
    x2, vx2 = good[:, _IDX["x2"]], good[:, _IDX["vx2"]]
    y2, vy2 = good[:, _IDX["y2"]], good[:, _IDX["vy2"]]

    with _style():
        fig = _new_figure(DETAIL_FIGSIZE)
        axs = [fig.add_subplot(2, 3, i + 1) for i in range(6)]

        ax = axs[0]
        _plot_curve(ax, x2, y2)
        ax.set_xlabel("$x_2$")
        ax.set_ylabel("$y_2$")
        ax.set_title("(a) rotor orbit")
        _equal_aspect(ax)

        ax = axs[1]
        _plot_curve(ax, x2, vx2)
        ax.set_xlabel("$x_2$")
        ax.set_ylabel("$x_2'$")
        ax.set_title("(b) phase portrait")

        ax = axs[2]
        _plot_curve(ax, y2, vy2)
        ax.set_xlabel("$y_2$")
        ax.set_ylabel("$y_2'$")
        ax.set_title("(c) phase portrait")

        ax = axs[3]
        sec = good[::spr]
        ax.plot(
            sec[:, _IDX["x2"]],
            sec[:, _IDX["y2"]],
            linestyle="none",
            marker=".",
            markersize=3,
            color="k",
            rasterized=sec.shape[0] > _RASTER_THRESHOLD,
        )
        ax.set_xlabel("$x_2(nT)$")
        ax.set_ylabel("$y_2(nT)$")
        ax.set_title("(d) Poincaré map")
        _equal_aspect(ax)

        # Spectra: whole revolutions of the finite part, without the repeated end sample.
        n_rev = (n_ok - 1) // spr if n_ok else 0
        for ax, sig, name, letter in ((axs[4], x2, "x_2", "e"), (axs[5], y2, "y_2", "f")):
            ax.set_title(f"({letter}) amplitude spectrum of ${name}$")
            if n_rev >= 1:
                _draw_spectrum(ax, sig[: n_rev * spr], spr, float(f_max), name)
            else:
                ax.set_xlim(0.0, f_max)
                ax.set_xlabel(_FREQ_LABEL)
                ax.set_ylabel(f"amplitude of ${name}$")
                ax.text(
                    0.5, 0.5, "no complete revolution", transform=ax.transAxes,
                    ha="center", va="center", color="0.4",
                )

        if diverged:
            for ax in axs:
                _annotate_diverged(ax)
            note = f"diverged after {n_ok / spr:.3g} revolutions: finite part shown"
            title = f"{title}\n{note}" if title else note
        if title:
            fig.suptitle(title)
    return fig


# ----------------------------------------------------------------------------- force


def force_figure(traj, title: str = "") -> Figure:
    """Bearing force and orbits (Figs. 14-17).

    Panels: (a) oil-film force transmitted by one bearing, (f_x, f_y) in units of k2 delta,
    (b) journal orbit (x1, y1), (c) rotor orbit (x2, y2). ``traj`` (n, 10) are states at
    consecutive steps; non-finite rows (diverged) end the drawn part and are annotated.
    """
    u = _as_states(traj)
    n_ok = _finite_prefix(u)
    diverged = n_ok < u.shape[0]
    good = u[:n_ok]
    f = bearing_force(good) if n_ok else np.empty((0, 2))
    j = journal_position(good) if n_ok else np.empty((0, 2))
    with _style():
        fig = _new_figure(FORCE_FIGSIZE)
        axs = [fig.add_subplot(1, 3, i + 1) for i in range(3)]

        ax = axs[0]
        _plot_curve(ax, f[:, 0], f[:, 1])
        ax.set_xlabel(r"$f_x$ " + _FORCE_UNIT)
        ax.set_ylabel(r"$f_y$ " + _FORCE_UNIT)
        ax.set_title("(a) bearing transmitted force")
        _equal_aspect(ax)

        ax = axs[1]
        _plot_curve(ax, j[:, 0], j[:, 1])
        ax.set_xlabel("$x_1$")
        ax.set_ylabel("$y_1$")
        ax.set_title("(b) journal orbit")
        _equal_aspect(ax)

        ax = axs[2]
        _plot_curve(ax, good[:, _IDX["x2"]], good[:, _IDX["y2"]])
        ax.set_xlabel("$x_2$")
        ax.set_ylabel("$y_2$")
        ax.set_title("(c) rotor orbit")
        _equal_aspect(ax)

        if diverged:
            for ax in axs:
                _annotate_diverged(ax)
        if title:
            fig.suptitle(title)
    return fig
