#pragma once
/// The procedural greenhouse: a crop configuration and a seed → the ground-truth SceneSpec.
/// Every dimension is drawn from the seeded stream DeriveSeed(seed, "crop", plant index), so
/// adding a plant does not change the ones before it.
#include <Eigen/Geometry>
#include <cstdint>

#include "core/scenario.h"
#include "core/scene.h"

namespace cropsim::sim {

/// Plants stand in a row along y at x = crop.row_x_m, centred on y = 0; X_WB is the robot base.
/// A plant of crop.stems_per_plant = 2 adds two PlantSpecs (stems) with the same `root`.
SceneSpec GenerateGreenhouse(const CropConfig& crop, const Eigen::Isometry3d& X_WB, uint64_t seed);

/// Robot base pose in W from the scenario (base_xy_m, base_yaw_rad; the base stands on the ground).
Eigen::Isometry3d RobotBasePose(const RobotConfig& robot);

}  // namespace cropsim::sim
