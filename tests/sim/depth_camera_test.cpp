// The depth camera: noise-free depth against independent intersections (sphere tracing of
// exact signed distances), noise statistics against the published formulas, dropouts,
// labels on the Bullet world's surfaces, the frame following the physics, bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <sstream>

#include "../common/input_error.h"
#include "core/random.h"
#include "core/scenario.h"
#include "sim/camera_rig.h"
#include "sim/depth_camera.h"
#include "sim/depth_camera_rng.h"
#include "sim/execution.h"
#include "sim/greenhouse.h"
#include "sim/video.h"
#include "sim/world.h"
#include "sim/world_testing.h"
#include "trial/trial.h"

namespace cropsim::sim {
namespace {

using cropsim::testing::InputErrorOf;
constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Isometry3d Pose(const Eigen::Vector3d& p, const Eigen::AngleAxisd& r) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = r.toRotationMatrix();
  X.translation() = p;
  return X;
}

// Exact signed distances in the primitive's frame (Quilez's formulas).
double SdfSphere(const Eigen::Vector3d& q, double r) { return q.norm() - r; }
double SdfBox(const Eigen::Vector3d& q, const Eigen::Vector3d& e) {
  const Eigen::Vector3d d = q.cwiseAbs() - e;
  return d.cwiseMax(0.0).norm() + std::min(d.maxCoeff(), 0.0);
}
double SdfCylinder(const Eigen::Vector3d& q, double r, double h) {
  const Eigen::Vector2d d(std::hypot(q.x(), q.y()) - r, std::abs(q.z()) - h);
  return d.cwiseMax(0.0).norm() + std::min(d.maxCoeff(), 0.0);
}
double SdfCapsule(const Eigen::Vector3d& q, double r, double h) {
  return (q - Eigen::Vector3d(0, 0, std::clamp(q.z(), -h, h))).norm() - r;
}

/// First t along o + t d (|d| = 1 here) where the exact SDF reaches 0, by sphere tracing.
double Trace(const std::function<double(const Eigen::Vector3d&)>& sdf, const Eigen::Vector3d& o,
             const Eigen::Vector3d& d) {
  double t = 0;
  for (int i = 0; i < 5000 && t < 10; ++i) {
    const double s = sdf(o + t * d);
    if (s < 1e-11) return t;
    t += s;
  }
  return kInf;
}

TEST(DepthCamera, NoiseFreeDepthEqualsIndependentIntersectionsAtEveryPixel) {
  RenderGeometry g;
  g.has_ground = false;
  RenderPrimitive sphere;
  sphere.shape = PrimitiveShape::kSphere;
  sphere.radius_m = 0.08;
  sphere.X_WP = Pose({0.9, -0.15, 0.05}, Eigen::AngleAxisd(0, Eigen::Vector3d::UnitZ()));
  sphere.label = {0, PartKind::kFruit, 0};
  RenderPrimitive cylinder;
  cylinder.shape = PrimitiveShape::kCylinder;
  cylinder.radius_m = 0.03;
  cylinder.length_m = 0.4;
  cylinder.X_WP =
      Pose({1.0, 0.1, 0.0}, Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 0.3, 0).normalized()));
  cylinder.label = {0, PartKind::kStem, 1};
  RenderPrimitive capsule;
  capsule.shape = PrimitiveShape::kCapsule;
  capsule.radius_m = 0.025;
  capsule.length_m = 0.2;
  capsule.X_WP =
      Pose({0.8, 0.0, -0.15}, Eigen::AngleAxisd(1.2, Eigen::Vector3d(0.2, 1, 0.5).normalized()));
  capsule.label = {-1, PartKind::kArm, 3};
  RenderPrimitive box;
  box.shape = PrimitiveShape::kBox;
  box.half_extents_m = {0.05, 0.08, 0.03};
  box.X_WP =
      Pose({1.1, -0.05, 0.12}, Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 1).normalized()));
  box.label = {-1, PartKind::kGripper, 9};
  RenderPrimitive leaf;
  leaf.shape = PrimitiveShape::kLeafBlade;
  leaf.length_m = 0.16;
  leaf.width_m = 0.07;
  leaf.X_WP =
      Pose({0.7, 0.05, 0.1}, Eigen::AngleAxisd(1.3, Eigen::Vector3d(0.3, 1, 0.2).normalized()));
  leaf.label = {0, PartKind::kLeaf, 2};
  g.primitives = {sphere, cylinder, capsule, box, leaf};

  CameraIntrinsics K;
  K.width = 160;
  K.height = 120;
  K.fx = K.fy = 150;
  K.cx = 79.5;
  K.cy = 59.5;
  K.near_m = 0.05;
  K.far_m = 5;
  const Eigen::Isometry3d X_WC = LookAtPose({0, 0.02, 0.03}, {1, 0, 0});
  DepthCamera camera(K);
  const DepthFrame f = camera.Render(g, X_WC, nullptr);
  ASSERT_EQ(f.Validate(), "");

  std::vector<std::function<double(const Eigen::Vector3d&)>> sdf;
  for (const RenderPrimitive& p : g.primitives) {
    const Eigen::Isometry3d X_PW = p.X_WP.inverse();
    if (p.shape == PrimitiveShape::kSphere)
      sdf.push_back([=](const Eigen::Vector3d& x) { return SdfSphere(X_PW * x, p.radius_m); });
    if (p.shape == PrimitiveShape::kCylinder)
      sdf.push_back([=](const Eigen::Vector3d& x) {
        return SdfCylinder(X_PW * x, p.radius_m, 0.5 * p.length_m);
      });
    if (p.shape == PrimitiveShape::kCapsule)
      sdf.push_back([=](const Eigen::Vector3d& x) {
        return SdfCapsule(X_PW * x, p.radius_m, 0.5 * p.length_m);
      });
    if (p.shape == PrimitiveShape::kBox)
      sdf.push_back([=](const Eigen::Vector3d& x) { return SdfBox(X_PW * x, p.half_extents_m); });
  }
  int hits = 0, leaf_hits = 0;
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d d_W = (X_WC.linear() * K.Ray(u, v)).normalized();
      const Eigen::Vector3d o = X_WC.translation();
      const double z_per_t = d_W.dot(X_WC.linear().col(2));
      double best = kInf;
      uint32_t label = 0;
      for (size_t i = 0; i < sdf.size(); ++i) {
        const double t = Trace(sdf[i], o, d_W);
        if (t < best) best = t, label = g.primitives[i].label.Code();
      }
      // The leaf: the plane of its frame, inside the outline.
      const Eigen::Vector3d n = leaf.X_WP.linear().col(2), x_axis = leaf.X_WP.linear().col(0);
      const double t_leaf = n.dot(leaf.X_WP.translation() - o) / n.dot(d_W);
      if (t_leaf > 0 && t_leaf < best) {
        const Eigen::Vector3d q = leaf.X_WP.inverse() * (o + t_leaf * d_W);
        if (q.x() > 0 && q.x() < leaf.length_m &&
            std::abs(q.y()) <=
                0.5 * leaf.width_m * LeafBladeHalfWidthFraction(q.x() / leaf.length_m)) {
          best = t_leaf;
          label = leaf.label.Code();
          (void)x_axis;
        }
      }
      const size_t k = static_cast<size_t>(v) * K.width + u;
      if (!std::isfinite(best)) {
        EXPECT_TRUE(std::isnan(f.depth_m[k])) << "pixel " << u << "," << v;
        EXPECT_EQ(f.labels[k], 0u);
        continue;
      }
      ++hits;
      leaf_hits += label == leaf.label.Code();
      EXPECT_NEAR(f.depth_m[k], best * z_per_t, 1e-5) << "pixel " << u << "," << v;
      EXPECT_EQ(f.labels[k], label) << "pixel " << u << "," << v;
    }
  }
  EXPECT_GT(hits, 1500) << "the scene fills a good part of the image";
  EXPECT_GT(leaf_hits, 100);
}

