# The main job, the stem-detection study: what does finding the stem with a camera cost each
# planner? The planner sees only what perception found on the eye-in-hand camera's frames
# (sensor noise none or D435), against perfect knowledge (oracle) and against an injected
# error drawn at the strength perception measured (the control without a camera). Paired:
# every cell grows the same plants in repetition k, so differences between levels are not
# plant luck. The report opens with the answer in numbers.
name: stem-detection
seed: 2026
trials_per_cell: 24
scenario:
  # The injected control at the strength perception measured: fitted (the report's "Perception's
  # stem error, fitted" table, FitStemErrorModel) on 154 perceived heuristic trials of lab
  # none/d435 and greenhouse none (cropsim 0.1.0 at f66af7b, seed 2026, look 0.55 m, 3 views):
  # lab d435 σ along 0.62 mm (bias +0.41), across 0.40 mm, 20 % outliers beyond 3 σ with
  # σ 10.2 mm, tilt 0.29°, radius 0.39 mm, fruit centre 0.21 mm, 0 % wrong association (lab
  # none 2 %). Perception is far better than the ±4.5 cm greenhouse stereo figure in the
  # core of its errors, and heavy-tailed: the outliers are what the control must carry.
  stem_estimate:
    distribution: normal
    sigma_along_ray_m: 0.0006
    sigma_across_ray_m: 0.0004
    outlier_p: 0.2
    sigma_outlier_m: 0.010
    sigma_tilt_deg: 0.3
    sigma_radius_m: 0.0004
    sigma_fruit_m: 0.0002
    wrong_association_p: 0.01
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
# Fewer cells before fewer trials: the camera without noise is measured in the lab only (its
# contrast with the D435 there isolates the sensor noise); the greenhouse runs the realistic
# sensor. Each planner then has 96 pairs for the D435 against perfect knowledge (48 for the
# noise-free camera).
exclude:
  - {crop: greenhouse, stem estimate: [perceived, none]}
