"""Table 1: for each (zeta0, p) the intervals of s in a window where the motion is periodic.

An interval is a maximal run of consecutive periodic points of the s-grid inside the window,
given by its first and last grid value (a single point gives ``(a, a)``). Points that are not
periodic (including diverged and not-run ones) break runs. s values are rounded to and
printed with the grid's decimals (e.g. 2 for a step of 0.05), so every writer is exact and
deterministic.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass

from pathlib import Path

import numpy as np

from ..study.grid import EDGE_RTOL, Interval

#: Most decimals inferred for a grid (beyond this, values are printed with this many).
MAX_DECIMALS = 12
#: Text of a cell without intervals, and of the interval dash (LaTeX: ``--``).
EMPTY_CELL = "–"
DASH = "–"



def _edge_eps(s: np.ndarray, window: tuple[float, float]) -> float:
    scale = max(1.0, float(np.max(np.abs(s), initial=0.0)), abs(window[0]), abs(window[1]))
    return EDGE_RTOL * scale


def _check_window(window: tuple[float, float]) -> tuple[float, float]:
    lo, hi = (float(w) for w in window)
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
        raise ValueError(f"window = {window!r}: must be (lo, hi) finite with lo <= hi")
    return lo, hi


def _check_grid(s: np.ndarray) -> np.ndarray:
    s = np.asarray(s, dtype=np.float64)
    if s.ndim != 1 or not np.all(np.isfinite(s)) or np.any(np.diff(s) <= 0):
        raise ValueError(f"s (shape {s.shape}) must be a finite, strictly increasing 1-D grid")
    return s


def periodic_intervals(s: np.ndarray, periodic: np.ndarray, window: tuple[float, float]) -> list[Interval]:
    """Maximal runs of consecutive periodic grid points inside ``window`` (inclusive).

    Parameters
    ----------
    s : strictly increasing grid (n,).
    periodic : bool (n,), True where the point is periodic.
    window : (lo, hi), inclusive up to a relative tolerance :data:`EDGE_RTOL`.

    Returns
    -------
    list of (first s, last s) per run, in increasing order.
    """
    s = _check_grid(s)
    periodic = np.asarray(periodic, dtype=bool)
    if periodic.shape != s.shape:
        raise ValueError(f"periodic has shape {periodic.shape}: must be {s.shape} like s")
    lo, hi = _check_window(window)
    eps = _edge_eps(s, (lo, hi))
    keep = periodic & (s >= lo - eps) & (s <= hi + eps)
    edges = np.diff(np.concatenate(([0], keep.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1) - 1
    return [(float(s[a]), float(s[b])) for a, b in zip(starts, stops)]


def grid_decimals(s: np.ndarray) -> int:
    """Fewest decimals that represent every grid value (to :data:`EDGE_RTOL`)."""
    s = np.asarray(s, dtype=np.float64)
    eps = EDGE_RTOL * max(1.0, float(np.max(np.abs(s), initial=0.0)))
    for d in range(MAX_DECIMALS + 1):
        if np.all(np.abs(s - np.round(s, d)) <= eps):
            return d
    return MAX_DECIMALS


@dataclass(frozen=True)
class Table1:
    """Periodic s-intervals per (zeta0, p).

    Attributes
    ----------
    s_window : (lo, hi) of s considered.
    zeta0 : row values.
    p : column values.
    intervals : ``intervals[i][j]`` are the (first, last) s-intervals of (zeta0[i], p[j]),
        rounded to ``decimals``.
    decimals : decimals of the s-grid, used to print s.
    """

    s_window: tuple[float, float]
    zeta0: tuple[float, ...]
    p: tuple[float, ...]
    intervals: tuple[tuple[tuple[Interval, ...], ...], ...]
    decimals: int

    def __post_init__(self) -> None:
        shape = (len(self.zeta0), len(self.p))
        if len(self.intervals) != shape[0] or any(len(row) != shape[1] for row in self.intervals):
            raise ValueError(f"Table1.intervals must be nested {shape[0]} x {shape[1]} like zeta0 x p")

    def cell(self, i: int, j: int) -> str:
        """Text of cell (zeta0[i], p[j]) with a Unicode dash, e.g. ``"2.35–2.80, 4.10"``."""
        return format_intervals(self.intervals[i][j], self.decimals)


def table1(
    s: np.ndarray,
    zeta0_values: np.ndarray,
    p_values: np.ndarray,
    periodic: np.ndarray,
    window: tuple[float, float],
) -> Table1:
    """Build Table 1 from a periodic mask ``(n_zeta0, n_p, n_s)`` on the grid ``s``."""
    s = _check_grid(s)
    zeta0 = tuple(float(z) for z in np.asarray(zeta0_values, dtype=np.float64).ravel())
    p = tuple(float(v) for v in np.asarray(p_values, dtype=np.float64).ravel())
    periodic = np.asarray(periodic, dtype=bool)
    if periodic.shape != (len(zeta0), len(p), s.size):
        raise ValueError(
            f"periodic has shape {periodic.shape}: must be (n_zeta0, n_p, n_s) = {(len(zeta0), len(p), s.size)}"
        )
    d = grid_decimals(s)
    rows = tuple(
        tuple(
            tuple((round(a, d), round(b, d)) for a, b in periodic_intervals(s, periodic[i, j], window))
            for j in range(len(p))
        )
        for i in range(len(zeta0))
    )
    return Table1(_check_window(window), zeta0, p, rows, d)


# ---------------------------------------------------------------------------- writers
def format_intervals(
    intervals: tuple[Interval, ...] | list[Interval], decimals: int, dash: str = DASH, empty: str = EMPTY_CELL
) -> str:
    """``"2.35–2.80, 4.10"``; a single point is one number; no interval gives ``empty``."""
    if not intervals:
        return empty

    def fmt(x: float) -> str:
        return f"{x:.{decimals}f}"

    return ", ".join(fmt(a) if a == b else f"{fmt(a)}{dash}{fmt(b)}" for a, b in intervals)


def _param(v: float) -> str:
    return f"{v:g}"


def window_text(window: tuple[float, float], decimals: int) -> str:
    """The one text of an s-window, e.g. ``"[2.35, 6.00]"``, used by every artefact that states it.

    Both edges get the same number of decimals: the grid's ``decimals``, or more where an edge
    needs them to be exact (a window [2.35, 6.0] on a grid of step 0.1 is ``[2.35, 6.00]``,
    never ``[2.4, 6.0]``).
    """
    lo, hi = _check_window(window)
    d = max(int(decimals), grid_decimals(np.array([lo, hi])))
    return f"[{lo:.{d}f}, {hi:.{d}f}]"


def _window_text(t: Table1) -> str:
    return window_text(t.s_window, t.decimals)


def _csv_corner(t: Table1) -> str:
    """First header cell of table1.csv: the row variable and the window the table covers."""
    return f"zeta0 (s in {_window_text(t)})"


def table1_markdown(t: Table1) -> str:
    """GitHub-flavoured Markdown table, rows zeta0, columns p."""
    header = ["ζ0"] + [f"p = {_param(v)}" for v in t.p]
    lines = [
        f"Table 1: intervals of s in {_window_text(t)} where the motion is periodic.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---" for _ in header) + "|",
    ]
    for i, z in enumerate(t.zeta0):
        cells = [_param(z)] + [t.cell(i, j) for j in range(len(t.p))]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table1_csv(t: Table1) -> str:
    """CSV, rows zeta0, columns ``p=<value>``; cells as in the Markdown table.

    The first header cell names the rows and the window, e.g. ``zeta0 (s in [2.35, 6.00])``.
    """
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([_csv_corner(t)] + [f"p={_param(v)}" for v in t.p])
    for i, z in enumerate(t.zeta0):
        writer.writerow([_param(z)] + [t.cell(i, j) for j in range(len(t.p))])
    return buf.getvalue()


def table1_latex(t: Table1) -> str:
    """booktabs ``tabular``, rows zeta0, columns p; dashes written as ``--``."""
    lines = [
        f"% Table 1: intervals of s in {_window_text(t)} where the motion is periodic.",
        r"\begin{tabular}{l" + "l" * len(t.p) + "}",
        r"\toprule",
        r"$\zeta_0$ & " + " & ".join(f"$p = {_param(v)}$" for v in t.p) + r" \\",
        r"\midrule",
    ]
    for i, z in enumerate(t.zeta0):
        cells = [format_intervals(t.intervals[i][j], t.decimals, dash="--", empty="--") for j in range(len(t.p))]
        lines.append(f"{_param(z)} & " + " & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def table1_json(t: Table1) -> str:
    """``{"s_window": [lo, hi], "rows": [{"zeta0", "p", "intervals": [[a, b], ...]}, ...]}``.

    Rows ordered by zeta0 then p; ``json.dumps(indent=2)`` without a trailing newline.
    """
    rows = [
        {"zeta0": z, "p": v, "intervals": [[a, b] for a, b in t.intervals[i][j]]}
        for i, z in enumerate(t.zeta0)
        for j, v in enumerate(t.p)
    ]
    return json.dumps({"s_window": [t.s_window[0], t.s_window[1]], "rows": rows}, indent=2)


def write_table1(out: Path, t: Table1, note: str = "") -> list[Path]:
    """Write table1.md (with ``note`` after it), .csv, .tex and .json into ``out``; returns the paths."""
    texts = {"table1.md": table1_markdown(t) + (f"\n{note}" if note else ""), "table1.csv": table1_csv(t),
             "table1.tex": table1_latex(t), "table1.json": table1_json(t) + "\n"}
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in texts.items():
        path = out / name
        path.write_bytes(text.encode("utf-8"))
        paths.append(path)
    return paths
