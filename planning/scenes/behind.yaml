# A fruit beside and behind its stem, seen from the robot: the paper's Figure 8 case.
# The heuristic planner goes round the entry circle and approaches radially, towards the
# robot's side; the navigation function passes close to the stem.
tcp_start: [0.60, -0.10, 0.90, 0.0, 0.0, 0.0]   # x, y, z [m]; alpha, beta, gamma [rad]
fruit: {center_m: [0.98, 0.07, 1.00], radius_m: 0.04}
stem: {point_m: [0.95, 0.02, 0.0], direction: [0, 0, 1], radius_m: 0.006}
other_stems:
  - {point_m: [0.96, 0.35, 0.0], direction: [0, 0, 1], radius_m: 0.006}
  - {point_m: [0.94, -0.31, 0.0], direction: [0, 0, 1], radius_m: 0.006}
