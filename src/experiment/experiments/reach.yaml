# Reach with a perfect stem estimate: how often does each planner harvest a fruit in front of
# or behind its stem when the planner knows the stem exactly? Failures here are the arm's and
# the planners' own (joint limits, links or gripper against the stem), not perception's.
name: reach
seed: 2026
trials_per_cell: 100     # Wilson 95 % half-width <= 9.8 % in every cell
scenario:
  crop:
    preset: lab
  stem_estimate:
    mode: injected
    error_m: 0
factors:
  - path: planner.name
    label: planner
    levels: [heuristic, navfn]
  - path: target.side
    label: fruit side
    levels: [front, behind]
