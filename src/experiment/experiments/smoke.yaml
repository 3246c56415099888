# A small experiment for tests and quick checks: two planners, two errors, two sides.
name: smoke
seed: 7
trials_per_cell: 3
scenario:
  crop:
    preset: lab
  stem_estimate:
    mode: injected
    direction: random
factors:
  - path: planner.name
    label: planner
    levels: [heuristic, straight]
  - path: stem_estimate.error_m
    label: stem error
    levels: [0, 0.03]
  - path: target.side
    label: fruit side
    levels: [front, behind]