/// Depth residuals (measured − ideal) of a large plate 3° off facing the camera at depth z,
/// over several frames: their RMS, and the fraction of pixels without a return.
struct PlateStats {
  double rms_m = 0;
  double dropout = 0;
};
PlateStats Plate(NoiseModel model, double z, double tilt_rad, int frames) {
  RenderGeometry g;
  g.has_ground = false;
  RenderPrimitive plate;
  plate.shape = PrimitiveShape::kBox;
  plate.half_extents_m = {5, 5, 0.001};
  plate.X_WP = Pose({0, 0, z + 0.001}, Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitX()));
  g.primitives = {plate};
  CameraIntrinsics K;
  K.width = 200;
  K.height = 150;
  K.fx = K.fy = 300;
  K.cx = 99.5;
  K.cy = 74.5;
  K.far_m = 8;
  DepthCamera ideal(K);
  const DepthFrame truth = ideal.Render(g, Eigen::Isometry3d::Identity(), nullptr);
  DepthCamera camera(K, NoiseParams::ForModel(model));
  double sum2 = 0;
  long n = 0, dropped = 0, total = 0;
  for (int i = 0; i < frames; ++i) {
    Rng rng(DeriveSeed(7, "plate", i));
    const DepthFrame f = camera.Render(g, Eigen::Isometry3d::Identity(), &rng);
    for (size_t k = 0; k < f.depth_m.size(); ++k) {
      ++total;
      if (!std::isfinite(f.depth_m[k])) {
        ++dropped;
        continue;
      }
      const double r = f.depth_m[k] - truth.depth_m[k];
      sum2 += r * r;
      ++n;
    }
  }
  return {std::sqrt(sum2 / n), static_cast<double>(dropped) / total};
}

