# The orbit stage's demonstration and the tests' study: 2 cells over s 0.45 to 0.6, across the
# period doubling near s = 0.51, with the period-2 branches (seconds). A stretch that fails the
# n/2n check is not refined (max 600), its points are kept as they are; only a stalled
# continuation would be (docs/model.md section 11).
name: orbits-demo
grid:
  zeta0: [0.05]
  p: [1, 3]
  s: {start: 0.45, stop: 0.6, step: 0.05}
numerics: {steps_per_rev: 600, transient_revs: 30, record_revs: 24}
segment_points: 2
orbits: {periods: [1, 2], max_steps_per_rev: 600}
