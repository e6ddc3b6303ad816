"""Every kernel compiled into numba's cache ahead of the work that needs it, in parallel processes.

A process that finds a kernel missing from numba's cache compiles it, and processes started
together with an empty cache (a run's dask workers, a test suite's workers, a batch job's nodes)
all compile the same kernels at once. :func:`compile_kernels` compiles each kernel once instead:
the kernels are split into independent groups (:func:`kernel_groups`), one for the scalar kernels,
one per power-law mode for the lane kernels and one for the mixed lane kernel (a batched sweep of
cells of different closed-form p), and each group is compiled by calling the
kernels' own wrappers on a few revolutions in one of ``processes`` fresh processes. Distinct
groups compile distinct numba functions, so no two processes write the same cache index. A group
whose kernels are in the cache loads them (about 0.3 s) and compiles nothing.

The calls run the wrappers the pipeline runs (same argument types), so what they compile is what
a sweep, a census, an orbit task or a detail trajectory loads.
"""

from __future__ import annotations

import multiprocessing
import signal
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from .model import POWER_GENERAL, POWER_MIXED, mixable, power_mode
from .params import ModelParams, static_state

#: Speed ratio, suspension damping and step counts of the compiling calls: any values work; a
#: small step count and a few revolutions keep the calls' own integration negligible.
WARM_S, WARM_ZETA0, WARM_STEPS, WARM_REVS = 0.3, 0.05, 64, 2
#: One exponent of each power-law mode (rotorkernel.model.power_mode): the four closed forms and a
#: general p.
MODE_P = {power_mode(p): p for p in (0.5, 1.0, 2.0, 3.0, 1.7)}


@dataclass(frozen=True)
class KernelGroup:
    """Kernels compiled together: ``"scalar"`` (the scalar sweep with its refinement and Lyapunov
    companion, the trajectory kernel, the census's distance kernels; one compilation serves every
    exponent), ``"lanes"`` at exponent ``p`` (the lane kernel of p's power-law mode and its
    refinement attempt: the batched sweep, the census's ensembles, the orbits' stroboscopic map)
    or ``"mixed"`` (the mixed lane kernel and its attempt: a batch of cells of different closed-form
    p; ``p`` unused)."""

    kind: str
    p: float

    def describe(self) -> str:
        if self.kind == "mixed":
            return "lane kernels of mixed p"
        return "scalar kernels" if self.kind == "scalar" else f"lane kernels of p = {self.p:g}"

    def dispatchers(self) -> tuple:
        """The group's own numba dispatchers (the functions it compiles but those they inline)."""
        if self.kind == "scalar":
            from .continued import gap_kernel, within_kernel
            from .integrate import sweep_kernel
            from .revolution import trajectory_kernel

            return sweep_kernel, trajectory_kernel, within_kernel, gap_kernel
        from .lane_attempt import attempt_for
        from .lanes import _KERNELS

        mode = POWER_MIXED if self.kind == "mixed" else power_mode(self.p)
        return _KERNELS[mode], attempt_for(mode)

    def cached(self) -> bool:
        """Whether numba's cache holds every kernel of the group for the current sources (looked up
        without compiling: an index written for other sources does not count)."""
        return all(in_cache(d) for d in self.dispatchers())


def in_cache(dispatcher) -> bool:
    """Whether numba's cache holds a compilation of ``dispatcher`` (a ``cache=True`` kernel) for the
    current sources: its cache index, read without compiling (an index of other sources reads empty)."""
    return bool(dispatcher._cache._cache_file._load_index())