TEST(DepthNoise, StereoSigmaMatchesZSquaredFormulaAtHalfAndOneMetre) {
  // RMS_z = z² σ_sub / (f B): D435 0.9 mm at 0.5 m and 3.6 mm at 1 m (docs/parameters.md).
  for (auto [model, f_px, baseline] : {std::tuple{NoiseModel::kGaussianD435, 447.0, 0.050},
                                       std::tuple{NoiseModel::kGaussianD415, 1005.0, 0.055}}) {
    for (double z : {0.5, 1.0}) {
      const double expected = z * z * 0.08 / (f_px * baseline);
      const PlateStats s = Plate(model, z, 3 * M_PI / 180, 4);
      EXPECT_NEAR(s.rms_m / expected, 1.0, 0.10) << NoiseModelName(model) << " at " << z << " m";
    }
  }
  EXPECT_NEAR(Plate(NoiseModel::kGaussianD435, 0.5, 0, 1).rms_m, 0.0009, 0.0001);
  EXPECT_NEAR(Plate(NoiseModel::kGaussianD435, 1.0, 0, 1).rms_m, 0.0036, 0.0004);
}

TEST(DepthNoise, KinectSigmaMatchesNguyenAxialModelAtHalfAndOneMetre) {
  for (double z : {0.6, 1.0}) {  // the Kinect's minimum range is 0.5 m
    const double theta = 3 * M_PI / 180;
    const double expected = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4) +
                            0.0001 / std::sqrt(z) * std::pow(theta / (M_PI / 2 - theta), 2);
    const PlateStats s = Plate(NoiseModel::kGaussianKinectV1, z, theta, 4);
    EXPECT_NEAR(s.rms_m / expected, 1.0, 0.10) << "gaussian_kinect_v1 at " << z << " m";
  }
  EXPECT_NEAR(Plate(NoiseModel::kGaussianKinectV1, 1.0, 0, 2).rms_m, 0.0019, 0.0002);
  // Inside its minimum range the Kinect returns nothing.
  EXPECT_GT(Plate(NoiseModel::kGaussianKinectV1, 0.45, 0, 1).dropout, 0.99);
}

TEST(DepthNoise, DropoutsRiseWithIncidenceAngle) {
  for (NoiseModel model : {NoiseModel::kGaussianD435, NoiseModel::kGaussianKinectV1}) {
    double last = -1;
    for (double deg : {0.0, 30.0, 50.0, 70.0}) {
      const double d = Plate(model, 1.0, deg * M_PI / 180, 1).dropout;
      EXPECT_GT(d, last) << NoiseModelName(model) << " at " << deg << "°";
      last = d;
    }
    EXPECT_LT(Plate(model, 1.0, 0, 1).dropout, 0.05) << "facing the camera: almost all return";
    EXPECT_GT(last, 0.3);
  }
}

TEST(DepthNoise, MixedPixelsAppearBetweenForegroundAndBackgroundAtDepthEdges) {
  RenderGeometry g;
  g.has_ground = false;
  RenderPrimitive back, front;
  back.shape = front.shape = PrimitiveShape::kBox;
  back.half_extents_m = {5, 5, 0.01};
  back.X_WP.translation() = Eigen::Vector3d(0, 0, 1.51);
  front.half_extents_m = {0.1, 0.1, 0.01};
  front.X_WP.translation() = Eigen::Vector3d(0, 0, 1.01);
  g.primitives = {back, front};
  CameraIntrinsics K;
  DepthCamera camera(K, NoiseParams::ForModel(NoiseModel::kGaussianD435));
  Rng rng(3);
  const DepthFrame f = camera.Render(g, Eigen::Isometry3d::Identity(), &rng);
  int mixed = 0;
  for (float z : f.depth_m) mixed += std::isfinite(z) && z > 1.05 && z < 1.45;
  EXPECT_GT(mixed, 50) << "flying pixels between the plate and the wall";
  EXPECT_LT(mixed, 1000) << "only along the edge";
}

