# The chart stage's demonstration and the tests' study: the orbits demo's 2 cells (s 0.45 to 0.6,
# across the period doubling near s = 0.51), and that doubling continued in zeta0 from 0.04 to 0.07
# for each p (seconds per p at 600 steps per revolution).
name: chart-demo
grid:
  zeta0: [0.05]
  p: [1, 3]
  s: {start: 0.45, stop: 0.6, step: 0.05}
numerics: {steps_per_rev: 600, transient_revs: 30, record_revs: 24}
segment_points: 2
orbits: {periods: [1, 2], max_steps_per_rev: 600, chart: {zeta0_range: [0.04, 0.07], max_step: 0.01}}
