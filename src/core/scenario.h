#pragma once
/// The trial scenario: every input of one trial, loaded strictly from YAML (see README,
/// "Scenario format"), with defaults that can be written back. Key layout (dotted paths,
/// addressed by the experiment runner): seed, crop.*, robot.*, target.*, planner.*,
/// stem_estimate.*, thresholds.*, physics.*.
///
/// Crop quantities with a natural spread are `Range`s: in YAML either a number (fixed) or
/// `[lo, hi]` (drawn uniformly per plant part from the scenario's seeded "crop" stream).
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <string>
#include <vector>

#include "core/depth_frame.h"

namespace cropsim {

class YamlMap;

struct Range {
  double lo = 0;
  double hi = 0;
};

/// Crop parameters (parameters.md "The crop" and "compliance"). Defaults are the `lab` preset.
struct CropConfig {
  std::string preset = "lab";         // lab | greenhouse: defaults of every field below
  int plants = 1;                     // plants in the row
  double row_x_m = 0.55;              // x of the row (the robot base stands at x≈0)
  Range plant_spacing_m{0.33, 0.33};  // along y (0.15–0.45)
  Range stem_height_m{1.5, 2.0};
  Range stem_diameter_m{0.010, 0.015};  // at the foot
  double stem_head_diameter_m = 0.008;  // at the top (linear taper)
  double segment_length_m = 0.10;       // stem segment (one sprung joint each)
  Range internode_m{0.05, 0.10};
  double phyllotaxis_deg = 137.5;      // divergence angle between successive nodes
  double phyllotaxis_jitter_deg = 10;  // ± uniform
  double leaf_density = 0.3;           // multiplier on leaves per plant (1 = one per node)
  double leaf_zone_bottom_m = 0.3;     // no leaves below this height
  Range leaf_length_m{0.12, 0.20};     // blade
  double leaf_width_ratio = 0.45;      // blade width / length
  double leaf_thickness_m = 0.002;
  double leaf_areal_density_kg_m2 = 0.25;
  Range petiole_length_m{0.03, 0.08};
  Range petiole_pitch_deg{40, 60};  // below the horizontal
  Range fruits_per_plant{3, 3};     // clusters × fruits per cluster, rounded
  Range fruit_cluster_size{1, 1};   // fruits sharing a node
  Range fruit_height_m{0.8, 1.2};   // fruit centres
  Range fruit_length_m{0.08, 0.12};
  Range fruit_diameter_m{0.07, 0.10};
  Range fruit_mass_kg{0.15, 0.25};
  Range peduncle_length_m{0.03, 0.06};
  Range peduncle_diameter_m{0.006, 0.012};
  Range fruit_offset_m{0.04, 0.08};    // fruit centre from the stem axis
  double peduncle_break_force_N = 40;  // fruit knocked off above this pull
  Range wire_pin_spacing_m{0.5, 1.0};
  double stem_density_kg_m3 = 900;
  // Compliance: nominal springs, each randomised by a log-uniform factor in [1/f, f].
  double petiole_stiffness_Nm_per_rad = 0.02;
  double petiole_damping_ratio = 0.2;
  double peduncle_stiffness_Nm_per_rad = 2.5;
  double peduncle_damping_ratio = 0.3;
  double stem_stiffness_Nm_per_rad = 10;  // per 10 cm segment
  double stem_damping_ratio = 0.3;
  double stiffness_factor_max = 3;
  Range leaf_droop_rad{0.05, 0.3};  // petiole springs are clamped so gravity droops this much
};

/// Fills `crop` with the defaults of preset "lab" or "greenhouse".
CropConfig CropPreset(const std::string& preset);

struct RobotConfig {
  std::string urdf;  // empty: the built-in arm
  std::string base_link = "base_link";
  std::string tip_link = "tcp";
  std::vector<double> base_xy_m{0.0, 0.0};  // robot base in W
  double base_yaw_rad = 0;                  // 0: facing +x, towards the row
  std::vector<double> start_q;              // empty: the built-in arm's ready pose
};

struct TargetConfig {
  std::string index = "auto";  // a fruit number (plant by plant), "auto" (first reachable
                               // fruit on `side`, nearest the robot first) or "each"
  std::string side = "any";    // front | behind | any, relative to the robot
};

struct StemEstimateConfig {
  std::string mode = "oracle";       // oracle | injected
  double error_m = 0;                // injected offset magnitude
  std::string direction = "random";  // random | radial (towards the robot) | lateral
};

struct ThresholdConfig {
  double grasp_position_m = 0.010;  // TCP to fruit centre at the end of the approach
  double grasp_angle_deg = 15;      // approach axis to the planned one
  double stem_force_N = 5;          // arm contact with the target stem: stem damage above
  double stem_impulse_Ns = 0.05;    // or above this impulse in one contact
  double hold_distance_m = 0.03;    // fruit centre to TCP at the drop point: still held
};

struct PhysicsConfig {
  double rate_hz = 240;  // 60–1000
  int solver_iterations = 10;
  double settle_s = 0.5;             // minimum settling; then until at rest (max 3 s)
  double motor_kp = 0.3;             // joint servo: position feedback, fraction per step
  double grip_force_N = 60;          // gripper hold: constraint force limit
  double grasp_hold_s = 0.2;         // closing the gripper and cutting
  double max_speed_m_s = 20;         // any body faster: diverged
  double max_kinetic_energy_J = 50;  // plants' kinetic energy above: diverged
  bool implicit_springs = true;      // false: explicit spring rows, unstable for stiff parts
                                     // at low rates (exists to test divergence detection)
};

/// A depth camera (parameters.md "Depth sensor noise"; sim::DepthCamera renders it). In YAML
/// `camera:` is one mapping or a list of them (names unique); absent: no camera.
struct CameraConfig {
  std::string name = "camera";
  std::string mount = "eye_in_hand";    // eye_in_hand | fixed
  std::string link = "camera_optical";  // eye_in_hand: URDF link whose frame is C (REP 103
                                        // optical: z forward, x right, y down)
  std::vector<double> position_m{-0.6, 0.0, 1.5};  // fixed: camera centre in W [m]
  std::vector<double> look_at_m{0.55, 0.0, 1.0};   // fixed: a point on the optical axis in W [m]
  CameraIntrinsics intrinsics;                     // width, height, fx, fy, cx, cy, near_m, far_m
  std::string noise = "none";                      // none | d435 | d415 | kinect_v1
};

struct Scenario {
  std::string source = "<built-in>";  // where it was loaded from (messages only)
  uint64_t seed = 1;
  CropConfig crop;
  RobotConfig robot;
  TargetConfig target;
  std::string planner_name = "heuristic";  // heuristic | navfn | straight
  YAML::Node planner;                      // the whole `planner` mapping (name + parameters)
  StemEstimateConfig stem_estimate;
  ThresholdConfig thresholds;
  PhysicsConfig physics;
  std::vector<CameraConfig> cameras;
};

/// Loads a scenario; every key is optional, unknown keys and out-of-range values are errors
/// naming the file, the key, the value and what was expected. `crop.preset` is read first
/// and sets the defaults of the other crop keys.
Scenario LoadScenario(const YAML::Node& doc, const std::string& source_name);
Scenario LoadScenarioFile(const std::string& file);
Scenario DefaultScenario();

/// The full effective scenario (defaults included) as YAML; loading it gives the same scenario.
YAML::Node ScenarioToYaml(const Scenario& scenario);
std::string ScenarioToYamlString(const Scenario& scenario);
/// FNV-1a 64 of the effective scenario's YAML text, as 16 hex digits.
std::string ScenarioDigest(const Scenario& scenario);

}  // namespace cropsim
