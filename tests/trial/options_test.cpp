// The simulator's option checks name the bad field and its value.
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/scenario.h"
#include "sim/execution.h"
#include "sim/world.h"
#include "trial/trial.h"

namespace cropsim::sim {
namespace {

TEST(WorldOptions, DefaultsAreValidAndAZeroRateIsNot) {
  std::string why;
  EXPECT_TRUE(WorldOptions{}.IsValid(&why)) << why;
  WorldOptions o;
  o.rate_hz = 0;  // would divide by zero in the step
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "rate_hz = 0; expected (0, 100000] Hz");
  o = WorldOptions{};
  o.motor_kp = 1.5;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "motor_kp = 1.5; expected (0, 1]");
}

TEST(ExecutionOptions, DefaultsAreValidAndANegativeThresholdIsNot) {
  std::string why;
  EXPECT_TRUE(ExecutionOptions{}.IsValid(&why)) << why;
  ExecutionOptions o;
  o.stem_damage_force_N = -1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "stem_damage_force_N = -1; expected > 0 N");
}

TEST(TrialOptions, AVideoOrSnapshotOfAnUnknownFormatIsRefusedBeforeTheTrialRuns) {
  std::string why;
  EXPECT_TRUE(trial::TrialOptions{}.IsValid(&why)) << why;
  trial::TrialOptions o;
  o.video_file = "motion.gif";
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "video_file = 'motion.gif'; expected .mp4, .avi or a folder ending in /");
  o.video_file = "frames/";
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.snapshot_png = "trial.jpg";
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "snapshot_png = 'trial.jpg'; expected a file ending in .png");
  try {
    trial::RunTrialRecord(DefaultScenario(), o);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), ("trial options: " + why).c_str());
  }
}

// The pipeline's options as a trial sets them, which bench perception now uses too: the depth
// noise its checks assume follows the camera's model, the stem radii the crop.
TEST(PerceptionOptions, FollowTheCameraModelAndTheCrop) {
  Scenario greenhouse = DefaultScenario();
  greenhouse.crop = CropPreset("greenhouse");
  for (const Scenario& s : {DefaultScenario(), greenhouse}) {
    EXPECT_EQ(trial::PerceptionOptions(s, "none").depth_sigma_per_m2, 0.0);
    // D435: at least the formula's σ_z = z² σ_sub / (f B), 0.08 px over 447 px × 0.05 m
    // (docs/sensors.md), within 1.5× of it.
    const double d435 = trial::PerceptionOptions(s, "d435").depth_sigma_per_m2;
    EXPECT_GE(d435, 0.08 / (447 * 0.05));
    EXPECT_LE(d435, 1.5 * 0.08 / (447 * 0.05));
    // The CROPS camera's depth is an order noisier (σ_z ~12 mm at 0.5 m).
    const double crops = trial::PerceptionOptions(s, "crops_stereo").depth_sigma_per_m2;
    EXPECT_GT(crops, 5 * d435);
    EXPECT_NEAR(crops * 0.5 * 0.5, 0.012, 0.006);
    // The stem radius range holds every stem of the crop, head to base.
    const perception::PipelineOptions o = trial::PerceptionOptions(s, "d435");
    EXPECT_LE(o.stem_radius_min_m, 0.5 * s.crop.stem_head_diameter_m);
    EXPECT_GE(o.stem_radius_max_m, 0.5 * s.crop.stem_diameter_m.hi);
  }
  EXPECT_THROW(trial::PerceptionOptions(DefaultScenario(), "kinect_v3"), InputError);
}

}  // namespace
}  // namespace cropsim::sim
