# The main job, the stem-detection study: what does finding the stem with a camera cost each
# planner? The planner sees only what perception found on the eye-in-hand camera's frames
# (sensor noise none or D435), against perfect knowledge (oracle) and against an injected
# error drawn at the strength perception measured (the control without a camera). Paired:
# every cell grows the same plants in repetition k, so differences between levels are not
# plant luck. The report opens with the answer in numbers.
name: stem-detection
seed: 2026
trials_per_cell: 40
scenario:
  # The injected control at the strength perception measured with the D435: fitted (the
  # report's "Perception's stem error, fitted" table, FitStemErrorModel, row "all crops,
  # perceived/d435") on 166 perceived trials of this experiment (144 lab, 22 greenhouse; all
  # three planners; cropsim 0.1.0 at b01cf96, seed 2026): σ along the ray 0.57 mm (bias
  # +0.31), across 0.29 mm, 14 % outliers beyond 3 σ with σ 3.6 mm, tilt 0.28°, radius
  # 0.37 mm, fruit centre 0.27 mm; no wrong association in those 166 (1 in 20 greenhouse trials
  # of an earlier run: 0.5 % pooled). Far better than the ±4.5 cm greenhouse stereo figure in
  # the core of its errors, and heavy-tailed: the outliers are what the control must carry.
  stem_estimate:
    distribution: normal
    sigma_along_ray_m: 0.00057
    sigma_across_ray_m: 0.00029
    outlier_p: 0.14
    sigma_outlier_m: 0.0036
    sigma_tilt_deg: 0.28
    sigma_radius_m: 0.00037
    sigma_fruit_m: 0.00027
    wrong_association_p: 0.005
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
# sensor. Each planner then has 160 pairs for the D435 against perfect knowledge (80 for the
# noise-free camera).
exclude:
  - {crop: greenhouse, stem estimate: [perceived, none]}
