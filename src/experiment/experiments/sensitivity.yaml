# Sensitivity of harvest success to the physical assumptions that cannot be measured well:
# the stem-damage threshold, the stem's bending stiffness, the friction of plant parts and
# navfn's stem margin, each varied alone (one at a time) around its default while the others
# stay at theirs. Paired: repetition k grows the same plants and draws the same injected
# error in every cell, so a level's difference from the defaults row is the assumption's
# effect, not plant luck. The field-like injected error (normal, 2 cm along the ray) is on.
name: sensitivity
seed: 2026
trials_per_cell: 20
scenario:
  crop:
    preset: lab
  planner:
    name: navfn
  stem_estimate:
    mode: injected
    distribution: normal
factors:
  - paths: [thresholds.stem_damage_force_N, crop.stem_stiffness_Nm_per_rad,
            physics.plant_friction, planner.navfn.stem_margin_m]
    label: assumption
    levels:
      - [8, 10, 0.6, 0.02]    # the defaults
      - [4, 10, 0.6, 0.02]    # damage threshold halved
      - [16, 10, 0.6, 0.02]   # ... doubled
      - [8, 5, 0.6, 0.02]     # stem stiffness halved
      - [8, 20, 0.6, 0.02]    # ... doubled
      - [8, 10, 0.3, 0.02]    # plant friction halved
      - [8, 10, 1.0, 0.02]    # ... raised to 1
      - [8, 10, 0.6, 0.01]    # navfn stem margin halved
      - [8, 10, 0.6, 0.04]    # ... doubled
  - path: target.side
    label: fruit side
    levels: [front, behind]
