# The published study on a SLURM cluster through dask-jobqueue (pip install -e ".[hpc]").
# Each batch job runs one single-threaded dask worker; 20 jobs match the 20 cells (chains).
name: paper-slurm
model: {Pm: 0.2, Pk: 0.5, Pr: 0.3, b: 0.5, alpha: 0.735, zeta2: 0.02, gamma: 0.0285775}
grid:
  zeta0: [0.01, 0.02, 0.05, 0.1, 0.2]
  p: [0.5, 1, 2, 3]
  s: {start: 0.05, stop: 6.0, step: 0.05}
numerics: {steps_per_rev: 600, transient_revs: 1000, record_revs: 100, lyapunov: true}
initial_state: static
segment_points: 10
output: results/paper-slurm
report: {s_window: [2.35, 6.0]}
figures:
  bifurcation: {zeta0: 0.05, p: 3}                          # Fig. 3
  detail: {zeta0: 0.05, p: 3, s: [0.5, 0.55, 1.2, 2.35, 4.6]}  # Figs. 4-8
  forces: {zeta0: 0.05, s: 4.4}                              # Figs. 14-17, one per p
  detail_revs: 100
orbits: {periods: [1, 2], chart: {zeta0_range: [0.005, 0.3]}}  # periodic orbits, bifurcations, stability chart (docs/orbits.md)
execution:
  cluster:
    kind: slurm
    jobs: 20
    options: {cores: 1, processes: 1, memory: 2GiB, walltime: "01:00:00", queue: normal, account: myproject}