TEST(DepthCameraWorld, EveryStemPixelLiesOnTheSimulatedStemSurface) {
  const Scenario s = DefaultScenario();
  const SceneSpec scene = GenerateGreenhouse(s.crop, RobotBasePose(s.robot), 2);
  const RobotModel robot = BuiltInArm();
  WorldOptions o;
  o.with_arm = false;
  World w(scene, robot, Eigen::VectorXd(), o);
  ASSERT_TRUE(Settle(w, Eigen::VectorXd(), 1.0));
  const double z_mid = scene.fruit({0, 0}).p_W_center.z();
  const Eigen::Vector3d p_stem = w.StemAxisAt(0, z_mid);
  DepthCamera camera(CameraIntrinsics{});
  const DepthFrame f =
      camera.Render(w.ExportRenderGeometry(),
                    LookAtPose(p_stem + Eigen::Vector3d(-0.45, 0.1, 0.05), p_stem), nullptr);
  const OrganisedCloud cloud = FrameToCloud(f, true);
  int stem_pixels = 0;
  for (const CloudPoint& pt : cloud.points) {
    const InstanceLabel l = InstanceLabel::FromCode(pt.label);
    if (l.kind != PartKind::kStem || !pt.p.allFinite()) continue;
    ++stem_pixels;
    const StemSegment& spec = scene.plants[l.plant].stem[l.index];
    const Eigen::Isometry3d X_WS = w.StemSegmentPose(l.plant, l.index);
    const Eigen::Vector3d q = X_WS.inverse() * pt.p.cast<double>();
    const double half = 0.5 * (spec.p_W_top - spec.p_W_bottom).norm();
    // On the side at the radius, or on an end cap within it (float cloud: ~1e-6 m).
    const double radial = std::hypot(q.x(), q.y());
    const bool side = std::abs(radial - spec.radius_m) < 2e-5 && std::abs(q.z()) <= half + 2e-5;
    const bool cap = std::abs(std::abs(q.z()) - half) < 2e-5 && radial <= spec.radius_m + 2e-5;
    EXPECT_TRUE(side || cap) << "stem " << l.index << ": radial " << radial << " vs "
                             << spec.radius_m << ", z " << q.z() << " of ±" << half;
  }
  EXPECT_GT(stem_pixels, 500);
}

TEST(DepthCameraWorld, FruitRipenessDrawIsTheColourTheWorldRenders) {
  // The target choice reads FruitRipenessOf from core; the renderer colours the fruit. Both
  // must tell the same fruit green, or a harvester would aim at what it cannot see as ripe.
  const Scenario s = DefaultScenario();
  int unripe = 0, ripe = 0;
  for (uint64_t seed : {1, 2, 3, 4, 5}) {
    const SceneSpec scene =
        GenerateGreenhouse(CropPreset("greenhouse"), RobotBasePose(s.robot), seed);
    WorldOptions o;
    o.with_arm = false;
    const RobotModel robot = BuiltInArm();  // the world keeps a reference to it
    World w(scene, robot, Eigen::VectorXd(), o);
    for (const RenderPrimitive& prim : w.ExportRenderGeometry().primitives) {
      if (prim.label.kind != PartKind::kFruit || prim.shape != PrimitiveShape::kEllipsoid) continue;
      const bool green = prim.material.rgb.y() > prim.material.rgb.x();
      const FruitRipeness r = FruitRipenessOf(scene, {prim.label.plant, prim.label.index});
      EXPECT_EQ(green, r.unripe) << "seed " << seed << " plant " << prim.label.plant << " fruit "
                                 << prim.label.index;
      (r.unripe ? unripe : ripe) += 1;
    }
  }
  EXPECT_GT(unripe, 0);
  EXPECT_GT(ripe, unripe);
}

