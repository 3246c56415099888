#include "core/geometry.h"

#include <gtest/gtest.h>

#include <numbers>

#include "core/random.h"

namespace cropsim {
namespace {

TEST(Cardan, RoundTripsThroughRotation) {
  Rng rng(7);
  for (int i = 0; i < 1000; ++i) {
    const double a = rng.Uniform(-3, 3), b = rng.Uniform(-1.5, 1.5), g = rng.Uniform(-3, 3);
    const Eigen::Vector3d w = CardanFromRotation(RotationFromCardan(a, b, g));
    EXPECT_TRUE(RotationFromCardan(w[0], w[1], w[2]).isApprox(RotationFromCardan(a, b, g), 1e-12));
  }
}

TEST(Cardan, GammaIsTheHeadingOfTheApproachAxis) {
  const Eigen::Matrix3d R = RotationFromCardan(0.4, -0.3, 1.1);
  const Eigen::Vector3d x = R.col(0);
  EXPECT_NEAR(std::atan2(x.y(), x.x()), 1.1, 1e-12);
}

TEST(SegmentDistance, MatchesBruteForceSampling) {
  Rng rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Vector3d p[4];
    for (auto& v : p)
      v = Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    const double d = SegmentSegmentDistance(p[0], p[1], p[2], p[3], nullptr, nullptr);
    double brute = 1e9;
    for (int i = 0; i <= 200; ++i)
      for (int j = 0; j <= 200; ++j)
        brute = std::min(
            brute,
            ((p[0] + (p[1] - p[0]) * i / 200.0) - (p[2] + (p[3] - p[2]) * j / 200.0)).norm());
    EXPECT_LE(d, brute + 1e-12);
    EXPECT_NEAR(d, brute, 2e-2);
  }
}

TEST(SegmentDistance, ParallelSegmentsGiveTheirSeparation) {
  const double d =
      SegmentSegmentDistance({0, 0, 0}, {1, 0, 0}, {0.5, 0.3, 0}, {2, 0.3, 0}, nullptr, nullptr);
  EXPECT_NEAR(d, 0.3, 1e-12);
}

TEST(WrapAngle, MapsIntoHalfOpenInterval) {
  EXPECT_NEAR(WrapAngle(std::numbers::pi), std::numbers::pi, 1e-15);
  EXPECT_NEAR(WrapAngle(-std::numbers::pi), std::numbers::pi, 1e-15);
  EXPECT_NEAR(WrapAngle(3 * std::numbers::pi / 2), -std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(WrapAngle(0.25), 0.25, 1e-15);
}

}  // namespace
}  // namespace cropsim
