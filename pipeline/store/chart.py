"""The chart group of a study's store: per p the bifurcation curves continued in (zeta0, s).

Layout of ``<output>/store.zarr/chart`` (one chunk per p in every array, so a p's task writes
whole chunks of its own):

- per curve ``[p, curve]``: ``curve_type`` (:data:`CURVE_TYPES` index, -1 unused),
  ``curve_period``, ``curve_n_points``, ``curve_stop_low`` and ``curve_stop_high``
  (:data:`rotorkernel.bifurcation_curves.STOPS` index: why each end stopped), ``curve_start_zeta0``
  and ``curve_start_s`` (the orbits stage's located bifurcation it was started from),
  ``curve_steps_per_rev`` (the step count it was continued at, its branch's) and
  ``curve_step_error`` (largest |s(2n) - s(n)| of its first, middle and last points, NaN if one
  was not located at 2n);
- per curve point ``[p, curve, point]`` (increasing zeta0): ``point_zeta0``, ``point_s``,
  ``point_multiplier[..., 2]`` (the critical multiplier, re and im);
- ``done[p]`` (written 0 for every p with the store, 1 once the p's curves are written) and
  ``seconds[p]``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import zarr

from rotorkernel.bifurcation_curves import CURVE_TYPES, STOPS, CurveSettings

from .checksums import create_checked_array, for_writing
from .segments import SegmentFlags

#: Name of the chart subgroup of the store.
GROUP = "chart"
#: Path of the group's done flags, one per p.
DONE = f"{GROUP}/done"
#: Curve slots per p: the paper's cells have at most 2 curves per p (a doubling, a Neimark-Sacker point).
MAX_CURVES = 16
#: Point slots per curve: the continuation's cap per direction, both directions.
MAX_CURVE_POINTS = 2 * CurveSettings.__dataclass_fields__["max_points"].default


def _covered(node: str) -> bool:
    """Every array of the group but its flags: a p's chunks, recomputed when one is damaged."""
    return node.startswith(f"{GROUP}/") and node != DONE


#: The chart stage's done flags for verification and repair (pipeline.store.segments).
CHART_SEGMENTS = (SegmentFlags(DONE, _covered, "chart p", per_p=True),)


def _array(g, name, shape, dtype, fill, dims, meaning: str) -> None:
    create_checked_array(g, name, shape=shape, chunks=(1,) + tuple(shape[1:]), dtype=dtype, fill_value=fill,
                         dimension_names=dims, attributes={"long_name": meaning})


def create_chart(root: zarr.Group, study) -> None:
    """Create the empty chart group in a store (a new one, or one whose orbits are already computed)."""
    g = root.create_group(GROUP)
    c, cd = (len(study.p), MAX_CURVES), ["p", "curve"]
    pt, ptd = (*c, MAX_CURVE_POINTS), cd + ["point"]
    for name, dtype, fill, meaning in (
            ("curve_type", np.int8, -1, "0 period-doubling, 1 neimark-sacker, -1 unused"),
            ("curve_period", np.int16, -1, "period of the orbits the curve's points lie on"),
            ("curve_n_points", np.int32, 0, "points on the curve"),
            ("curve_stop_low", np.int8, -1, "why the low-zeta0 end stopped: " + ", ".join(STOPS)),
            ("curve_stop_high", np.int8, -1, "why the high-zeta0 end stopped: " + ", ".join(STOPS)),
            ("curve_steps_per_rev", np.int32, -1, "RK4 steps per revolution the curve was continued at")):
        _array(g, name, c, dtype, fill, cd, meaning)
    _array(g, "curve_start_zeta0", c, np.float64, np.nan, cd, "zeta0 of the located bifurcation it started from")
    _array(g, "curve_start_s", c, np.float64, np.nan, cd, "s of the located bifurcation it started from")
    _array(g, "curve_step_error", c, np.float64, np.nan, cd, "largest |s(2n) - s(n)| of its first, middle, last points")
    _array(g, "point_zeta0", pt, np.float64, np.nan, ptd, "zeta0 of the curve point")
    _array(g, "point_s", pt, np.float64, np.nan, ptd, "speed ratio of the curve point")
    _array(g, "point_multiplier", (*pt, 2), np.float64, np.nan, ptd + ["part"], "critical multiplier (re, im)")
    _array(g, "done", (len(study.p),), np.uint8, 0, ["p"], "1 once the p's curves are written")
    for_writing(g["done"])[...] = 0  # every flag on disk from the start, so a deleted one is detectable
    _array(g, "seconds", (len(study.p),), np.float64, np.nan, ["p"], "wall seconds of the p's task")