TEST(DepthCameraWorld, LeafPushedByTheProbeAppearsWhereBulletHasIt) {
  const Scenario s = DefaultScenario();
  SceneSpec scene = GenerateGreenhouse(s.crop, RobotBasePose(s.robot), 1);
  PlantSpec& plant = scene.plants[0];
  plant.fruits.clear();
  plant.leaves.resize(1);
  const LeafSpec leaf = plant.leaves[0];
  const RobotModel robot = BuiltInArm();
  WorldOptions o;
  o.with_arm = false;
  o.allow_sleeping = false;
  World w(scene, robot, Eigen::VectorXd(), o);
  ASSERT_TRUE(Settle(w, Eigen::VectorXd(), 2.0));
  const double s_mid = leaf.petiole_length_m + 0.5 * leaf.blade_length_m;
  const Eigen::Vector3d p_rest = w.LeafPose(0, 0) * Eigen::Vector3d(s_mid, 0, 0);
  const Eigen::Vector3d n_rest = w.LeafPose(0, 0).linear().col(2);
  for (int k = 0; k < 480; ++k) {  // press 3 cm into the blade from above, at 1 mm per step
    sim::WorldProbe::SetProbe(w, p_rest + (0.01 + std::max(-0.03, 0.04 - 0.001 * k)) * n_rest,
                              0.01);
    ASSERT_TRUE(w.Step());
  }
  const Eigen::Isometry3d X_WL = w.LeafPose(0, 0);  // Bullet's pushed leaf
  const Eigen::Vector3d p_blade = X_WL * Eigen::Vector3d(s_mid, 0, 0);
  ASSERT_GT((p_blade - p_rest).norm(), 0.01) << "the probe moved the leaf";
  // A camera under the blade (the probe is above it) and out beyond its tip, away from the
  // stem, 0.3 m from the blade centre.
  const Eigen::Vector3d n = X_WL.linear().col(2);
  const Eigen::Vector3d view = (n - 0.8 * X_WL.linear().col(0)).normalized();
  CameraIntrinsics K;
  DepthCamera camera(K);
  const DepthFrame f =
      camera.Render(w.ExportRenderGeometry(), LookAtPose(p_blade - 0.3 * view, p_blade), nullptr);
  const size_t centre = static_cast<size_t>(240) * K.width + 320;  // (319.5, 239.5) ± 0.5 px
  const InstanceLabel l = InstanceLabel::FromCode(f.labels[centre]);
  EXPECT_EQ(l.kind, PartKind::kLeaf);
  EXPECT_EQ(l.index, 0);
  // The pixel's ray is 0.5 px off the axis; the blade is flat: its depth is the plane's.
  const Eigen::Isometry3d X_WC = f.X_WC;
  const Eigen::Vector3d d_W = X_WC.linear() * K.Ray(320, 240);
  const double t = n.dot(p_blade - X_WC.translation()) / n.dot(d_W);
  EXPECT_NEAR(f.depth_m[centre], t, 1e-5);
  EXPECT_NEAR(t, 0.3, 1e-3) << "the blade centre is on the axis";
  // The same look at where the blade rested finds no surface 0.3 m away: the leaf has moved.
  const DepthFrame before =
      camera.Render(w.ExportRenderGeometry(), LookAtPose(p_rest - 0.3 * n_rest, p_rest), nullptr);
  EXPECT_FALSE(std::abs(before.depth_m[centre] - 0.3) < 0.005) << before.depth_m[centre];
}

TEST(PixelNoise, BatchNormalsHaveUnitVarianceGaussianTailsAndAnIndependentDropoutCoin) {
  // Against the normal's own moments and tail masses P(|x| > a) = erfc(a / √2), drawn as the
  // camera draws them: one row's bits, then the batch.
  const int n = 2'000'000;
  std::vector<uint64_t> bits(n);
  for (int k = 0; k < n; ++k) bits[k] = PixelBits(12345, static_cast<uint64_t>(k), kAxialStream);
  std::vector<float> x(n);
  NormalsFromBits(bits.data(), x.data(), n);
  double sum = 0, sum2 = 0, sum4 = 0, coin = 0, coin_x = 0;
  long beyond[3] = {0, 0, 0};
  const double a[3] = {1.0, 2.5, 4.0};
  for (int k = 0; k < n; ++k) {
    sum += x[k], sum2 += x[k] * x[k], sum4 += x[k] * x[k] * x[k] * x[k];
    for (int i = 0; i < 3; ++i) beyond[i] += std::abs(x[k]) > a[i];
    const double c = DropoutCoin(bits[k]);
    coin += c, coin_x += (c - 0.5) * x[k];
  }
  EXPECT_NEAR(sum / n, 0, 0.003);
  EXPECT_NEAR(sum2 / n, 1, 0.005);
  EXPECT_NEAR(sum4 / n, 3, 0.03);
  for (int i = 0; i < 3; ++i) {
    const double p = std::erfc(a[i] / std::sqrt(2.0));
    EXPECT_NEAR(static_cast<double>(beyond[i]) / n, p, 5 * std::sqrt(p / n)) << "|x| > " << a[i];
  }
  EXPECT_NEAR(coin / n, 0.5, 0.001) << "the dropout coin is uniform";
  EXPECT_NEAR(coin_x / n / std::sqrt(1.0 / 12), 0, 0.005) << "and uncorrelated with the normal";
}

