// The geometry of an estimated stem; in the Bullet-free stages library (trial/stages.h).
#include <algorithm>
#include <cmath>

#include "trial/scene_estimate.h"

namespace cropsim::trial {

Eigen::Vector3d EstimatedStem::AxisAt(double z) const {
  const auto& a = axis_W;
  if (a.size() == 1) return {a[0].x(), a[0].y(), z};
  size_t i = 0;
  while (i + 2 < a.size() && a[i + 1].z() < z) ++i;
  const Eigen::Vector3d &p = a[i], &q = a[i + 1];
  const double dz = q.z() - p.z();
  if (std::abs(dz) < 1e-12) return p;
  return p + (z - p.z()) / dz * (q - p);
}

double EstimatedStem::RadiusAt(double z) const {
  if (radii_m.size() != axis_W.size() || radii_m.size() < 2) return radius_m;
  size_t i = 0;
  while (i + 2 < axis_W.size() && axis_W[i + 1].z() < z) ++i;
  const double dz = axis_W[i + 1].z() - axis_W[i].z();
  const double t = std::abs(dz) < 1e-12 ? 0.0 : std::clamp((z - axis_W[i].z()) / dz, 0.0, 1.0);
  return radii_m[i] + t * (radii_m[i + 1] - radii_m[i]);
}

Eigen::Vector3d EstimatedStem::DirectionAt(double z) const {
  const Eigen::Vector3d d = AxisAt(z + 0.03) - AxisAt(z - 0.03);
  return d.norm() > 1e-9 ? Eigen::Vector3d(d.normalized()) : Eigen::Vector3d::UnitZ();
}

}  // namespace cropsim::trial
