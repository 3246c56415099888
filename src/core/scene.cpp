#include "core/scene.h"

#include <algorithm>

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

}  // namespace cropsim
