"""rotorkernel.warmup: the kernels compiled ahead, in parallel processes, are all the work needs.

In a fresh numba cache, ``compile_kernels`` must leave nothing for a later process to compile: a
process that then runs the sweep (refined, with its Lyapunov companion), the batched sweep, an
ensemble, a periodic orbit and a trajectory at other speeds and step counts adds no file to the
cache.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from rotorkernel.model import POWER_GENERAL, POWER_HALF, POWER_MIXED, POWER_ONE, POWER_THREE, POWER_TWO, power_mode
from rotorkernel.warmup import kernel_groups


@pytest.mark.parametrize("p_values, want", [
    # two or more closed-form p: their cells can share a sweep batch, so the mixed kernels too
    ([0.5, 1, 2, 3], [("scalar", None), ("lanes", POWER_HALF), ("lanes", POWER_ONE), ("lanes", POWER_TWO),
                      ("lanes", POWER_THREE), ("mixed", POWER_MIXED)]),
    ([3.0, 3], [("scalar", None), ("lanes", POWER_THREE)]),
    # general exponents share one kernel, compiled first (the largest); it is compiled at a p of the list
    ([2, 1.7, 2.5], [("scalar", None), ("lanes", POWER_GENERAL), ("lanes", POWER_TWO)]),
])
def test_kernel_groups_are_the_scalar_one_and_one_per_power_law_mode(p_values, want):
    groups = kernel_groups(p_values)
    modes = {"scalar": lambda g: None, "mixed": lambda g: POWER_MIXED, "lanes": lambda g: power_mode(g.p)}
    assert [(g.kind, modes[g.kind](g)) for g in groups] == want
    general = [g.p for g in groups if g.kind == "lanes" and power_mode(g.p) == POWER_GENERAL]
    assert all(p in [float(q) for q in p_values] for p in general)  # the general kernel at a p of the study
    assert groups[0].describe() == "scalar kernels"


#: In a fresh process: whether each group is cached, then (with an argument) the work of a run at p.
PROBE = textwrap.dedent("""
    import sys
    import numpy as np
    from rotorkernel import ModelParams, ensemble, periodic_orbit, static_state, sweep, trajectory
    from rotorkernel.lane_sweep import sweep_lanes
    from rotorkernel.warmup import kernel_groups
    p = float(sys.argv[1])
    print(" ".join(str(g.cached()) for g in kernel_groups([p])))
    if sys.argv[2:] == ["work"]:
        u0 = static_state()
        sweep(u0, [0.4, 0.6], 0.02, p, steps_per_rev=100, transient_revs=5, record_revs=3, max_steps_per_rev=400,
              after_divergence="continue")
        sweep(u0, [0.4], 0.02, p, steps_per_rev=100, transient_revs=5, record_revs=3, lyapunov=False)
        sweep_lanes(np.tile(u0, (3, 1)), [0.4, 0.6], [0.01, 0.02, 0.2], p, steps_per_rev=100, transient_revs=5,
                    record_revs=3, max_steps_per_rev=400)
        ensemble(np.tile(u0, (9, 1)), 0.4, 0.02, p, steps_per_rev=100, transient_revs=5, record_revs=3,
                 max_steps_per_rev=200)
        warm = sweep(u0, [0.3], 0.05, p, steps_per_rev=100, transient_revs=200, record_revs=1).final_state[0]
        periodic_orbit(warm, 0.3, 0.05, p, steps_per_rev=100, max_steps_per_rev=200)
        trajectory(u0, 0.4, 0.02, p, steps_per_rev=100, revs=2)
""")


def _probe(env, p, *work):
    proc = subprocess.run([sys.executable, "-c", PROBE, str(p), *work], env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


def _cache_files(root):
    return sorted(os.path.relpath(os.path.join(d, f), root) for d, _, files in os.walk(root) for f in files)


def test_compiled_kernels_leave_nothing_for_the_work_to_compile(tmp_path):
    cache = tmp_path / "numba"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    assert _probe(env, 3.0) == ["False", "False"]
    compile_run = subprocess.run([sys.executable, "-c", "from rotorkernel.warmup import compile_kernels; "
                                  "print(len(compile_kernels([3.0], processes=2)))"],
                                 env=env, capture_output=True, text=True, timeout=600)
    assert compile_run.returncode == 0, compile_run.stderr
    assert compile_run.stdout.split() == ["2"]  # both groups compiled, each in its own process
    compiled = _cache_files(cache)
    assert _probe(env, 3.0, "work") == ["True", "True"]
    assert _cache_files(cache) == compiled, "the work compiled kernels the warm-up had not"