def kernel_groups(p_values) -> tuple[KernelGroup, ...]:
    """The groups that cover exponents ``p_values``: the scalar one, then one per power-law mode
    (the largest first: general p compiles the most code), then the mixed one where two or more
    closed-form p can share a sweep batch."""
    p_values = [float(p) for p in p_values]
    modes = sorted({power_mode(p) for p in p_values}, key=lambda m: (m != POWER_GENERAL, m))
    general = [p for p in p_values if power_mode(p) == POWER_GENERAL]
    mixed = (KernelGroup("mixed", 0.0),) if len({p for p in p_values if mixable(p)}) > 1 else ()
    return (KernelGroup("scalar", next(iter(p_values), 1.0)),
            *(KernelGroup("lanes", general[0] if m == POWER_GENERAL else MODE_P[m]) for m in modes), *mixed)


def compile_group(group: KernelGroup, params: ModelParams = ModelParams()) -> float:
    """Compile (or load) the kernels of ``group`` in this process; returns the wall seconds it took."""
    t0 = time.perf_counter()
    u0 = static_state()
    p = group.p
    if group.kind == "scalar":
        from .continued import gap_kernel, within_kernel
        from .integrate import sweep, trajectory

        sweep(u0, [WARM_S], WARM_ZETA0, p, params, steps_per_rev=WARM_STEPS, transient_revs=WARM_REVS,
              record_revs=WARM_REVS, max_steps_per_rev=2 * WARM_STEPS)
        trajectory(u0, WARM_S, WARM_ZETA0, p, params, steps_per_rev=WARM_STEPS, revs=1)
        points = np.zeros((2, 4))
        within_kernel(points, points, 1.0)
        gap_kernel(points)
    elif group.kind == "mixed":  # two lanes of two p at one level (no refinement): the mixed kernels alone
        from .lane_sweep import sweep_lanes

        sweep_lanes(np.tile(u0, (2, 1)), [WARM_S], [WARM_ZETA0] * 2, [0.5, 1.0],
                    params, steps_per_rev=WARM_STEPS, transient_revs=WARM_REVS, record_revs=WARM_REVS,
                    max_steps_per_rev=WARM_STEPS)
    else:
        from .ensemble import ensemble
        from .lane_sweep import sweep_lanes
        from .shooting import RotorMap, to_solver

        sweep_lanes(u0[None, :], [WARM_S], [WARM_ZETA0], p, params, steps_per_rev=WARM_STEPS,
                    transient_revs=WARM_REVS, record_revs=WARM_REVS, max_steps_per_rev=2 * WARM_STEPS)
        ensemble(u0[None, :], WARM_S, WARM_ZETA0, p, params, steps_per_rev=WARM_STEPS, transient_revs=WARM_REVS,
                 record_revs=WARM_REVS, max_steps_per_rev=2 * WARM_STEPS)
        RotorMap(WARM_ZETA0, p, params, WARM_STEPS).evaluate(to_solver(u0), WARM_S)
    return time.perf_counter() - t0


def _interrupts_to_the_caller() -> None:
    """In a compiling process: ignore Ctrl-C, which a terminal sends to the whole process group; the
    calling process answers it (and waits for the compilations under way, which end in seconds)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def compile_kernels(p_values, processes: int = 1, params: ModelParams = ModelParams()) -> dict[KernelGroup, float]:
    """Compile every kernel the exponents ``p_values`` need into numba's cache, if it is not there.

    ``processes`` > 1: the groups not in the cache are shared out among that many fresh (spawned)
    processes, which find numba's cache folder through the environment (:mod:`rotorkernel.cache`);
    1: compiled (or loaded) in this process. Returns each group's wall seconds (only those
    compiled, with several processes).
    """
    groups = kernel_groups(p_values)
    if processes > 1:
        groups = tuple(g for g in groups if not g.cached())
    if processes <= 1 or not groups:
        return {g: compile_group(g, params) for g in groups}
    pool = ProcessPoolExecutor(min(processes, len(groups)), mp_context=multiprocessing.get_context("spawn"),
                               initializer=_interrupts_to_the_caller)
    try:
        futures = {g: pool.submit(compile_group, g, params) for g in groups}
        return {g: f.result() for g, f in futures.items()}
    finally:  # interrupted: the groups not started are dropped, those under way end first
        pool.shutdown(wait=True, cancel_futures=True)