TEST(PixelNoise, PolynomialBoxMullerEqualsLibmBoxMullerOnTheSameBits) {
  // The float polynomials against libm in double: √(−2 ln u₁) (cos θ, sin θ), θ = φ + qπ/2.
  double worst = 0;
  double sum_cs = 0;
  const int n = 200'000;
  for (uint64_t k = 0; k < n; ++k) {
    const uint64_t bits = PixelBits(99, k, kAxialStream);
    const double u1 = static_cast<double>((bits & 0xffffff) + 1) * 0x1.0p-24;
    const double phi = (static_cast<double>((bits >> 24) & 0x3fffff) * 0x1.0p-22 - 0.5) * M_PI / 2;
    const double theta = phi + static_cast<double>((bits >> 46) & 3) * M_PI / 2;
    const double r = std::sqrt(-2 * std::log(u1));
    const NormalPair pair = NormalsFromBits(bits);
    worst = std::max(worst, std::abs(pair.cos - r * std::cos(theta)));
    worst = std::max(worst, std::abs(pair.sin - r * std::sin(theta)));
    sum_cs += pair.cos * pair.sin;
  }
  EXPECT_LT(worst, 2e-6) << "float rounding only";
  EXPECT_NEAR(sum_cs / n, 0, 0.01) << "a pair's two normals are uncorrelated";
}

TEST(PixelNoise, SameSeedGivesTheSameFrameAndAReusedFrameEqualsAFreshOne) {
  RenderGeometry g;
  RenderPrimitive ball, plate;
  ball.shape = PrimitiveShape::kSphere;
  ball.radius_m = 0.1;
  ball.X_WP.translation() = Eigen::Vector3d(0.05, 0, 0.8);
  plate.shape = PrimitiveShape::kBox;
  plate.half_extents_m = {2, 2, 0.01};
  plate.X_WP = Pose({0, 0, 1.2}, Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitX()));
  g.primitives = {ball, plate};
  g.has_ground = false;
  CameraIntrinsics K;
  K.width = 160, K.height = 120, K.fx = K.fy = 150, K.cx = 79.5, K.cy = 59.5;
  for (NoiseModel model :
       {NoiseModel::kGaussianD435, NoiseModel::kGaussianD415, NoiseModel::kGaussianKinectV1}) {
    DepthCamera camera(K, NoiseParams::ForModel(model));
    Rng a(DeriveSeed(4, "camera", 0)), b(DeriveSeed(4, "camera", 0)), c(DeriveSeed(5, "camera", 0));
    DepthFrame reused;
    camera.Render(g, Eigen::Isometry3d::Identity(), &c, 0, &reused);  // another frame first
    const DepthFrame fresh = camera.Render(g, Eigen::Isometry3d::Identity(), &a);
    camera.Render(g, Eigen::Isometry3d::Identity(), &b, 0, &reused);
    ASSERT_EQ(fresh.depth_m.size(), reused.depth_m.size());
    EXPECT_EQ(0, std::memcmp(fresh.depth_m.data(), reused.depth_m.data(),
                             fresh.depth_m.size() * sizeof(float)))
        << NoiseModelName(model) << ": same seed, same depth bit for bit (NaNs included)";
    EXPECT_EQ(fresh.rgb, reused.rgb);
    EXPECT_EQ(fresh.labels, reused.labels);
    Rng d(DeriveSeed(5, "camera", 0));
    const DepthFrame other = camera.Render(g, Eigen::Isometry3d::Identity(), &d);
    int differ = 0;
    for (size_t k = 0; k < other.depth_m.size(); ++k)
      differ += std::isfinite(other.depth_m[k]) && std::isfinite(fresh.depth_m[k]) &&
                other.depth_m[k] != fresh.depth_m[k];
    EXPECT_GT(differ, static_cast<int>(other.depth_m.size() / 4))
        << NoiseModelName(model) << ": another seed, other noise";
  }
}

