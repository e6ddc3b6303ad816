"""Figure style and saving: rc settings, labels, shared drawing helpers, byte-deterministic PNG/SVG."""

from __future__ import annotations

import math
import os
import uuid
from contextlib import contextmanager
from io import BytesIO
from pathlib import Path

import numpy as np
from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure

from rotorkernel.params import STATE_VARS

from .mathtext_cache import shared_parses

#: Resolution of the PNG files (and of the rasterized layers inside the SVG files): the
#: 300 dpi journals ask of halftone figures.
PNG_DPI = 300
#: Fixed salt for the ids matplotlib writes into SVG files (determinism).
SVG_HASHSALT = "rotorpipe"
#: rc settings while a figure is saved: SVG ids from the fixed salt, SVG text as paths (no font
#: needed to view it), and no default layout engine, so that ``set_layout_engine(None)`` leaves none.
SAVE_RC = {"svg.hashsalt": SVG_HASHSALT, "svg.fonttype": "path", "figure.autolayout": False,
           "figure.constrained_layout.use": False}

#: Widths of a two-column journal page, inches: one column and the full text width.
SINGLE_COLUMN_IN = 3.5
DOUBLE_COLUMN_IN = 7.2

BIFURCATION_FIGSIZE = (DOUBLE_COLUMN_IN, 5.0)
DETAIL_FIGSIZE = (DOUBLE_COLUMN_IN, 4.9)
FORCE_FIGSIZE = (DOUBLE_COLUMN_IN, 2.7)

#: Diameter (points) of a sample dot in bifurcation diagrams: 1.2 pt = 0.42 mm, five pixels at
#: PNG_DPI, the smallest dot that a 300 dpi print still shows as a dot (not sub-pixel).
BIFURCATION_MARKER_PT = 1.2

#: Line plots with more points than this are rasterized in vector output.
RASTER_THRESHOLD = 2000

#: Text sizes (points) of a journal figure printed at its own size: 8 pt, titles 9 pt.
STYLE = {
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
    "figure.titlesize": 9,
    "lines.linewidth": 0.5,
    "axes.linewidth": 0.6,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.4,
    "axes.formatter.useoffset": False,
    "axes.formatter.limits": (-4, 5),
    "mathtext.fontset": "dejavusans",
    "figure.constrained_layout.h_pad": 0.02,
    "figure.constrained_layout.w_pad": 0.02,
}

S_LABEL = r"$s=\omega/\omega_n$"
FREQ_LABEL = "frequency / rotation frequency"
FORCE_UNIT = r"$[k_2\delta]$"
#: Units of the state variables in axis labels (docs/model.md): positions in clearances delta,
#: velocities d/dtau in delta per radian of the rotor angle tau.
UNIT = {
    "x0": r"\delta", "y0": r"\delta", "x2": r"\delta", "y2": r"\delta", "x1": r"\delta", "y1": r"\delta",
    "vx0": r"\delta/\mathrm{rad}", "vy0": r"\delta/\mathrm{rad}", "vx2": r"\delta/\mathrm{rad}",
    "vy2": r"\delta/\mathrm{rad}", "eps": "1", "phi": r"\mathrm{rad}",
}

STATE_INDEX = {name: i for i, name in enumerate(STATE_VARS)}

