seed: 1
crop:
  preset: lab
  plants: 1
  row_x_m: 0.55
  plant_spacing_m: 0.33
  stem_height_m: [1.5, 2]
  stem_diameter_m: [0.01, 0.015]
  stem_head_diameter_m: 0.008
  segment_length_m: 0.1
  internode_m: [0.05, 0.1]
  phyllotaxis_deg: 137.5
  phyllotaxis_jitter_deg: 10
  leaf_density: 0.3
  leaf_zone_bottom_m: 0.3
  leaf_length_m: [0.12, 0.2]
  leaf_width_ratio: 0.45
  leaf_thickness_m: 0.002
  leaf_areal_density_kg_m2: 0.25
  petiole_length_m: [0.03, 0.08]
  petiole_pitch_deg: [40, 60]
  fruits_per_plant: 3
  fruit_cluster_size: 1
  fruit_height_m: [0.8, 1.2]
  fruit_length_m: [0.08, 0.12]
  fruit_diameter_m: [0.07, 0.1]
  fruit_bulk_density_kg_m3: [400, 600]
  peduncle_length_m: [0.03, 0.06]
  peduncle_diameter_m: [0.006, 0.012]
  fruit_offset_m: [0.04, 0.08]
  fruit_gap_m: 0.003
  peduncle_drop_deg: [15, 75]
  peduncle_break_force_N: 40
  wire_pin_spacing_m: [0.5, 1]
  wire_stiffness_N_per_m: 60
  wire_damping_ratio: 0.3
  stems_per_plant: 1
  stem_tilt_deg: 0
  stem_density_kg_m3: 900
  petiole_stiffness_Nm_per_rad: 0.02
  petiole_damping_ratio: 0.2
  peduncle_stiffness_Nm_per_rad: 2.5
  peduncle_damping_ratio: 0.3
  stem_stiffness_Nm_per_rad: 10
  stem_damping_ratio: 0.3
  stiffness_factor_max: 3
  leaf_droop_rad: [0.05, 0.3]
robot:
  urdf: ""
  base_link: base_link
  tip_link: tcp
  base_xy_m: [0, 0]
  base_yaw_rad: 0
  start_q: []
target:
  index: auto
  side: front
planner:
  name: heuristic
stem_estimate:
  mode: perceived
  distribution: fixed
  error_m: 0
  direction: random
  sigma_along_ray_m: 0.02
  sigma_across_ray_m: 0.004
  sigma_tilt_deg: 2
  sigma_radius_m: 0.001
  sigma_fruit_m: 0.003
  wrong_association_p: 0
  outlier_p: 0
  sigma_outlier_m: 0.02
look:
  views: 1
  distance_m: 0.4
  below_deg: 25
  spread_deg: 30
  height_m: 0
  hold_s: 0.15
  settle_max_s: 1.5
  speed_fraction: 0.8
  camera: ""
thresholds:
  grasp_position_m: 0.01
  grasp_angle_deg: 15
  stem_damage_force_N: 8
  hold_distance_m: 0.03
  cut_reach_m: 0.015
physics:
  rate_hz: 240
  solver_iterations: 10
  settle_s: 0.5
  motor_kp: 0.3
  grip_force_N: 60
  grasp_hold_s: 0.2
  max_speed_m_s: 20
  max_kinetic_energy_J: 50
  implicit_springs: true
  plant_friction: 0.6
camera:
  - name: camera
    mount: eye_in_hand
    link: camera_optical
    position_m: [-0.6, 0, 1.5]
    look_at_m: [0.55, 0, 1]
    width: 640
    height: 480
    fx: 615
    fy: 615
    cx: 319.5
    cy: 239.5
    near_m: 0.1
    far_m: 3
    noise: none