def chart_group(path: Path | str, mode: str = "r") -> zarr.Group:
    return zarr.open_group(str(path), mode=mode, zarr_format=3, use_consolidated=False)[GROUP]


def _p_arrays(curves, starts, errors) -> dict[str, np.ndarray]:
    """The p's chunks of every array (fill-valued where unused) from its curves, their starts ((zeta0, s,
    steps per revolution)) and their step errors."""
    if len(curves) > MAX_CURVES:
        raise ValueError(f"{len(curves)} curves: the store holds at most {MAX_CURVES} per p")
    out = {n: np.full(shape, fill, dtype) for n, shape, fill, dtype in (
        ("curve_type", MAX_CURVES, -1, np.int8), ("curve_period", MAX_CURVES, -1, np.int16),
        ("curve_n_points", MAX_CURVES, 0, np.int32), ("curve_stop_low", MAX_CURVES, -1, np.int8),
        ("curve_stop_high", MAX_CURVES, -1, np.int8), ("curve_start_zeta0", MAX_CURVES, np.nan, np.float64),
        ("curve_start_s", MAX_CURVES, np.nan, np.float64), ("curve_steps_per_rev", MAX_CURVES, -1, np.int32),
        ("curve_step_error", MAX_CURVES, np.nan, np.float64),
        ("point_zeta0", (MAX_CURVES, MAX_CURVE_POINTS), np.nan, np.float64),
        ("point_s", (MAX_CURVES, MAX_CURVE_POINTS), np.nan, np.float64),
        ("point_multiplier", (MAX_CURVES, MAX_CURVE_POINTS, 2), np.nan, np.float64))}
    for k, (curve, (z0, s0, steps), error) in enumerate(zip(curves, starts, errors, strict=True)):
        n = len(curve.points)
        if n > MAX_CURVE_POINTS:
            raise ValueError(f"curve {k}: {n} points: the store holds at most {MAX_CURVE_POINTS}")
        out["curve_type"][k], out["curve_period"][k] = CURVE_TYPES.index(curve.type), curve.period
        out["curve_n_points"][k] = n
        out["curve_stop_low"][k], out["curve_stop_high"][k] = STOPS.index(curve.stop_low), STOPS.index(curve.stop_high)
        out["curve_start_zeta0"][k], out["curve_start_s"][k] = z0, s0
        out["curve_steps_per_rev"][k], out["curve_step_error"][k] = steps, error
        out["point_zeta0"][k, :n] = [q.zeta0 for q in curve.points]
        out["point_s"][k, :n] = [q.s for q in curve.points]
        out["point_multiplier"][k, :n] = np.array([(q.multiplier.real, q.multiplier.imag) for q in curve.points]
                                                  ).reshape(n, 2)
    return out


def write_p(path: Path | str, ip: int, curves, starts, errors, seconds: float) -> None:
    """Write one p's curves (whole chunks), then its done flag."""
    g = chart_group(path, "r+")
    for name, values in _p_arrays(curves, starts, errors).items():
        for_writing(g[name])[ip] = values
    for_writing(g["seconds"])[ip] = seconds
    for_writing(g["done"])[ip] = 1


def read_curves(root: zarr.Group) -> list[dict]:
    """Every stored curve of a done p as a plain dict: ip, type, period, stops, start, points' zeta0, s, multiplier."""
    g = root[GROUP]
    a = {name: np.asarray(g[name][...]) for name in g.array_keys()}
    out = []
    for ip, k in zip(*np.nonzero((a["curve_type"] >= 0) & (a["done"][:, None] == 1))):
        n = int(a["curve_n_points"][ip, k])
        out.append({"ip": int(ip), "type": CURVE_TYPES[a["curve_type"][ip, k]], "period": int(a["curve_period"][ip, k]),
                    "stop_low": STOPS[a["curve_stop_low"][ip, k]], "stop_high": STOPS[a["curve_stop_high"][ip, k]],
                    "start": [float(a["curve_start_zeta0"][ip, k]), float(a["curve_start_s"][ip, k])],
                    "steps_per_rev": int(a["curve_steps_per_rev"][ip, k]),
                    "step_error": float(a["curve_step_error"][ip, k]),
                    "zeta0": a["point_zeta0"][ip, k, :n], "s": a["point_s"][ip, k, :n],
                    "multiplier": a["point_multiplier"][ip, k, :n]})
    return out