TEST(CameraInput, BadIntrinsicsRangeNoiseAndLinkAreErrorsNamingKeyAndValue) {
  auto load = [](const std::string& yaml) { return LoadScenario(YAML::Load(yaml), "cam.yaml"); };
  std::string e = InputErrorOf([&] { load("camera: {fx: 0}"); });
  EXPECT_NE(e.find("camera.fx"), std::string::npos) << e;
  EXPECT_NE(e.find("0"), std::string::npos) << e;
  e = InputErrorOf([&] { load("camera: {fy: -300}"); });
  EXPECT_NE(e.find("camera.fy"), std::string::npos) << e;
  EXPECT_NE(e.find("-300"), std::string::npos) << e;
  e = InputErrorOf([&] { load("camera: {width: 0}"); });
  EXPECT_NE(e.find("camera.width"), std::string::npos) << e;
  e = InputErrorOf([&] { load("camera: {near_m: 2, far_m: 1.5}"); });
  EXPECT_NE(e.find("camera.far_m"), std::string::npos) << e;
  EXPECT_NE(e.find("1.5"), std::string::npos) << e;
  e = InputErrorOf([&] { load("camera: {noise: kinect_v2}"); });
  EXPECT_NE(e.find("camera.noise"), std::string::npos) << e;
  EXPECT_NE(e.find("kinect_v2"), std::string::npos) << e;
  e = InputErrorOf([&] { load("camera: [{name: a}, {name: a}]"); });
  EXPECT_NE(e.find("camera[1].name"), std::string::npos) << e;
  e = InputErrorOf([&] { load("camera: {zoom: 2}"); });
  EXPECT_NE(e.find("zoom"), std::string::npos) << e;

  const Scenario s = load("camera: {name: wrist, link: no_such_link}");
  e = InputErrorOf([&] { ValidateCamera(s.cameras[0], BuiltInArm(), s.source); });
  EXPECT_NE(e.find("link"), std::string::npos) << e;
  EXPECT_NE(e.find("no_such_link"), std::string::npos) << e;
  EXPECT_NE(e.find("wrist"), std::string::npos) << e;
  EXPECT_EQ(InputErrorOf([&] { ValidateCamera(load("camera: {}").cameras[0], BuiltInArm(), "x"); }),
            "");
  e = InputErrorOf([&] { FindCamera(s, "overhead"); });
  EXPECT_NE(e.find("overhead"), std::string::npos) << e;

  CameraIntrinsics K;
  K.fx = -1;
  e = InputErrorOf([&] { DepthCamera camera(K); });
  EXPECT_NE(e.find("fx = -1"), std::string::npos) << e;
  K = CameraIntrinsics{};
  K.near_m = 3;
  e = InputErrorOf([&] { DepthCamera camera(K); });
  EXPECT_NE(e.find("far_m = 3"), std::string::npos) << e;
  e = InputErrorOf([&] { NoiseFromName("d455"); });
  EXPECT_NE(e.find("'d455'"), std::string::npos) << e;
}

TEST(CameraInput, ScenarioCameraRoundTripsAndAbsentCameraKeepsTheDigest) {
  const Scenario plain = DefaultScenario();
  EXPECT_TRUE(ScenarioToYaml(plain)["camera"].IsNull() || !ScenarioToYaml(plain)["camera"]);
  const Scenario s = LoadScenario(
      YAML::Load("camera: {name: top, mount: fixed, position_m: [0, 0, 2], look_at_m: [0.5, 0, 1], "
                 "width: 320, height: 240, fx: 300, fy: 300, noise: gaussian_kinect_v1}"),
      "cam.yaml");
  ASSERT_EQ(s.cameras.size(), 1u);
  EXPECT_DOUBLE_EQ(s.cameras[0].intrinsics.cx, 159.5) << "principal point defaults to the centre";
  const Scenario back = LoadScenario(ScenarioToYaml(s), "back.yaml");
  EXPECT_EQ(ScenarioDigest(back), ScenarioDigest(s));
  EXPECT_EQ(back.cameras[0].noise, "gaussian_kinect_v1");
  EXPECT_NE(ScenarioDigest(s), ScenarioDigest(plain));
}

}  // namespace
}  // namespace cropsim::sim

