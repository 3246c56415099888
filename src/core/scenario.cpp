#include "core/scenario.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/config.h"
#include "core/error.h"
#include "core/random.h"

namespace cropsim {
namespace {

std::string Num(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

/// A number > 0 (sizes, masses, rates).
void ReadPositive(YamlMap& m, const std::string& key, double* value,
                  double hi = std::numeric_limits<double>::infinity()) {
  double v = *value;
  m.Read(key, &v);
  if (!(v > 0)) m.Fail(key, "value " + Num(v) + " must be > 0");
  if (v > hi) m.Fail(key, "value " + Num(v) + " is out of range; expected (0, " + Num(hi) + "]");
  *value = v;
}

/// A number, or a list [lo, hi] with lo ≤ hi, within [min, max] (min exclusive when
/// `positive`).
void ReadRange(YamlMap& m, const std::string& key, Range* value, bool positive,
               double min = -std::numeric_limits<double>::infinity(),
               double max = std::numeric_limits<double>::infinity()) {
  if (!m.Has(key)) return;
  YAML::Node n = m.Raw(key);
  Range r;
  auto number = [&](const YAML::Node& e) {
    double v;
    try {
      if (!e.IsScalar()) throw YAML::Exception(e.Mark(), "");
      v = e.as<double>();
    } catch (const YAML::Exception&) {
      m.Fail(key, "expected a number or a list [lo, hi] of numbers");
    }
    if (!std::isfinite(v)) m.Fail(key, "value " + e.Scalar() + " is not finite");
    return v;
  };
  if (n.IsScalar()) {
    r.lo = r.hi = number(n);
  } else if (n.IsSequence() && n.size() == 2) {
    r.lo = number(n[0]);
    r.hi = number(n[1]);
  } else {
    m.Fail(key, "expected a number or a list [lo, hi] of two numbers");
  }
  const std::string shown = "[" + Num(r.lo) + ", " + Num(r.hi) + "]";
  if (r.lo > r.hi) m.Fail(key, "range " + shown + " has lo > hi");
  if (positive && !(r.lo > 0)) m.Fail(key, "value " + shown + " must be > 0");
  if (r.lo < min || r.hi > max)
    m.Fail(key, "value " + shown + " is out of range; expected within [" + Num(min) + ", " +
                    Num(max) + "]");
  *value = r;
}

void ReadCrop(YamlMap& m, CropConfig* c) {
  std::string preset = c->preset;
  m.ReadEnum("preset", &preset, {"lab", "greenhouse"});
  *c = CropPreset(preset);
  m.Read("plants", &c->plants, 1, 50);
  m.Read("row_x_m", &c->row_x_m, 0.1, 3.0);
  ReadRange(m, "plant_spacing_m", &c->plant_spacing_m, true, 0, 2);
  ReadRange(m, "stem_height_m", &c->stem_height_m, true, 0.2, 5);
  ReadRange(m, "stem_diameter_m", &c->stem_diameter_m, true, 0, 0.1);
  ReadPositive(m, "stem_head_diameter_m", &c->stem_head_diameter_m, 0.1);
  ReadPositive(m, "segment_length_m", &c->segment_length_m, 1.0);
  ReadRange(m, "internode_m", &c->internode_m, true, 0.005, 1);
  m.Read("phyllotaxis_deg", &c->phyllotaxis_deg, -360, 360);
  m.Read("phyllotaxis_jitter_deg", &c->phyllotaxis_jitter_deg, 0, 180);
  m.Read("leaf_density", &c->leaf_density, 0, 10);
  m.Read("leaf_zone_bottom_m", &c->leaf_zone_bottom_m, 0, 5);
  ReadRange(m, "leaf_length_m", &c->leaf_length_m, true, 0, 1);
  ReadPositive(m, "leaf_width_ratio", &c->leaf_width_ratio, 2);
  ReadPositive(m, "leaf_thickness_m", &c->leaf_thickness_m, 0.05);
  ReadPositive(m, "leaf_areal_density_kg_m2", &c->leaf_areal_density_kg_m2, 10);
  ReadRange(m, "petiole_length_m", &c->petiole_length_m, true, 0, 0.5);
  ReadRange(m, "petiole_pitch_deg", &c->petiole_pitch_deg, false, -80, 80);
  ReadRange(m, "fruits_per_plant", &c->fruits_per_plant, false, 0, 50);
  ReadRange(m, "fruit_cluster_size", &c->fruit_cluster_size, true, 1, 10);
  ReadRange(m, "fruit_height_m", &c->fruit_height_m, true, 0, 5);
  ReadRange(m, "fruit_length_m", &c->fruit_length_m, true, 0, 0.5);
  ReadRange(m, "fruit_diameter_m", &c->fruit_diameter_m, true, 0, 0.5);
  if (m.Has("fruit_mass_kg"))
    m.Fail("fruit_mass_kg",
           "is no longer a parameter: the fruit mass follows from its size and "
           "crop.fruit_bulk_density_kg_m3 (kg/m³ of the ellipsoid, default [400, 600])");
  ReadRange(m, "fruit_bulk_density_kg_m3", &c->fruit_bulk_density_kg_m3, true, 1, 2000);
  ReadRange(m, "peduncle_length_m", &c->peduncle_length_m, true, 0, 0.3);
  ReadRange(m, "peduncle_diameter_m", &c->peduncle_diameter_m, true, 0, 0.05);
  ReadRange(m, "fruit_offset_m", &c->fruit_offset_m, true, 0, 0.5);
  m.Read("fruit_gap_m", &c->fruit_gap_m, 0, 0.05);
  ReadRange(m, "peduncle_drop_deg", &c->peduncle_drop_deg, false, 0, 89);
  ReadPositive(m, "peduncle_break_force_N", &c->peduncle_break_force_N);
  ReadRange(m, "wire_pin_spacing_m", &c->wire_pin_spacing_m, true, 0.05, 5);
  m.Read("wire_stiffness_N_per_m", &c->wire_stiffness_N_per_m, 0, 1e6);
  m.Read("wire_damping_ratio", &c->wire_damping_ratio, 0, 10);
  m.Read("stems_per_plant", &c->stems_per_plant, 1, 2);
  ReadRange(m, "stem_tilt_deg", &c->stem_tilt_deg, false, 0, 30);
  ReadPositive(m, "stem_density_kg_m3", &c->stem_density_kg_m3);
  ReadPositive(m, "petiole_stiffness_Nm_per_rad", &c->petiole_stiffness_Nm_per_rad);
  m.Read("petiole_damping_ratio", &c->petiole_damping_ratio, 0, 10);
  ReadPositive(m, "peduncle_stiffness_Nm_per_rad", &c->peduncle_stiffness_Nm_per_rad);
  m.Read("peduncle_damping_ratio", &c->peduncle_damping_ratio, 0, 10);
  ReadPositive(m, "stem_stiffness_Nm_per_rad", &c->stem_stiffness_Nm_per_rad);
  m.Read("stem_damping_ratio", &c->stem_damping_ratio, 0, 10);
  m.Read("stiffness_factor_max", &c->stiffness_factor_max, 1, 100);
  ReadRange(m, "leaf_droop_rad", &c->leaf_droop_rad, true, 0, 1.5);
  if (c->fruit_height_m.hi > c->stem_height_m.lo)
    m.Fail("fruit_height_m", "fruits up to " + Num(c->fruit_height_m.hi) +
                                 " m would hang above the shortest stem (" +
                                 Num(c->stem_height_m.lo) + " m)");
  m.Finish();
}

void ReadRobot(YamlMap& m, RobotConfig* r) {
  m.Read("urdf", &r->urdf);
  m.Read("base_link", &r->base_link);
  m.Read("tip_link", &r->tip_link);
  m.ReadVector("base_xy_m", &r->base_xy_m, 2, -100, 100);  // [m] within a greenhouse
  m.Read("base_yaw_rad", &r->base_yaw_rad, -7, 7);
  m.ReadVector("start_q", &r->start_q);
  m.Finish();
}

void ReadTarget(YamlMap& m, TargetConfig* t) {
  m.Read("index", &t->index);
  if (t->index != "auto" && t->index != "each") {
    char* end = nullptr;
    const long v = std::strtol(t->index.c_str(), &end, 10);
    if (t->index.empty() || *end != '\0' || v < 0)
      m.Fail("index",
             "value '" + t->index + "' is not a fruit number (0, 1, ...), 'auto' or 'each'");
  }
  m.ReadEnum("side", &t->side, {"front", "behind", "any"});
  m.Finish();
}

void ReadCamera(YamlMap& m, CameraConfig* c) {
  m.Read("name", &c->name);
  if (c->name.empty()) m.Fail("name", "expected a non-empty camera name");
  m.ReadEnum("mount", &c->mount, {"eye_in_hand", "fixed"});
  m.Read("link", &c->link);
  m.ReadVector("position_m", &c->position_m, 3);
  m.ReadVector("look_at_m", &c->look_at_m, 3);
  CameraIntrinsics& k = c->intrinsics;
  m.Read("width", &k.width, 1, 8192);
  m.Read("height", &k.height, 1, 8192);
  ReadPositive(m, "fx", &k.fx, 1e5);
  ReadPositive(m, "fy", &k.fy, 1e5);
  // The principal point defaults to the image centre (pixel centres at integers).
  k.cx = 0.5 * (k.width - 1);
  k.cy = 0.5 * (k.height - 1);
  m.Read("cx", &k.cx, -1e5, 1e5);
  m.Read("cy", &k.cy, -1e5, 1e5);
  ReadPositive(m, "near_m", &k.near_m, 100);
  ReadPositive(m, "far_m", &k.far_m, 1000);
  if (!(k.far_m > k.near_m))
    m.Fail("far_m", "value " + Num(k.far_m) + " must be > near_m (" + Num(k.near_m) + ")");
  m.ReadEnum("noise", &c->noise, {"none", "d435", "d415", "kinect_v1"});
  if (c->mount == "fixed") {
    const Eigen::Vector3d p(c->position_m[0], c->position_m[1], c->position_m[2]);
    const Eigen::Vector3d q(c->look_at_m[0], c->look_at_m[1], c->look_at_m[2]);
    if ((q - p).norm() < 1e-6) m.Fail("look_at_m", "the camera looks at its own position");
  }
  m.Finish();
}

}  // namespace

CropConfig CropPreset(const std::string& preset) {
  CropConfig c;
  if (preset == "lab") return c;
  if (preset != "greenhouse") throw InputError("unknown crop preset '" + preset + "'");
  c.preset = "greenhouse";
  // A Dutch sweet-pepper row: two stems per plant trained to two wires in a V (the
  // double-stem V-system of parameters.md), leaning 6-10° from vertical across the row, so
  // the near stems lean towards the aisle; the row stands further out to leave the arm room.
  c.plants = 5;
  c.row_x_m = 0.70;
  c.stems_per_plant = 2;
  c.stem_tilt_deg = {6, 10};
  c.stem_height_m = {2.0, 3.0};
  // Dense foliage above the harvest zone, leaves below it stripped (growers remove the old
  // leaves below the ripening fruits); fruits in clusters of 1-3 at a node.
  c.leaf_density = 1.0;
  c.leaf_zone_bottom_m = 0.9;
  c.fruits_per_plant = {4, 8};
  c.fruit_cluster_size = {1, 3};
  c.fruit_height_m = {0.6, 1.4};
  return c;
}

Scenario DefaultScenario() {
  Scenario s;
  s.planner = YAML::Node(YAML::NodeType::Map);
  s.planner["name"] = s.planner_name;
  return s;
}

Scenario LoadScenario(const YAML::Node& doc, const std::string& source_name) {
  Scenario s = DefaultScenario();
  s.source = source_name;
  RefuseDuplicateKeys(doc, source_name);
  YamlMap root(doc, source_name);
  root.Read("seed", &s.seed);
  if (auto m = root.Child("crop")) ReadCrop(*m, &s.crop);
  if (auto m = root.Child("robot")) ReadRobot(*m, &s.robot);
  if (auto m = root.Child("target")) ReadTarget(*m, &s.target);
  if (auto m = root.Child("planner")) {
    // The planner's own parameters are checked by the planning library (trial pipeline);
    // here only the name, which selects them.
    m->ReadEnum("name", &s.planner_name, {"heuristic", "navfn", "straight"});
    // The user's nodes are shared, not cloned, so the planner's errors keep their lines.
    s.planner = WithValueAt(root.Raw("planner"), "name", YAML::Node(s.planner_name));
  }
  if (auto m = root.Child("stem_estimate")) {
    StemEstimateConfig& e = s.stem_estimate;
    m->ReadEnum("mode", &e.mode, {"oracle", "injected", "perceived"});
    m->ReadEnum("distribution", &e.distribution, {"fixed", "normal"});
    m->Read("error_m", &e.error_m, 0, 1);
    m->ReadEnum("direction", &e.direction, {"random", "radial", "lateral"});
    m->Read("sigma_along_ray_m", &e.sigma_along_ray_m, 0, 0.5);
    m->Read("sigma_across_ray_m", &e.sigma_across_ray_m, 0, 0.5);
    m->Read("sigma_tilt_deg", &e.sigma_tilt_deg, 0, 45);
    m->Read("sigma_radius_m", &e.sigma_radius_m, 0, 0.05);
    m->Read("sigma_fruit_m", &e.sigma_fruit_m, 0, 0.2);
    m->Read("wrong_association_p", &e.wrong_association_p, 0, 1);
    m->Finish();
  }
  if (auto m = root.Child("look")) {
    LookConfig& l = s.look;
    m->Read("views", &l.views, 1, 7);
    m->Read("distance_m", &l.distance_m, 0.15, 3);
    m->Read("below_deg", &l.below_deg, 0, 75);
    m->Read("spread_deg", &l.spread_deg, 0, 90);
    m->Read("height_m", &l.height_m, 0, 5);
    m->Read("hold_s", &l.hold_s, 0, 5);
    m->Read("speed_fraction", &l.speed_fraction, 0.05, 1);
    m->Read("camera", &l.camera);
    m->Finish();
  }
  if (auto m = root.Child("thresholds")) {
    ThresholdConfig& t = s.thresholds;
    ReadPositive(*m, "grasp_position_m", &t.grasp_position_m, 1);
    ReadPositive(*m, "grasp_angle_deg", &t.grasp_angle_deg, 180);
    ReadPositive(*m, "stem_damage_force_N", &t.stem_damage_force_N);
    ReadPositive(*m, "hold_distance_m", &t.hold_distance_m, 1);
    ReadPositive(*m, "cut_reach_m", &t.cut_reach_m, 1);
    m->Finish();
  }
  if (auto m = root.Child("physics")) {
    PhysicsConfig& p = s.physics;
    m->Read("rate_hz", &p.rate_hz, 30, 1000);
    m->Read("solver_iterations", &p.solver_iterations, 1, 200);
    m->Read("settle_s", &p.settle_s, 0, 10);
    m->Read("motor_kp", &p.motor_kp, 0.001, 1);
    ReadPositive(*m, "grip_force_N", &p.grip_force_N);
    m->Read("grasp_hold_s", &p.grasp_hold_s, 0, 5);
    ReadPositive(*m, "max_speed_m_s", &p.max_speed_m_s);
    ReadPositive(*m, "max_kinetic_energy_J", &p.max_kinetic_energy_J);
    m->Read("implicit_springs", &p.implicit_springs);
    m->Read("plant_friction", &p.plant_friction, 0, 10);
    m->Finish();
  }
  if (root.Has("camera")) {
    const YAML::Node node = root.Raw("camera");
    std::vector<YamlMap> maps;
    if (node.IsSequence()) {
      for (size_t i = 0; i < node.size(); ++i)
        maps.emplace_back(node[i], source_name, "camera[" + std::to_string(i) + "]");
    } else {
      maps.emplace_back(node, source_name, "camera");
    }
    for (YamlMap& m : maps) {
      CameraConfig c;
      ReadCamera(m, &c);
      for (const CameraConfig& other : s.cameras)
        if (other.name == c.name) m.Fail("name", "camera name '" + c.name + "' is used twice");
      s.cameras.push_back(c);
    }
  }
  root.Finish();
  return s;
}

Scenario LoadScenarioFile(const std::string& file) {
  YAML::Node doc;
  try {
    doc = YAML::LoadFile(file);
  } catch (const YAML::BadFile&) {
    throw InputError(file + ": cannot open the scenario file");
  } catch (const YAML::Exception& e) {
    throw InputError(file + ": not valid YAML: " + e.what());
  }
  RefuseEmptyDocument(doc, file,
                      "expected a scenario (a mapping of keys); to use the defaults, give no "
                      "scenario file");
  RefuseDuplicateKeys(doc, file);
  return LoadScenario(doc, file);
}

namespace {
YAML::Node RangeNode(const Range& r) {
  YAML::Node n;
  if (r.lo == r.hi) {
    n = r.lo;
  } else {
    n.push_back(r.lo);
    n.push_back(r.hi);
    n.SetStyle(YAML::EmitterStyle::Flow);
  }
  return n;
}
YAML::Node ListNode(const std::vector<double>& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (double x : v) n.push_back(x);
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}
}  // namespace

YAML::Node ScenarioToYaml(const Scenario& s) {
  YAML::Node doc;
  doc["seed"] = s.seed;
  YAML::Node c;
  const CropConfig& k = s.crop;
  c["preset"] = k.preset;
  c["plants"] = k.plants;
  c["row_x_m"] = k.row_x_m;
  c["plant_spacing_m"] = RangeNode(k.plant_spacing_m);
  c["stem_height_m"] = RangeNode(k.stem_height_m);
  c["stem_diameter_m"] = RangeNode(k.stem_diameter_m);
  c["stem_head_diameter_m"] = k.stem_head_diameter_m;
  c["segment_length_m"] = k.segment_length_m;
  c["internode_m"] = RangeNode(k.internode_m);
  c["phyllotaxis_deg"] = k.phyllotaxis_deg;
  c["phyllotaxis_jitter_deg"] = k.phyllotaxis_jitter_deg;
  c["leaf_density"] = k.leaf_density;
  c["leaf_zone_bottom_m"] = k.leaf_zone_bottom_m;
  c["leaf_length_m"] = RangeNode(k.leaf_length_m);
  c["leaf_width_ratio"] = k.leaf_width_ratio;
  c["leaf_thickness_m"] = k.leaf_thickness_m;
  c["leaf_areal_density_kg_m2"] = k.leaf_areal_density_kg_m2;
  c["petiole_length_m"] = RangeNode(k.petiole_length_m);
  c["petiole_pitch_deg"] = RangeNode(k.petiole_pitch_deg);
  c["fruits_per_plant"] = RangeNode(k.fruits_per_plant);
  c["fruit_cluster_size"] = RangeNode(k.fruit_cluster_size);
  c["fruit_height_m"] = RangeNode(k.fruit_height_m);
  c["fruit_length_m"] = RangeNode(k.fruit_length_m);
  c["fruit_diameter_m"] = RangeNode(k.fruit_diameter_m);
  c["fruit_bulk_density_kg_m3"] = RangeNode(k.fruit_bulk_density_kg_m3);
  c["peduncle_length_m"] = RangeNode(k.peduncle_length_m);
  c["peduncle_diameter_m"] = RangeNode(k.peduncle_diameter_m);
  c["fruit_offset_m"] = RangeNode(k.fruit_offset_m);
  c["fruit_gap_m"] = k.fruit_gap_m;
  c["peduncle_drop_deg"] = RangeNode(k.peduncle_drop_deg);
  c["peduncle_break_force_N"] = k.peduncle_break_force_N;
  c["wire_pin_spacing_m"] = RangeNode(k.wire_pin_spacing_m);
  c["wire_stiffness_N_per_m"] = k.wire_stiffness_N_per_m;
  c["wire_damping_ratio"] = k.wire_damping_ratio;
  c["stems_per_plant"] = k.stems_per_plant;
  c["stem_tilt_deg"] = RangeNode(k.stem_tilt_deg);
  c["stem_density_kg_m3"] = k.stem_density_kg_m3;
  c["petiole_stiffness_Nm_per_rad"] = k.petiole_stiffness_Nm_per_rad;
  c["petiole_damping_ratio"] = k.petiole_damping_ratio;
  c["peduncle_stiffness_Nm_per_rad"] = k.peduncle_stiffness_Nm_per_rad;
  c["peduncle_damping_ratio"] = k.peduncle_damping_ratio;
  c["stem_stiffness_Nm_per_rad"] = k.stem_stiffness_Nm_per_rad;
  c["stem_damping_ratio"] = k.stem_damping_ratio;
  c["stiffness_factor_max"] = k.stiffness_factor_max;
  c["leaf_droop_rad"] = RangeNode(k.leaf_droop_rad);
  doc["crop"] = c;
  YAML::Node r;
  r["urdf"] = s.robot.urdf;
  r["base_link"] = s.robot.base_link;
  r["tip_link"] = s.robot.tip_link;
  r["base_xy_m"] = ListNode(s.robot.base_xy_m);
  r["base_yaw_rad"] = s.robot.base_yaw_rad;
  r["start_q"] = ListNode(s.robot.start_q);
  doc["robot"] = r;
  doc["target"]["index"] = s.target.index;
  doc["target"]["side"] = s.target.side;
  doc["planner"] = YAML::Clone(s.planner);
  const StemEstimateConfig& e = s.stem_estimate;
  doc["stem_estimate"]["mode"] = e.mode;
  doc["stem_estimate"]["distribution"] = e.distribution;
  doc["stem_estimate"]["error_m"] = e.error_m;
  doc["stem_estimate"]["direction"] = e.direction;
  doc["stem_estimate"]["sigma_along_ray_m"] = e.sigma_along_ray_m;
  doc["stem_estimate"]["sigma_across_ray_m"] = e.sigma_across_ray_m;
  doc["stem_estimate"]["sigma_tilt_deg"] = e.sigma_tilt_deg;
  doc["stem_estimate"]["sigma_radius_m"] = e.sigma_radius_m;
  doc["stem_estimate"]["sigma_fruit_m"] = e.sigma_fruit_m;
  doc["stem_estimate"]["wrong_association_p"] = e.wrong_association_p;
  const LookConfig& l = s.look;
  doc["look"]["views"] = l.views;
  doc["look"]["distance_m"] = l.distance_m;
  doc["look"]["below_deg"] = l.below_deg;
  doc["look"]["spread_deg"] = l.spread_deg;
  doc["look"]["height_m"] = l.height_m;
  doc["look"]["hold_s"] = l.hold_s;
  doc["look"]["speed_fraction"] = l.speed_fraction;
  doc["look"]["camera"] = l.camera;
  const ThresholdConfig& t = s.thresholds;
  doc["thresholds"]["grasp_position_m"] = t.grasp_position_m;
  doc["thresholds"]["grasp_angle_deg"] = t.grasp_angle_deg;
  doc["thresholds"]["cut_reach_m"] = t.cut_reach_m;
  doc["thresholds"]["stem_damage_force_N"] = t.stem_damage_force_N;
  doc["thresholds"]["hold_distance_m"] = t.hold_distance_m;
  const PhysicsConfig& p = s.physics;
  doc["physics"]["rate_hz"] = p.rate_hz;
  doc["physics"]["solver_iterations"] = p.solver_iterations;
  doc["physics"]["settle_s"] = p.settle_s;
  doc["physics"]["motor_kp"] = p.motor_kp;
  doc["physics"]["grip_force_N"] = p.grip_force_N;
  doc["physics"]["grasp_hold_s"] = p.grasp_hold_s;
  doc["physics"]["max_speed_m_s"] = p.max_speed_m_s;
  doc["physics"]["max_kinetic_energy_J"] = p.max_kinetic_energy_J;
  doc["physics"]["implicit_springs"] = p.implicit_springs;
  doc["physics"]["plant_friction"] = p.plant_friction;
  // Written only when given, so that scenarios without a camera keep their digest.
  for (const CameraConfig& c : s.cameras) {
    YAML::Node n;
    n["name"] = c.name;
    n["mount"] = c.mount;
    n["link"] = c.link;
    n["position_m"] = ListNode(c.position_m);
    n["look_at_m"] = ListNode(c.look_at_m);
    n["width"] = c.intrinsics.width;
    n["height"] = c.intrinsics.height;
    n["fx"] = c.intrinsics.fx;
    n["fy"] = c.intrinsics.fy;
    n["cx"] = c.intrinsics.cx;
    n["cy"] = c.intrinsics.cy;
    n["near_m"] = c.intrinsics.near_m;
    n["far_m"] = c.intrinsics.far_m;
    n["noise"] = c.noise;
    doc["camera"].push_back(n);
  }
  return doc;
}

std::string ScenarioToYamlString(const Scenario& scenario) {
  YAML::Emitter out;
  out << ScenarioToYaml(scenario);
  return std::string(out.c_str()) + "\n";
}

std::string ScenarioDigest(const Scenario& scenario) {
  return HexDigest(ScenarioToYamlString(scenario));
}

}  // namespace cropsim
