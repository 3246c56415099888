#include "sim/greenhouse.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/geometry.h"
#include "core/random.h"

namespace cropsim::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kGravity = 9.81;

double Draw(Rng& rng, const Range& r) { return r.lo == r.hi ? r.lo : rng.Uniform(r.lo, r.hi); }

/// A spring randomised by a log-uniform factor in [1/f, f] (parameters.md: "up to 3").
double RandomisedStiffness(Rng& rng, double nominal, double factor_max) {
  const double l = std::log(factor_max);
  return nominal * std::exp(l > 0 ? rng.Uniform(-l, l) : 0.0);
}

double StemRadiusAt(const PlantSpec& plant, double z) {
  for (const auto& s : plant.stem)
    if (z <= s.p_W_top.z()) return s.radius_m;
  return plant.stem.back().radius_m;
}

int SegmentAt(const PlantSpec& plant, double z) {
  for (int i = 0; i < static_cast<int>(plant.stem.size()); ++i)
    if (z <= plant.stem[i].p_W_top.z()) return i;
  return static_cast<int>(plant.stem.size()) - 1;
}

PlantSpec GeneratePlant(const CropConfig& c, const Eigen::Vector2d& p_W_base, uint64_t seed) {
  Rng rng(seed);
  PlantSpec plant;
  plant.p_W_base = p_W_base;
  const double height = Draw(rng, c.stem_height_m);
  const double foot_radius = 0.5 * Draw(rng, c.stem_diameter_m);
  const double head_radius = std::min(foot_radius, 0.5 * c.stem_head_diameter_m);
  const int n_seg = std::max(1, static_cast<int>(std::ceil(height / c.segment_length_m - 1e-9)));
  const double seg_len = height / n_seg;
  for (int i = 0; i < n_seg; ++i) {
    StemSegment s;
    s.p_W_bottom = {p_W_base.x(), p_W_base.y(), i * seg_len};
    s.p_W_top = {p_W_base.x(), p_W_base.y(), (i + 1) * seg_len};
    const double zc = (i + 0.5) * seg_len;
    s.radius_m = foot_radius + (head_radius - foot_radius) * zc / height;
    s.mass_kg = c.stem_density_kg_m3 * kPi * s.radius_m * s.radius_m * seg_len;
    plant.stem.push_back(s);
  }
  // The spring per joint scales with the segment length like a beam (k ∝ 1/length).
  plant.stem_stiffness_Nm_per_rad =
      RandomisedStiffness(rng, c.stem_stiffness_Nm_per_rad, c.stiffness_factor_max) * 0.10 /
      seg_len;
  plant.stem_damping_ratio = c.stem_damping_ratio;
  // Tied to the wire every 0.5–1 m and at the head (the wire carries the plant's top).
  for (double z = Draw(rng, c.wire_pin_spacing_m); z < height - 0.5 * c.wire_pin_spacing_m.lo;
       z += Draw(rng, c.wire_pin_spacing_m))
    plant.wire_pin_z_m.push_back(z);
  plant.wire_pin_z_m.push_back(height - 0.5 * seg_len);

  // Leaves at the nodes, `leaf_density` of them per node on average.
  double phase = rng.Uniform(0, 2 * kPi);
  double acc = rng.Uniform();
  for (double z = c.leaf_zone_bottom_m; z < height - 0.02; z += Draw(rng, c.internode_m)) {
    phase += (c.phyllotaxis_deg + rng.Uniform(-1, 1) * c.phyllotaxis_jitter_deg) * kPi / 180;
    acc += c.leaf_density;
    for (int extra = 0; acc >= 1; ++extra, acc -= 1) {
      LeafSpec leaf;
      leaf.segment = SegmentAt(plant, z);
      leaf.azimuth_rad = WrapAngle(phase + extra * kPi);
      const Eigen::Vector3d u(std::cos(leaf.azimuth_rad), std::sin(leaf.azimuth_rad), 0);
      leaf.p_W_attach = plant.stem[leaf.segment].p_W_bottom;
      leaf.p_W_attach.z() = z;
      leaf.p_W_attach += StemRadiusAt(plant, z) * u;
      leaf.pitch_down_rad = Draw(rng, c.petiole_pitch_deg) * kPi / 180;
      leaf.petiole_length_m = Draw(rng, c.petiole_length_m);
      leaf.blade_length_m = Draw(rng, c.leaf_length_m);
      leaf.blade_width_m = c.leaf_width_ratio * leaf.blade_length_m;
      leaf.blade_thickness_m = c.leaf_thickness_m;
      leaf.mass_kg =
          c.leaf_areal_density_kg_m2 * kPi / 4 * leaf.blade_length_m * leaf.blade_width_m;
      const double k =
          RandomisedStiffness(rng, c.petiole_stiffness_Nm_per_rad, c.stiffness_factor_max);
      // Clamp so that gravity droops the leaf within the configured range: at static
      // equilibrium k δ = m g s cos(pitch + δ), s the hinge-to-centre-of-mass distance.
      const double s_com = leaf.petiole_length_m + 0.5 * leaf.blade_length_m;
      auto k_for = [&](double droop) {
        return leaf.mass_kg * kGravity * s_com * std::cos(leaf.pitch_down_rad + droop) / droop;
      };
      leaf.stiffness_Nm_per_rad =
          std::clamp(k, k_for(c.leaf_droop_rad.hi), k_for(c.leaf_droop_rad.lo));
      leaf.damping_ratio = c.petiole_damping_ratio;
      plant.leaves.push_back(leaf);
    }
  }

  // Fruits in clusters at nodes spread by the golden angle.
  const int n_fruits = static_cast<int>(std::lround(Draw(rng, c.fruits_per_plant)));
  double cluster_azimuth = rng.Uniform(-kPi, kPi);
  while (static_cast<int>(plant.fruits.size()) < n_fruits) {
    const int size =
        std::min(n_fruits - static_cast<int>(plant.fruits.size()),
                 std::max(1, static_cast<int>(std::lround(Draw(rng, c.fruit_cluster_size)))));
    const double zc = Draw(rng, c.fruit_height_m);
    for (int j = 0; j < size; ++j) {
      FruitSpec f;
      const double az = cluster_azimuth + 2 * kPi * j / size + rng.Uniform(-0.2, 0.2);
      const Eigen::Vector3d u(std::cos(az), std::sin(az), 0);
      f.length_m = Draw(rng, c.fruit_length_m);
      f.diameter_m = std::min(Draw(rng, c.fruit_diameter_m), f.length_m);
      f.mass_kg = Draw(rng, c.fruit_mass_kg);
      f.peduncle_length_m = Draw(rng, c.peduncle_length_m);
      f.peduncle_diameter_m = Draw(rng, c.peduncle_diameter_m);
      const double offset = Draw(rng, c.fruit_offset_m);
      f.p_W_center = Eigen::Vector3d(p_W_base.x(), p_W_base.y(), zc) + offset * u;
      const double za = std::min(zc + 0.5 * f.length_m + 0.5 * f.peduncle_length_m, height - 0.01);
      f.segment = SegmentAt(plant, za);
      f.p_W_attach = Eigen::Vector3d(p_W_base.x(), p_W_base.y(), za) + StemRadiusAt(plant, za) * u;
      f.stiffness_Nm_per_rad =
          RandomisedStiffness(rng, c.peduncle_stiffness_Nm_per_rad, c.stiffness_factor_max);
      f.damping_ratio = c.peduncle_damping_ratio;
      f.break_force_N = c.peduncle_break_force_N;
      plant.fruits.push_back(f);
    }
    cluster_azimuth += 137.5 * kPi / 180;
  }
  return plant;
}

}  // namespace

Eigen::Isometry3d RobotBasePose(const RobotConfig& robot) {
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.translation() = Eigen::Vector3d(robot.base_xy_m[0], robot.base_xy_m[1], 0);
  X_WB.linear() =
      Eigen::AngleAxisd(robot.base_yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return X_WB;
}

SceneSpec GenerateGreenhouse(const CropConfig& crop, const Eigen::Isometry3d& X_WB, uint64_t seed) {
  SceneSpec scene;
  scene.X_WB = X_WB;
  Rng row(DeriveSeed(seed, "crop_row"));
  std::vector<double> y(crop.plants, 0.0);
  for (int p = 1; p < crop.plants; ++p) y[p] = y[p - 1] + Draw(row, crop.plant_spacing_m);
  const double mid = 0.5 * (y.front() + y.back());
  for (int p = 0; p < crop.plants; ++p)
    scene.plants.push_back(GeneratePlant(crop, {crop.row_x_m, y[p] - mid},
                                         DeriveSeed(seed, "crop", static_cast<uint64_t>(p))));
  return scene;
}

}  // namespace cropsim::sim
