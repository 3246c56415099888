#pragma once
/// The scene description: plain data, no physics. One SceneSpec is the ground truth of a
/// trial (plants with their stems, leaves and fruits, and where the robot stands), in the
/// world frame W: z up, the plant row runs along y, the robot base faces +x towards the row.
/// The simulator builds its Bullet world from it; the oracle reads stems and fruits from it.
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace cropsim {

/// A straight stem piece: a cylinder from p_W_bottom to p_W_top.
struct StemSegment {
  Eigen::Vector3d p_W_bottom = Eigen::Vector3d::Zero();  // [m]
  Eigen::Vector3d p_W_top = Eigen::Vector3d::Zero();     // [m]
  double radius_m = 0.006;
  double mass_kg = 0.01;
};

/// A leaf: a petiole from the stem surface, then a flat blade, one rigid body on a sprung
/// two-axis hinge at the stem.
struct LeafSpec {
  int segment = 0;                                       // stem segment it grows from
  Eigen::Vector3d p_W_attach = Eigen::Vector3d::Zero();  // hinge point on the stem surface [m]
  double azimuth_rad = 0;       // heading of the petiole in the horizontal plane (W)
  double pitch_down_rad = 0.8;  // petiole angle below the horizontal, at spring rest
  double petiole_length_m = 0.05;
  double petiole_radius_m = 0.0015;
  double blade_length_m = 0.16;
  double blade_width_m = 0.072;
  double blade_thickness_m = 0.002;
  double mass_kg = 0.002;              // blade and petiole together
  double stiffness_Nm_per_rad = 0.02;  // hinge spring, each of its bending axes
  double damping_ratio = 0.2;
};

/// A fruit: an ellipsoid (vertical axis = length) hanging on a peduncle from the stem. The
/// peduncle hinge is sprung and can be cut; it breaks above `break_force_N`.
struct FruitSpec {
  int segment = 0;                                       // stem segment it hangs from
  Eigen::Vector3d p_W_center = Eigen::Vector3d::Zero();  // [m]
  Eigen::Vector3d p_W_attach = Eigen::Vector3d::Zero();  // peduncle hinge on the stem surface [m]
  double length_m = 0.10;                                // along z
  double diameter_m = 0.085;                             // horizontal
  double mass_kg = 0.2;
  double peduncle_length_m = 0.045;
  double peduncle_diameter_m = 0.009;
  double stiffness_Nm_per_rad = 2.5;  // peduncle hinge spring
  double damping_ratio = 0.3;
  double break_force_N = 40;  // pull-off force of the peduncle
};

/// One stem (a chain of segments from the ground up, vertical or leaning), trained up a
/// support wire to which it is pinned at some heights, with its leaves and fruits. A plant
/// with two stems (V-system) is two PlantSpecs with the same `root`.
struct PlantSpec {
  Eigen::Vector2d p_W_base = Eigen::Vector2d::Zero();  // stem foot on the ground (x, y) [m]
  int root = 0;  // the plant this stem grows from: the stems of a V-system share it
  std::vector<StemSegment> stem;      // bottom → top
  std::vector<double> wire_pin_z_m;   // heights where the stem is tied [m]
  double wire_stiffness_N_per_m = 0;  // each clip's horizontal spring (0: rigid)
  double wire_damping_ratio = 0.3;
  double stem_stiffness_Nm_per_rad = 10;  // per joint between segments
  double stem_damping_ratio = 0.3;
  std::vector<LeafSpec> leaves;
  std::vector<FruitSpec> fruits;
  double height_m() const { return stem.empty() ? 0.0 : stem.back().p_W_top.z(); }
};

/// Identifies a fruit in a scene.
struct FruitRef {
  int plant = -1;
  int fruit = -1;  // index in PlantSpec::fruits
  bool valid() const { return plant >= 0 && fruit >= 0; }
};

struct SceneSpec {
  std::vector<PlantSpec> plants;
  /// Pose of the robot base B in W.
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  double ground_z_m = 0;
  /// Appearance (colours, textures, ripeness, the sun) is drawn from this per plant and part
  /// by the world's render export; 0: the one fixed look of earlier versions. Not part of the
  /// scene digest: it changes what a camera sees, not the plants.
  uint64_t appearance_seed = 0;

  int FruitCount() const;
  /// The n-th fruit counting plant by plant (the `target.index` numbering); invalid if out of
  /// range.
  FruitRef FruitByIndex(int index) const;
  int IndexOf(const FruitRef& ref) const;
  const FruitSpec& fruit(const FruitRef& ref) const { return plants[ref.plant].fruits[ref.fruit]; }
  /// Point of a plant's stem axis at height z (on the segment polyline; clamped to its ends).
  Eigen::Vector3d StemAxisAt(int plant, double z) const;
};

/// Fruits above a plant's lowest two are unripe (green like the leaves) with this probability:
/// peppers ripen from the bottom up (docs/sensors.md "Appearance").
constexpr double kUnripeFruitProbability = 0.3;
/// The appearance draw of fruit ref's colour, from the scene's appearance seed: its ripeness
/// shade in [0, 1] (0 orange-yellow, 1 red) and whether it is unripe. The world's render export
/// colours the fruit by it, and a harvester's target is a ripe fruit. Seed 0: ripe.
struct FruitRipeness {
  double shade = 1;
  bool unripe = false;
};
FruitRipeness FruitRipenessOf(const SceneSpec& scene, const FruitRef& ref);

/// FNV-1a 64 over every number of the scene (16 hex digits): equal digests, equal plants.
/// Paired cells of an experiment grow plants with the same digest.
std::string SceneDigest(const SceneSpec& scene);

}  // namespace cropsim
