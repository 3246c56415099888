// CGAL's Efficient RANSAC shape detection (Schnabel et al. 2007) with cylinder and sphere
// factories, on the peer points with our normals. CGAL stays in this one file.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Random.h>
#include <CGAL/Shape_detection/Efficient_RANSAC.h>
#include <CGAL/property_map.h>

#include <chrono>
#include <cmath>

#include "perception/peers/peers.h"

namespace cropsim::perception::peers {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Pwn = std::pair<Kernel::Point_3, Kernel::Vector_3>;
using PwnVector = std::vector<Pwn>;
using Traits =
    CGAL::Shape_detection::Efficient_RANSAC_traits<Kernel, PwnVector,
                                                   CGAL::First_of_pair_property_map<Pwn>,
                                                   CGAL::Second_of_pair_property_map<Pwn>>;
using Ransac = CGAL::Shape_detection::Efficient_RANSAC<Traits>;
using CgalCylinder = CGAL::Shape_detection::Cylinder<Traits>;
using CgalSphere = CGAL::Shape_detection::Sphere<Traits>;

PwnVector ToPwn(const std::vector<SurfacePoint>& pts) {
  PwnVector v;
  v.reserve(pts.size());
  for (const auto& sp : pts) {
    if (sp.n_W.squaredNorm() < 0.5) continue;
    v.emplace_back(Kernel::Point_3(sp.p_W.x(), sp.p_W.y(), sp.p_W.z()),
                   Kernel::Vector_3(sp.n_W.x(), sp.n_W.y(), sp.n_W.z()));
  }
  return v;
}

}  // namespace

PerceivedScene CgalEfficientRansac(const PeerInput& input, const PipelineOptions& o,
                                   uint64_t seed) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  PerceivedScene scene;
  CGAL::get_default_random() = CGAL::Random(static_cast<unsigned>(seed));
  {
    PwnVector pts = ToPwn(input.stem_points);
    if (pts.size() >= static_cast<size_t>(o.stem_min_inliers)) {
      Ransac ransac;
      ransac.set_input(pts);
      ransac.add_shape_factory<CgalCylinder>();
      Ransac::Parameters par;
      par.probability = 0.05;
      par.min_points = static_cast<std::size_t>(o.stem_min_inliers);
      par.epsilon = o.fit_threshold_m;
      par.cluster_epsilon = 0.01;
      par.normal_threshold = 0.85;
      ransac.detect(par);
      for (const auto& shape : ransac.shapes()) {
        const auto* cyl = dynamic_cast<const CgalCylinder*>(shape.get());
        if (!cyl) continue;
        const double r = cyl->radius();
        if (r < o.stem_radius_min_m || r > o.stem_radius_max_m) continue;
        Eigen::Vector3d d(cyl->axis().to_vector().x(), cyl->axis().to_vector().y(),
                          cyl->axis().to_vector().z());
        d.normalize();
        if (d.z() < 0) d = -d;
        if (std::acos(std::min(1.0, d.z())) > o.stem_max_tilt_rad) continue;
        const Eigen::Vector3d p(cyl->axis().point().x(), cyl->axis().point().y(),
                                cyl->axis().point().z());
        double zmin = 1e9, zmax = -1e9;
        for (std::size_t i : shape->indices_of_assigned_points()) {
          zmin = std::min(zmin, pts[i].first.z());
          zmax = std::max(zmax, pts[i].first.z());
        }
        auto at_z = [&](double z) { return Eigen::Vector3d(p + d * ((z - p.z()) / d.z())); };
        PerceivedStem st;
        st.p_W_axis = at_z(0.5 * (zmin + zmax));
        st.direction = d;
        st.radius_m = r;
        st.z_min_m = zmin;
        st.z_max_m = zmax;
        st.inliers = static_cast<int>(shape->indices_of_assigned_points().size());
        StemPiece piece;
        piece.p_W_bottom = at_z(zmin);
        piece.p_W_top = at_z(zmax);
        piece.radius_m = r;
        piece.inliers = st.inliers;
        st.pieces = {piece};
        scene.stems.push_back(st);
      }
    }
  }
  {
    PwnVector pts = ToPwn(input.fruit_points);
    if (pts.size() >= static_cast<size_t>(o.fruit_min_inliers)) {
      Ransac ransac;
      ransac.set_input(pts);
      ransac.add_shape_factory<CgalSphere>();
      Ransac::Parameters par;
      par.probability = 0.05;
      par.min_points = static_cast<std::size_t>(o.fruit_min_inliers);
      par.epsilon = 1.5 * o.fit_threshold_m;
      par.cluster_epsilon = 0.01;
      par.normal_threshold = 0.85;
      ransac.detect(par);
      for (const auto& shape : ransac.shapes()) {
        const auto* sph = dynamic_cast<const CgalSphere*>(shape.get());
        if (!sph) continue;
        const double r = sph->radius();
        if (r < o.fruit_radius_min_m || r > o.fruit_radius_max_m) continue;
        PerceivedFruit f;
        f.p_W_center = Eigen::Vector3d(sph->center().x(), sph->center().y(), sph->center().z());
        f.radius_m = f.half_length_m = r;
        f.inliers = static_cast<int>(shape->indices_of_assigned_points().size());
        scene.fruits.push_back(f);
      }
    }
  }
  AssociateNearest(o, &scene);
  scene.status = scene.stems.empty()
                     ? (scene.fruits.empty() ? SceneStatus::kNothingFound : SceneStatus::kNoStem)
                     : (scene.fruits.empty() ? SceneStatus::kNoFruit : SceneStatus::kOk);
  scene.timings.total_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return scene;
}

}  // namespace cropsim::perception::peers
