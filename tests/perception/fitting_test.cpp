#include "perception/fitting.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <iostream>

#include "core/random.h"

namespace cropsim::perception {
namespace {

/// Points on the camera-facing arc (±half_arc) of a vertical 6 mm cylinder, 0.5 m from the
/// camera, with Gaussian noise σ along each ray (as a stereo camera's depth noise).
std::vector<FitPoint> NoisyArc(double sigma, double half_arc, uint64_t seed) {
  Rng rng(seed);
  const Eigen::Vector3d cam(-0.5, 0, 0.9);
  std::vector<FitPoint> pts;
  for (int i = 0; i < 1500; ++i) {
    const double phi = M_PI + rng.Uniform(-half_arc, half_arc);
    const Eigen::Vector3d p(0.006 * std::cos(phi), 0.006 * std::sin(phi), rng.Uniform(0.8, 1.0));
    FitPoint fp;
    fp.origin = cam;
    fp.ray = (p - cam).normalized();
    fp.sigma_m = sigma;
    fp.p = p + fp.ray * rng.Normal() * sigma;
    pts.push_back(fp);
  }
  return pts;
}

// The unrefined fits (Kåsa's algebraic circle, and the orthogonal-distance cylinder) are
// biased low by 1-3.6 mm on a short noisy arc; the along-ray residual is within 0.5 mm.
TEST(CylinderFit, AlongRayResidualRemovesTheRadiusBiasOfOrthogonalFits) {
  for (double sigma : {0.0005, 0.001, 0.0015}) {
    for (double half_arc : {0.6, 0.9}) {
      double e_kasa = 0, e_orth = 0, e_ray = 0;
      const int n = 8;
      for (int seed = 1; seed <= n; ++seed) {
        const std::vector<FitPoint> pts = NoisyArc(sigma, half_arc, seed);
        std::vector<Eigen::Vector2d> xy;
        for (const auto& fp : pts)
          if (std::abs(fp.p.z() - 0.9) < 0.02) xy.push_back(fp.p.head<2>());
        const Circle2 c = FitCircleAlgebraic(xy);
        ASSERT_TRUE(c.ok);
        Cylinder init;
        init.point = Eigen::Vector3d(c.center.x(), c.center.y(), 0.9);
        init.radius_m = std::clamp(c.radius_m, 0.003, 0.011);
        CylinderFitOptions o;
        o.scale_m = 0.0015;
        o.residual = CylinderResidual::kOrthogonal;
        const CylinderFitResult orth = RefineCylinder(pts, init, o);
        o.residual = CylinderResidual::kAlongRay;
        const CylinderFitResult ray = RefineCylinder(pts, orth.cylinder, o);
        ASSERT_TRUE(orth.ok && ray.ok);
        e_kasa += (c.radius_m - 0.006) / n;
        e_orth += (orth.cylinder.radius_m - 0.006) / n;
        e_ray += (ray.cylinder.radius_m - 0.006) / n;
      }
      std::cout << "σ " << 1000 * sigma << " mm, arc ±" << half_arc
                << " rad: mean radius error Kåsa " << 1000 * e_kasa << " mm, orthogonal LM "
                << 1000 * e_orth << " mm, along-ray LM " << 1000 * e_ray << " mm\n";
      EXPECT_LE(std::abs(e_ray), 0.0005);
      if (sigma >= 0.001) {
        EXPECT_GT(std::abs(e_orth), 0.001);
        EXPECT_GT(std::abs(e_kasa), 0.001);
      }
    }
  }
}

TEST(CylinderFit, NoiseFreeTiltedCylinderIsRecovered) {
  Rng rng(3);
  const Eigen::Vector3d d = Eigen::Vector3d(0.1, -0.05, 1).normalized();
  const Eigen::Vector3d c(0.01, 0.02, 0.9);
  const Eigen::Vector3d e1 = d.unitOrthogonal(), e2 = d.cross(e1);
  std::vector<FitPoint> pts;
  for (int i = 0; i < 500; ++i) {
    const double phi = rng.Uniform(0, 2 * M_PI), h = rng.Uniform(-0.1, 0.1);
    FitPoint fp;
    fp.p = c + h * d + 0.007 * (std::cos(phi) * e1 + std::sin(phi) * e2);
    fp.origin = fp.p + 0.5 * (std::cos(phi) * e1 + std::sin(phi) * e2);
    fp.ray = (fp.p - fp.origin).normalized();
    pts.push_back(fp);
  }
  Cylinder init;
  init.point = c + Eigen::Vector3d(0.002, -0.002, 0);
  init.radius_m = 0.005;
  const CylinderFitResult f = RefineCylinder(pts, init, CylinderFitOptions{});
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.cylinder.radius_m, 0.007, 1e-6);
  EXPECT_LT(f.cylinder.direction.cross(d).norm(), 1e-6);
  EXPECT_LT(f.cylinder.DistanceToAxis(c), 1e-6);
}

TEST(SpheroidFit, PartialViewOfASpheroidRecoversCentreAndAxes) {
  Rng rng(5);
  Spheroid truth;
  truth.center = Eigen::Vector3d(0.1, 0.2, 0.9);
  truth.radius_m = 0.04;
  truth.half_length_m = 0.05;
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 800; ++i) {
    // The camera-facing third (x < centre), as one view sees it.
    const double az = M_PI + rng.Uniform(-1.0, 1.0), el = rng.Uniform(-1.2, 1.2);
    pts.push_back(truth.center + Eigen::Vector3d(truth.radius_m * std::cos(el) * std::cos(az),
                                                 truth.radius_m * std::cos(el) * std::sin(az),
                                                 truth.half_length_m * std::sin(el)));
  }
  Spheroid init;
  ASSERT_TRUE(FitSphereAlgebraic(pts, &init));
  const SpheroidFitResult f = RefineSpheroid(pts, init, 0.003, true, 30);
  ASSERT_TRUE(f.ok);
  EXPECT_LT((f.spheroid.center - truth.center).norm(), 2e-4);
  EXPECT_NEAR(f.spheroid.radius_m, 0.04, 2e-4);
  EXPECT_NEAR(f.spheroid.half_length_m, 0.05, 2e-4);
}

}  // namespace
}  // namespace cropsim::perception
