# The census's orbits as seeds of the orbits stage, and the tests' study (seconds): one cell
# (zeta0 0.2, p 0.5) at s = 0.584 and 0.586, where a stable period-2 orbit (|mu| = 0.96) coexists
# with the run-up's motion. The continuation starts at s = 0.584, above the period doubling of the
# period-1 branch (s = 0.5822, results/paper/bifurcations.md), so no branch of the low-s orbit or
# its doublings passes through that orbit and the sweep does not sit on it; the census's random
# starts find it, and it starts a branch of its own (origin census), stable up to its fold near
# s = 0.5867 (docs/orbits.md, "Seeds").
name: census-orbits-demo
grid:
  zeta0: [0.2]
  p: [0.5]
  s: [0.584, 0.586]
numerics: {steps_per_rev: 600, transient_revs: 300, record_revs: 50, max_steps_per_rev: 600}
segment_points: 2
orbits: {periods: [1, 2], s_range: [0.584, 0.6], max_steps_per_rev: 600}
census:
  directions: [up, down]
  ensemble: {size: 8, seed: 1}
  extend_revs: 300
