// The procedural greenhouse (sim/greenhouse.cpp): fruits that start clear of every stem and
// fruit, peduncles of their drawn length hanging the fruit below the node, fruit mass from
// size and a bulk density, and the greenhouse preset's V-system. Checked over many seeds
// against independent samplings of the generated geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "core/scenario.h"
#include "sim/greenhouse.h"

namespace cropsim::sim {
namespace {

constexpr double kPi = std::numbers::pi;

SceneSpec Generate(const std::string& preset, uint64_t seed) {
  return GenerateGreenhouse(CropPreset(preset), Eigen::Isometry3d::Identity(), seed);
}

// Stem radius of plant p at height z (the segment containing z).
double StemRadius(const PlantSpec& p, double z) {
  for (const auto& s : p.stem)
    if (z <= s.p_W_top.z()) return s.radius_m;
  return p.stem.back().radius_m;
}

// Smallest clearance between a fruit's surface and a stem, sampled at 41 heights across the
// fruit (the ellipsoid's horizontal circle at each height against the stem's axis point).
double FruitStemClearance(const SceneSpec& scene, const FruitSpec& f, int plant) {
  const double a = 0.5 * f.diameter_m, c = 0.5 * f.length_m;
  double best = 1e9;
  for (int i = 0; i <= 40; ++i) {
    const double t = -1 + 2.0 * i / 40, z = f.p_W_center.z() + t * c;
    const double ring = a * std::sqrt(std::max(0.0, 1 - t * t));
    const Eigen::Vector3d axis = scene.StemAxisAt(plant, z);
    best = std::min(best, (f.p_W_center.head<2>() - axis.head<2>()).norm() - ring -
                              StemRadius(scene.plants[plant], z));
  }
  return best;
}

// True if some of 400 points on f's surface lie inside g.
bool FruitsOverlap(const FruitSpec& f, const FruitSpec& g) {
  const double a = 0.5 * f.diameter_m, c = 0.5 * f.length_m;
  const double ag = 0.5 * g.diameter_m, cg = 0.5 * g.length_m;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) {
      const double th = kPi * (i + 0.5) / 20, ph = 2 * kPi * j / 20;
      const Eigen::Vector3d p =
          f.p_W_center + Eigen::Vector3d(a * std::sin(th) * std::cos(ph),
                                         a * std::sin(th) * std::sin(ph), c * std::cos(th));
      const Eigen::Vector3d q = p - g.p_W_center;
      if ((q.x() * q.x() + q.y() * q.y()) / (ag * ag) + q.z() * q.z() / (cg * cg) < 1) return true;
    }
  return false;
}

TEST(Greenhouse, GeneratedFruitsNeverStartInsideAStemOrAnotherFruit) {
  for (const std::string preset : {"lab", "greenhouse"}) {
    int fruits = 0;
    double min_clearance = 1e9;
    for (uint64_t seed = 1; seed <= 150; ++seed) {
      const SceneSpec scene = Generate(preset, seed);
      for (size_t p = 0; p < scene.plants.size(); ++p) {
        const auto& fs = scene.plants[p].fruits;
        fruits += static_cast<int>(fs.size());
        for (size_t f = 0; f < fs.size(); ++f) {
          for (size_t q = 0; q < scene.plants.size(); ++q) {
            const double d = FruitStemClearance(scene, fs[f], static_cast<int>(q));
            min_clearance = std::min(min_clearance, d);
            ASSERT_GE(d, 0) << preset << " seed " << seed << " plant " << p << " fruit " << f
                            << " inside stem " << q;
            for (size_t g = 0; g < scene.plants[q].fruits.size(); ++g) {
              if (q == p && g == f) continue;
              ASSERT_FALSE(FruitsOverlap(fs[f], scene.plants[q].fruits[g]))
                  << preset << " seed " << seed << " fruits " << p << "/" << f << " and " << q
                  << "/" << g;
            }
          }
        }
      }
    }
    std::printf("%s: %d fruits over 150 seeds, smallest fruit-stem clearance %.4f m\n",
                preset.c_str(), fruits, min_clearance);
    EXPECT_GE(min_clearance, 0);
  }
}

TEST(Greenhouse, PeduncleHasItsDrawnLengthAndHangsTheFruitBelowItsNode) {
  const CropConfig crop = CropPreset("greenhouse");
  for (uint64_t seed = 1; seed <= 60; ++seed) {
    const SceneSpec scene = Generate("greenhouse", seed);
    for (size_t p = 0; p < scene.plants.size(); ++p)
      for (const FruitSpec& f : scene.plants[p].fruits) {
        const double l = f.peduncle_length_m;
        EXPECT_GE(l, crop.peduncle_length_m.lo);
        EXPECT_LE(l, crop.peduncle_length_m.hi);
        const Eigen::Vector3d top = f.p_W_center + Eigen::Vector3d(0, 0, 0.5 * f.length_m);
        // What the simulator builds: a cylinder from the fruit's top to the node.
        EXPECT_NEAR((f.p_W_attach - top).norm(), l, 1e-9);
        const double drop = std::asin((f.p_W_attach.z() - top.z()) / l) * 180 / kPi;
        EXPECT_GE(drop, crop.peduncle_drop_deg.lo - 1e-6);
        EXPECT_LE(drop, crop.peduncle_drop_deg.hi + 1e-6);
        // The node is on the stem's surface.
        const Eigen::Vector3d axis = scene.StemAxisAt(static_cast<int>(p), f.p_W_attach.z());
        EXPECT_NEAR((f.p_W_attach - axis).head<2>().norm(),
                    StemRadius(scene.plants[p], f.p_W_attach.z()), 1e-9);
      }
  }
}

TEST(Greenhouse, FruitMassFollowsItsSizeAtABulkDensityInTheLiteratureRange) {
  const CropConfig crop = CropPreset("lab");
  double lo = 1e9, hi = 0;
  for (uint64_t seed = 1; seed <= 100; ++seed)
    for (const auto& plant : Generate("lab", seed).plants)
      for (const FruitSpec& f : plant.fruits) {
        const double volume = kPi / 6 * f.length_m * f.diameter_m * f.diameter_m;  // [m³]
        const double rho = f.mass_kg / volume;
        EXPECT_GE(rho, crop.fruit_bulk_density_kg_m3.lo - 1e-9);
        EXPECT_LE(rho, crop.fruit_bulk_density_kg_m3.hi + 1e-9);
        lo = std::min(lo, f.mass_kg);
        hi = std::max(hi, f.mass_kg);
      }
  std::printf("fruit mass %.0f-%.0f g at 400-600 kg/m3\n", 1e3 * lo, 1e3 * hi);
  EXPECT_EQ(crop.fruit_bulk_density_kg_m3.lo, 400);  // 0.4-0.6 g/cm³ of the ellipsoid
  EXPECT_EQ(crop.fruit_bulk_density_kg_m3.hi, 600);
}

TEST(Greenhouse, PresetIsAVSystemWithStrippedLowerLeavesAndClusters) {
  const CropConfig crop = CropPreset("greenhouse");
  int clustered = 0, fruits = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const SceneSpec scene = Generate("greenhouse", seed);
    ASSERT_EQ(scene.plants.size(), static_cast<size_t>(2 * crop.plants));
    for (size_t p = 0; p + 1 < scene.plants.size(); p += 2) {
      const PlantSpec &a = scene.plants[p], &b = scene.plants[p + 1];
      EXPECT_EQ(a.root, b.root);
      // The two stems lean to opposite sides across the row (x) by 6-10°.
      const Eigen::Vector3d da = a.stem.back().p_W_top - a.stem.front().p_W_bottom;
      const Eigen::Vector3d db = b.stem.back().p_W_top - b.stem.front().p_W_bottom;
      EXPECT_LT(da.x(), 0);
      EXPECT_GT(db.x(), 0);
      for (const Eigen::Vector3d& d : {da, db}) {
        const double tilt = std::atan2(std::abs(d.x()), d.z()) * 180 / kPi;
        EXPECT_GE(tilt, crop.stem_tilt_deg.lo - 1e-9);
        EXPECT_LE(tilt, crop.stem_tilt_deg.hi + 1e-9);
      }
      for (const PlantSpec* s : {&a, &b}) {
        for (const LeafSpec& l : s->leaves) EXPECT_GE(l.p_W_attach.z(), crop.leaf_zone_bottom_m);
        for (size_t f = 0; f < s->fruits.size(); ++f) {
          ++fruits;
          for (size_t g = 0; g < s->fruits.size(); ++g)
            if (g != f &&
                std::abs(s->fruits[f].p_W_center.z() - s->fruits[g].p_W_center.z()) < 0.05) {
              ++clustered;
              break;
            }
        }
      }
    }
  }
  std::printf("greenhouse: %d fruits, %d in clusters\n", fruits, clustered);
  EXPECT_GT(clustered, fruits / 5);
}

}  // namespace
}  // namespace cropsim::sim