namespace cropsim::sim {
namespace {

TEST(TrialVideo, AimedObserverFramesTheMotionAndSeesTheTargetFruitPastTheMast) {
  // The targets of a lab and a greenhouse trial (their records: plant 0 fruit 0, plant 4
  // fruit 0), from the arm's start configuration.
  for (const auto& [preset, seed, target] :
       {std::tuple{"lab", 1, FruitRef{0, 0}}, std::tuple{"greenhouse", 2, FruitRef{4, 0}}}) {
    Scenario s = DefaultScenario();
    s.crop = CropPreset(preset);
    s.seed = seed;
    const RobotModel robot = trial::LoadTrialRobot(s);
    const SceneSpec scene = GenerateGreenhouse(s.crop, RobotBasePose(s.robot), s.seed);
    World w(scene, robot, trial::TrialStartConfiguration(s, robot), WorldOptionsFrom(s.physics));
    const Eigen::Vector3d p_WF = w.FruitPose(target).translation();
    const Eigen::Vector3d p_WT = w.TcpPose().translation();
    const CameraConfig cam = AimObserver(ObserverCamera(s), p_WT, p_WF);
    const CameraIntrinsics& K = cam.intrinsics;
    const Eigen::Isometry3d X_CW = CameraPose(cam, w).inverse();
    for (const Eigen::Vector3d& p_W : {p_WF, p_WT}) {  // both in the middle 80 % of the image
      const Eigen::Vector3d p = X_CW * p_W;
      ASSERT_GT(p.z(), 0) << preset;
      EXPECT_NEAR(K.fx * p.x() / p.z() + K.cx, K.cx, 0.4 * K.width) << preset;
      EXPECT_NEAR(K.fy * p.y() / p.z() + K.cy, K.cy, 0.4 * K.height) << preset;
    }
    DepthCamera camera(K);
    const DepthFrame f = camera.Render(w.ExportRenderGeometry(), CameraPose(cam, w), nullptr);
    const uint32_t fruit = InstanceLabel{target.plant, PartKind::kFruit, target.fruit}.Code();
    const long seen = std::count(f.labels.begin(), f.labels.end(), fruit);
    EXPECT_GT(seen, 150) << preset << ": the target fruit is in sight (pixels)";
  }
}

TEST(TrialVideo, FramesAtTwentyPerSimulatedSecondAndTheRecordIsUnchanged) {
  const Scenario s = DefaultScenario();
  trial::TrialOptions plain;
  plain.include_timings = false;
  const nlohmann::json without = trial::RunTrial(s, plain);
  const std::string dir = ::testing::TempDir() + "cropsim_video_test/";
  std::filesystem::remove_all(dir);
  trial::TrialOptions with = plain;
  with.video_file = dir;
  with.snapshot_png = ::testing::TempDir() + "cropsim_video_test.png";
  const nlohmann::json record = trial::RunTrial(s, with);
  EXPECT_EQ(record.dump(), without.dump()) << "watching does not change the trial";
  int frames = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    frames += e.path().extension() == ".png";
  const double motion_s = record["cycle_time_s"].get<double>();
  ASSERT_GT(motion_s, 1.0);
  EXPECT_NEAR(frames, 20 * motion_s + 20, 3)
      << "one frame per 50 ms of the motion, and the last held for a second";
  EXPECT_TRUE(std::filesystem::exists(with.snapshot_png));
  EXPECT_NE(InputErrorOf([&] { TrialVideo("x.gif", ObserverCamera(s), 20); }).find("'.gif'"),
            std::string::npos);
}

TEST(TrialVideo, PerceivedTrialShowsTheLookStageFrameByFrameBeforeTheHarvest) {
  // The per-pixel D435: this trial must reach the harvest, which seed 1 on the stereo d435
  // frames does not (its perception fails; docs/sensors.md), and the video is the subject.
  const Scenario s = LoadScenario(YAML::Load("seed: 1\nstem_estimate: {mode: perceived}\n"
                                             "camera: {noise: gaussian_d435}\nlook: {views: 3}\n"),
                                  "look_video.yaml");
  trial::TrialOptions plain;
  plain.include_timings = false;
  const nlohmann::json without = trial::RunTrial(s, plain);
  const std::string dir = ::testing::TempDir() + "cropsim_look_video_test/";
  std::filesystem::remove_all(dir);
  trial::TrialOptions with = plain;
  with.video_file = dir;
  const nlohmann::json record = trial::RunTrial(s, with);
  EXPECT_EQ(record.dump(), without.dump()) << "watching the look does not change the trial";
  // The sidecar: one row per frame, in order, with its stage.
  std::ifstream in(TrialVideo::StagesFile(dir));
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "frame,time_s,stage");
  std::vector<std::string> stages;
  std::map<std::string, int> count;
  double last_t = -1;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string frame, t, stage;
    std::getline(row, frame, ','), std::getline(row, t, ','), std::getline(row, stage);
    EXPECT_EQ(std::stoi(frame), static_cast<int>(stages.size()));
    EXPECT_GE(std::stod(t), last_t) << "frames in the order of simulated time";
    last_t = std::stod(t);
    stages.push_back(stage);
    ++count[stage.substr(0, stage.find(':'))];
  }
  int pngs = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, static_cast<int>(stages.size()));
  // The look's frames cover its simulated time at 20 per second, then the harvest's, then
  // the outcome held for a second.
  const double look_s = record["look"]["motion_s"].get<double>();
  ASSERT_GT(look_s, 1.0);
  EXPECT_NEAR(count["look"], 20 * look_s, 2);
  EXPECT_NEAR(count["look"] + count["harvest"], 20 * record["cycle_time_s"].get<double>(), 3);
  EXPECT_EQ(count["outcome"], 20);
  const auto first_harvest = std::find(stages.begin(), stages.end(), "harvest");
  ASSERT_NE(first_harvest, stages.end()) << record["outcome"] << ": " << record["reason"];
  EXPECT_TRUE(std::all_of(stages.begin(), first_harvest,
                          [](const std::string& st) { return st.rfind("look: ", 0) == 0; }));
  // Every view the arm reached was held, and the return to the start watched.
  const int reached = record["look"]["views_reached"].get<int>();
  EXPECT_GE(reached, 2);
  int held = 0;
  for (int k = 0; k < 3; ++k)
    held +=
        std::count(stages.begin(), first_harvest, "look: holding at view " + std::to_string(k)) > 0;
  EXPECT_EQ(held, reached);
  EXPECT_NE(std::find(stages.begin(), first_harvest, "look: back to the start"), first_harvest);
}

}  // namespace
}  // namespace cropsim::sim
