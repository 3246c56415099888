# A fruit in front of its stem (between the stem and the robot): the paper's Figure 7 case.
# Robot base frame B: the arm base at the origin, the plant row ~0.95 m ahead along +x.
tcp_start: [0.60, -0.10, 0.90, 0.0, 0.0, 0.0]   # x, y, z [m]; alpha, beta, gamma [rad]
fruit: {center_m: [0.89, 0.03, 0.95], radius_m: 0.04}
stem: {point_m: [0.95, 0.02, 0.0], direction: [0, 0, 1], radius_m: 0.006}
other_stems:
  - {point_m: [0.96, 0.35, 0.0], direction: [0, 0, 1], radius_m: 0.006}
  - {point_m: [0.94, -0.31, 0.0], direction: [0, 0, 1], radius_m: 0.006}
other_fruits:
  - {center_m: [0.90, 0.33, 1.10], radius_m: 0.04}
