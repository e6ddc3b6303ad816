"""Predicted sweep wall time for 1..1024 workers: the paper study and a census with ensembles.

Writes docs/scaling.png and prints the numbers docs/scaling.md quotes. Usage:

    python docs/scaling_figure.py [--ns-per-step NS]

The task cost is the plan's estimate (RK4 steps x the Lyapunov companion's share x
ns per step); ``--ns-per-step`` defaults to the kernel benchmark's 143 ns
(README, "Speed"), so the figure does not depend on how busy the machine is.
Every curve scales linearly with it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.plan.sweep import plan  # noqa: E402
from pipeline.commands.run import estimated_seconds  # noqa: E402
from pipeline.plan.scaling import (plan_chain_costs, predicted_wall_seconds, scaling_prediction,  # noqa: E402
                              with_independent_tasks)
from pipeline.study.study import load_study  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: ns per RK4 step of the kernel benchmark on the development machine (README, p = 3).
BENCH_NS_PER_STEP = 143.0
#: Independent starts per point of the census ensemble (the census proposal's `ensemble.size`).
ENSEMBLE_SIZE = 16
#: The largest worker count shown.
MAX_WORKERS = 1024
#: Worker counts quoted in the table.
QUOTED = (1, 2, 4, 8, 16, 20, 32, 64, 128, 256, 384, 512, 1024)


def curves(ns_per_step: float) -> dict[str, tuple[tuple[tuple[float, ...], ...], np.ndarray]]:
    """Each scenario's chains and the worker counts to simulate."""
    study = load_study(ROOT / "jobs" / "paper.yaml")
    the_plan = plan(study)
    paper = plan_chain_costs(the_plan, lambda t: estimated_seconds(study, t.steps, ns_per_step, 1))
    point = estimated_seconds(study, study.numerics.steps_per_point, ns_per_step, 1)
    n_points = len(the_plan.cells) * len(study.s)
    census = with_independent_tasks(paper, ENSEMBLE_SIZE * n_points, point)
    both_ways = with_independent_tasks(tuple(c + c for c in paper), ENSEMBLE_SIZE * n_points, point)
    every = np.arange(1, MAX_WORKERS + 1)
    sparse = np.unique(np.concatenate([np.geomspace(1, MAX_WORKERS, 120).round().astype(int), QUOTED]))
    return {"paper study: 20 chains x 12 segments": (paper, every),
            f"census: paper chains + {ENSEMBLE_SIZE} starts per point": (census, sparse),
            f"census with coast-down: 20 chains x 24 segments + {ENSEMBLE_SIZE} starts per point": (both_ways, sparse)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ns-per-step", type=float, default=BENCH_NS_PER_STEP)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "scaling.png")
    args = parser.parse_args()
    fig, ax = plt.subplots(figsize=(7.5, 4.8), dpi=120)
    for label, (chains, workers) in curves(args.ns_per_step).items():
        walls = np.array([predicted_wall_seconds(chains, int(w)) for w in workers])
        ax.loglog(workers, walls, label=label)
        pred = scaling_prediction(chains, 1)
        print(f"{label}: tasks {sum(len(c) for c in chains)}, work {pred.work_seconds:.0f} s, "
              f"critical path {pred.critical_path_seconds:.1f} s, useful workers {pred.useful_workers}")
        print("  " + ", ".join(f"{w}: {predicted_wall_seconds(chains, w):.1f} s" for w in QUOTED))
        ax.axhline(pred.critical_path_seconds, color=ax.lines[-1].get_color(), lw=0.6, ls=":")
        ax.axvline(pred.useful_workers, color=ax.lines[-1].get_color(), lw=0.6, ls="--")
    ax.set_xlabel("workers")
    ax.set_ylabel("predicted sweep wall time [s]")
    ax.set_title(f"List-scheduling prediction ({args.ns_per_step:g} ns per RK4 step)\n"
                 "dotted: critical path; dashed: largest useful worker count", fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, metadata={"Software": None})
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
