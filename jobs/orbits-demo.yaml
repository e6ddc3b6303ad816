# The orbit stage's demonstration and the tests' study: 2 cells, a short s-range (well under a minute).
name: orbits-demo
grid:
  zeta0: [0.05]
  p: [1, 3]
  s: {start: 0.3, stop: 0.9, step: 0.1}
numerics: {steps_per_rev: 600, transient_revs: 30, record_revs: 24}
segment_points: 4
orbits: {periods: [1, 2], max_steps_per_rev: 1200}