# Paper symbols (mathtext, without the "$" and the "(nT)" suffix).
SYMBOL = {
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


def axis_label(var: str, at_section: bool = False) -> str:
    r"""Mathtext axis label with its unit: ``$x_2\ [\delta]$``, ``$x_2'=dx_2/d\tau\ [\delta/rad]$``.

    A velocity says what the prime means (d/dtau, tau the rotor angle); ``at_section`` adds
    ``(nT)``, the value on the stroboscopic section.
    """
    sym = SYMBOL[var]
    nt = "(nT)" if at_section else ""
    if var.startswith("v"):
        base = SYMBOL[var[1:]]
        text = rf"{sym}{nt}=\mathrm{{d}}{base}/\mathrm{{d}}\tau"
    else:
        text = f"{sym}{nt}"
    unit = UNIT[var]
    return f"${text}$" if unit == "1" else rf"${text}\ [{unit}]$"


def panel_letter(i: int) -> str:
    """``(a)``, ``(b)``, ... ``(z)``, ``(aa)``, ... for panel ``i`` (from 0)."""
    text = ""
    i += 1
    while i:
        i, r = divmod(i - 1, 26)
        text = chr(ord("a") + r) + text
    return f"({text})"


def panel_title(ax, i: int, text: str = "", **kw) -> None:
    """Title of panel ``i``: its letter, then ``text``, on the left."""
    ax.set_title(f"{panel_letter(i)} {text}".rstrip(), loc="left", **kw)


def fmt_number(value: float) -> str:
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
        parts.append(r"\zeta_0=" + fmt_number(zeta0))
    if p is not None:
        parts.append("p=" + fmt_number(p))
    if s is not None:
        parts.append("s=" + fmt_number(s))
    if not parts:
        return ""
    return "$" + r",\ ".join(parts) + "$"


@contextmanager
def style():
    with rc_context(STYLE):
        yield


def new_figure(figsize: tuple[float, float]) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def as_states(traj, name: str = "traj") -> np.ndarray:
    a = np.asarray(traj, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != len(STATE_VARS):
        raise ValueError(f"{name} must have shape (n, {len(STATE_VARS)}), got {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} is empty")
    return a


def finite_prefix(traj: np.ndarray) -> int:
    """Number of leading rows whose every entry is finite."""
    bad = ~np.all(np.isfinite(traj), axis=1)
    return int(np.argmax(bad)) if bad.any() else traj.shape[0]


def plot_curve(ax, x, y, **kw):
    kw.setdefault("color", "k")
    kw.setdefault("rasterized", len(x) > RASTER_THRESHOLD)
    return ax.plot(x, y, **kw)[0]


def annotate_diverged(ax, text: str = "diverged") -> None:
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


def equal_aspect(ax) -> None:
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


def figure_bytes(fig: Figure, dpi: int = PNG_DPI) -> tuple[bytes, bytes]:
    """The figure as PNG and SVG bytes, byte-deterministic: the PNG carries no "Software" tag, the
    SVG no date and fixed element ids, so the same figure always gives the same bytes.

    The bytes are ``savefig``'s, PNG first, then SVG (whose layout starts from the PNG's), made
    with fewer passes: mathtext parsed once per expression (:mod:`.mathtext_cache`) and each layout
    without a draw of its own (:func:`_saved`).
    """
    with rc_context(SAVE_RC), shared_parses():
        return (_saved(fig, "png", dpi, FigureCanvasAgg, {"Software": None}),
                _saved(fig, "svg", dpi, FigureCanvasSVG, {"Date": None}))


def _saved(fig: Figure, fmt: str, dpi: int, canvas_class: type, metadata: dict) -> bytes:
    """``fig.savefig(format=fmt, dpi=dpi)`` with its layout pass reduced to the layout itself.

    ``savefig`` lays out a figure that has a layout engine by drawing it at ``dpi`` with every
    drawing operation switched off (the engine runs at the start of that draw and measures the text
    with the renderer of the format's canvas, ``canvas_class``), then draws it for real with the
    engine off. The artists' part of the first draw only repeats what the real draw does. Here the
    engine runs alone, as it would there (it applies each Axes' aspect before measuring it), then
    ``savefig`` draws with the engine off. A figure of :func:`new_figure` has an Agg canvas, a
    layout engine, no subfigures and no Axes locators; any other is saved by ``savefig`` alone.
    """
    buf = BytesIO()
    engine, canvas, screen_dpi = fig.get_layout_engine(), fig.canvas, fig.dpi
    if (engine is None or fig.subfigs or not isinstance(canvas, FigureCanvasAgg)
            or any(ax.get_axes_locator() for ax in fig.axes)):
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata)
        return buf.getvalue()
    try:
        if not isinstance(canvas, canvas_class):
            canvas_class(fig)  # the figure's canvas while the layout measures
        fig.dpi = dpi
        engine.execute(fig)
    finally:
        fig.set_canvas(canvas)
        fig.dpi = screen_dpi
    fig.set_layout_engine(None)
    try:
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata)
    finally:
        fig.set_layout_engine(engine)
    return buf.getvalue()


def write_figure_files(stem: Path, png_bytes: bytes, svg_bytes: bytes) -> list[Path]:
    """Write ``<stem>.png`` and ``<stem>.svg`` atomically (parent folders created); ``[png_path, svg_path]``.

    The suffixes are appended to the full name (``fig05_s2.35`` gives ``fig05_s2.35.png``).
    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    png = stem.with_name(stem.name + ".png")
    svg = stem.with_name(stem.name + ".svg")
    _atomic_write(png, png_bytes)
    _atomic_write(svg, svg_bytes)
    return [png, svg]


def save_figure(fig: Figure, stem: Path, dpi: int = PNG_DPI) -> list[Path]:
    """Write ``<stem>.png`` and ``<stem>.svg`` byte-deterministically (:func:`figure_bytes`).

    Files are written atomically; parent folders are created (:func:`write_figure_files`).
    Returns ``[png_path, svg_path]``. Figures are built without pyplot, so nothing
    keeps them alive once the caller drops them.
    """
    return write_figure_files(stem, *figure_bytes(fig, dpi))
