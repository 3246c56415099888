#include "perception/occupancy.h"

#include <dynamicEDT3D/dynamicEDTOctomap.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <sstream>

#include "core/error.h"

namespace cropsim::perception {

bool OccupancyOptions::IsValid(std::string* why) const {
  std::ostringstream out;
  auto bad = [&](const char* key, double value, const char* expected) {
    out << key << " = " << value << ": expected " << expected;
    if (why) *why = out.str();
    return false;
  };
  if (!(resolution_m >= 0.001 && resolution_m <= 1))
    return bad("resolution_m", resolution_m, "in [0.001, 1] m");
  if (!(max_range_m > 0)) return bad("max_range_m", max_range_m, "> 0 [m]");
  if (pixel_step < 1) return bad("pixel_step", pixel_step, "≥ 1");
  if (!(max_distance_m > 0)) return bad("max_distance_m", max_distance_m, "> 0 [m]");
  if (!(distance_margin_m >= 0)) return bad("distance_margin_m", distance_margin_m, "≥ 0 [m]");
  for (const ExcludedSphere& s : excluded)
    if (!(s.radius_m > 0) || !s.p_W_center.allFinite())
      return bad("excluded.radius_m", s.radius_m, "> 0 [m] with a finite centre");
  return true;
}

struct OccupancyMap::Impl {
  explicit Impl(double res) : tree(res) {}
  octomap::OcTree tree;
  std::unique_ptr<DynamicEDTOctomap> edt;
  bool edt_current = false;
};

OccupancyMap::OccupancyMap(OccupancyOptions options) : options_(std::move(options)) {
  std::string why;
  if (!options_.IsValid(&why)) throw InputError("occupancy options: " + why);
  impl_ = std::make_unique<Impl>(options_.resolution_m);
}

OccupancyMap::~OccupancyMap() = default;

void OccupancyMap::Insert(const DepthFrame& frame) {
  const std::string why = frame.Validate();
  if (!why.empty()) throw InputError("occupancy: frame: " + why);
  std::vector<Eigen::Vector3d> pts;
  const int s = options_.pixel_step;
  for (int v = 0; v < frame.height(); v += s)
    for (int u = 0; u < frame.width(); u += s) {
      const float z = frame.depth(u, v);
      if (!std::isfinite(z) || z <= 0) continue;
      pts.push_back(frame.X_WC * (frame.intrinsics.Ray(u, v) * static_cast<double>(z)));
    }
  InsertPoints(pts, frame.X_WC.translation());
}

void OccupancyMap::InsertPoints(const std::vector<Eigen::Vector3d>& p_W,
                                const Eigen::Vector3d& origin_W) {
  octomap::Pointcloud cloud;
  octomap::KeyRay ray;
  const octomap::point3d origin(origin_W.x(), origin_W.y(), origin_W.z());
  octomap::OcTree& tree = impl_->tree;
  for (const Eigen::Vector3d& p : p_W) {
    if (!p.allFinite()) continue;
    bool excluded = false;
    for (const ExcludedSphere& e : options_.excluded)
      if ((p - e.p_W_center).norm() <= e.radius_m) excluded = true;
    if (!excluded) {
      cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                      static_cast<float>(p.z()));
      continue;
    }
    // Clear the ray up to the return, leave its voxel out.
    if (tree.computeRayKeys(origin, octomap::point3d(p.x(), p.y(), p.z()), ray))
      for (const octomap::OcTreeKey& k : ray) tree.updateNode(k, false, true);
  }
  tree.insertPointCloud(cloud, origin, options_.max_range_m, /*lazy_eval=*/true,
                        /*discretize=*/true);
  tree.updateInnerOccupancy();
  impl_->edt_current = false;
}

void OccupancyMap::UpdateDistances() {
  octomap::OcTree& tree = impl_->tree;
  double x0, y0, z0, x1, y1, z1;
  tree.getMetricMin(x0, y0, z0);
  tree.getMetricMax(x1, y1, z1);
  const double m = options_.distance_margin_m;
  impl_->edt = std::make_unique<DynamicEDTOctomap>(
      static_cast<float>(options_.max_distance_m), &tree, octomap::point3d(x0 - m, y0 - m, z0 - m),
      octomap::point3d(x1 + m, y1 + m, z1 + m), options_.unknown_is_occupied);
  impl_->edt->update(true);
  impl_->edt_current = true;
}

Occupancy OccupancyMap::At(const Eigen::Vector3d& p_W) const {
  const octomap::OcTreeNode* n = impl_->tree.search(p_W.x(), p_W.y(), p_W.z());
  if (!n) return Occupancy::kUnknown;
  return impl_->tree.isNodeOccupied(n) ? Occupancy::kOccupied : Occupancy::kFree;
}

std::vector<Eigen::Vector3d> OccupancyMap::OccupiedVoxelCentres() const {
  std::vector<Eigen::Vector3d> out;
  const octomap::OcTree& tree = impl_->tree;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    if (it.getDepth() == tree.getTreeDepth()) {
      const octomap::point3d c = it.getCoordinate();
      out.emplace_back(c.x(), c.y(), c.z());
      continue;
    }
    // A pruned inner leaf: expand to its full-resolution voxels.
    const double size = it.getSize(), res = tree.getResolution();
    const octomap::point3d c = it.getCoordinate();
    const int n = static_cast<int>(std::lround(size / res));
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k)
          out.emplace_back(c.x() - size / 2 + (i + 0.5) * res, c.y() - size / 2 + (j + 0.5) * res,
                           c.z() - size / 2 + (k + 0.5) * res);
  }
  return out;
}

size_t OccupancyMap::occupied_count() const { return OccupiedVoxelCentres().size(); }

void OccupancyMap::WriteBinary(const std::string& file) const {
  if (!impl_->tree.writeBinaryConst(file))
    throw InputError(file + ": cannot write the OctoMap (.bt)");
}

double OccupancyMap::Distance(const Eigen::Vector3d& p_W, Eigen::Vector3d* gradient_W) const {
  CROPSIM_CHECK(impl_->edt && impl_->edt_current,
                "OccupancyMap::Distance before UpdateDistances() after the last insertion");
  if (gradient_W) gradient_W->setZero();
  float d = 0;
  octomap::point3d closest;
  impl_->edt->getDistanceAndClosestObstacle(octomap::point3d(p_W.x(), p_W.y(), p_W.z()), d,
                                            closest);
  if (d == DynamicEDTOctomap::distanceValue_Error || d >= impl_->edt->getMaxDist())
    return options_.max_distance_m;
  const Eigen::Vector3d q(closest.x(), closest.y(), closest.z());
  const Eigen::Vector3d delta = p_W - q;
  const double dist = delta.norm();
  if (dist >= options_.max_distance_m) return options_.max_distance_m;
  if (gradient_W && dist > 1e-12) *gradient_W = delta / dist;
  return dist;
}

}  // namespace cropsim::perception
