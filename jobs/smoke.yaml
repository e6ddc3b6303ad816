# A first try and the tests' study: 2 cells, 15 s-points, short transients (seconds).
name: smoke
grid:
  zeta0: [0.05]
  p: [1, 3]
  s: {start: 0.5, stop: 4.7, step: 0.3}
numerics: {steps_per_rev: 600, transient_revs: 30, record_revs: 24}
segment_points: 4
report: {s_window: [2.3, 4.7]}
figures:
  bifurcation: {zeta0: 0.05, p: 3}
  detail: {zeta0: 0.05, p: 3, s: [0.5, 2.3]}
  forces: {zeta0: 0.05, s: 4.4}
  detail_revs: 8
