# The main job: how does an error in the stem estimate change harvest success, per planner
# and fruit side? Ground truth plus an injected stem offset of the given magnitude in a
# random horizontal direction; the lab preset (one plant, few leaves).
name: stem-error
seed: 2026
trials_per_cell: 45      # Wilson 95 % half-width <= 14.6 % in every cell
scenario:
  crop:
    preset: lab
  stem_estimate:
    mode: injected
    direction: random
factors:
  - path: planner.name
    label: planner
    levels: [heuristic, navfn, straight]
  - path: stem_estimate.error_m
    label: stem error
    levels: [0, 0.005, 0.01, 0.02, 0.03, 0.05]
  - path: target.side
    label: fruit side
    levels: [front, behind]
