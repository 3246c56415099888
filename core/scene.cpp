#include "core/scene.h"

#include <algorithm>
#include <cstring>

#include "core/random.h"

namespace cropsim {

int SceneSpec::FruitCount() const {
  int n = 0;
  for (const auto& p : plants) n += static_cast<int>(p.fruits.size());
  return n;
}

FruitRef SceneSpec::FruitByIndex(int index) const {
  if (index < 0) return {};
  for (int p = 0; p < static_cast<int>(plants.size()); ++p) {
    const int n = static_cast<int>(plants[p].fruits.size());
    if (index < n) return {p, index};
    index -= n;
  }
  return {};
}

FruitRipeness FruitRipenessOf(const SceneSpec& scene, const FruitRef& ref) {
  FruitRipeness out;
  if (scene.appearance_seed == 0) return out;
  const uint64_t plant =
      DeriveSeed(scene.appearance_seed, "plant", static_cast<uint64_t>(ref.plant));
  Rng rng(DeriveSeed(plant, "fruit", static_cast<uint64_t>(ref.fruit)));
  out.shade = rng.Uniform(0, 1);
  out.unripe = ref.fruit >= 2 && rng.Uniform(0, 1) < kUnripeFruitProbability;
  return out;
}

int SceneSpec::IndexOf(const FruitRef& ref) const {
  int index = 0;
  for (int p = 0; p < ref.plant; ++p) index += static_cast<int>(plants[p].fruits.size());
  return index + ref.fruit;
}

Eigen::Vector3d SceneSpec::StemAxisAt(int plant, double z) const {
  const auto& stem = plants[plant].stem;
  if (stem.empty()) {
    const auto& b = plants[plant].p_W_base;
    return {b.x(), b.y(), z};
  }
  if (z <= stem.front().p_W_bottom.z()) return stem.front().p_W_bottom;
  for (const auto& s : stem) {
    const double z0 = s.p_W_bottom.z(), z1 = s.p_W_top.z();
    if (z <= z1 && z1 > z0) return s.p_W_bottom + (z - z0) / (z1 - z0) * (s.p_W_top - s.p_W_bottom);
  }
  return stem.back().p_W_top;
}

namespace {
struct Bytes {
  std::string out;
  void Add(double x) { out.append(reinterpret_cast<const char*>(&x), sizeof x); }
  void Add(const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) Add(v[i]);
  }
};
}  // namespace

std::string SceneDigest(const SceneSpec& scene) {
  Bytes b;
  for (const PlantSpec& p : scene.plants) {
    b.Add(p.p_W_base.x());
    b.Add(p.p_W_base.y());
    for (const auto& s : p.stem) {
      b.Add(s.p_W_bottom);
      b.Add(s.p_W_top);
      b.Add(s.radius_m);
      b.Add(s.mass_kg);
    }
    for (double z : p.wire_pin_z_m) b.Add(z);
    b.Add(p.stem_stiffness_Nm_per_rad);
    b.Add(p.stem_damping_ratio);
    for (const auto& l : p.leaves) {
      b.Add(l.segment);
      b.Add(l.p_W_attach);
      for (double x : {l.azimuth_rad, l.pitch_down_rad, l.petiole_length_m, l.petiole_radius_m,
                       l.blade_length_m, l.blade_width_m, l.blade_thickness_m, l.mass_kg,
                       l.stiffness_Nm_per_rad, l.damping_ratio})
        b.Add(x);
    }
    for (const auto& f : p.fruits) {
      b.Add(f.segment);
      b.Add(f.p_W_center);
      b.Add(f.p_W_attach);
      for (double x :
           {f.length_m, f.diameter_m, f.mass_kg, f.peduncle_length_m, f.peduncle_diameter_m,
            f.stiffness_Nm_per_rad, f.damping_ratio, f.break_force_N})
        b.Add(x);
    }
  }
  for (int i = 0; i < 16; ++i) b.Add(scene.X_WB.matrix()(i / 4, i % 4));
  b.Add(scene.ground_z_m);
  return HexDigest(b.out);
}

}  // namespace cropsim
