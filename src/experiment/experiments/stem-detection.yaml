# The main job, the stem-detection study: what does finding the stem with a camera cost each
# planner? The planner sees only what perception found on the eye-in-hand camera's frames
# (sensor noise none or D435), against perfect knowledge (oracle) and against an injected
# error drawn at the strength perception measured (the control without a camera). Paired:
# every cell grows the same plants in repetition k, so differences between levels are not
# plant luck. The report opens with the answer in numbers.
name: stem-detection
seed: 2026
trials_per_cell: 20
scenario:
  stem_estimate:
    distribution: normal   # the injected control: depth along the ray dominates
    sigma_along_ray_m: 0.004
    sigma_across_ray_m: 0.002
    sigma_tilt_deg: 2
    sigma_radius_m: 0.001
    sigma_fruit_m: 0.003
factors:
  - path: crop.preset
    label: crop
    levels: [lab, greenhouse]
  - path: planner.name
    label: planner
    levels: [heuristic, navfn, straight]
  - paths: [stem_estimate.mode, camera.noise]
    label: stem estimate
    levels: [[oracle, none], [perceived, none], [perceived, d435], [injected, none]]
  - path: target.side
    label: fruit side
    levels: [front, behind]
