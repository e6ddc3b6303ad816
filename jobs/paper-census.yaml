# The attractor census of the published study: the same 5 x 4 cells and s-grid as paper.yaml,
# swept upward (the published method) and downward (coast-down, from the upward sweep's final
# state at s = 6), with 16 random starts per point; attractors grouped per point (docs/census.md).
# About 18x the RK4 steps of paper.yaml.
name: paper-census
model: {Pm: 0.2, Pk: 0.5, Pr: 0.3, b: 0.5, alpha: 0.735, zeta2: 0.02, gamma: 0.0285775}
grid:
  zeta0: [0.01, 0.02, 0.05, 0.1, 0.2]
  p: [0.5, 1, 2, 3]
  s: {start: 0.05, stop: 6.0, step: 0.05}
numerics: {steps_per_rev: 600, transient_revs: 1000, record_revs: 100, lyapunov: true}
initial_state: static
segment_points: 10
output: results/paper-census
report: {s_window: [2.35, 6.0], published: paper-table1.json}
figures:
  bifurcation: {zeta0: 0.05, p: 2}
  detail: {zeta0: 0.05, p: 3, s: [0.5, 0.55, 1.2, 2.35, 4.6]}
  forces: {zeta0: 0.05, s: 4.4}
  detail_revs: 100
census:
  directions: [up, down]
  ensemble: {size: 16, seed: 1}
  extend_revs: 8000
