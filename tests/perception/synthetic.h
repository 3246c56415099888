#pragma once
/// Test frames by analytic ray casting (independent of sim::DepthCamera): spheres,
/// ellipsoids, finite cylinders, boxes, leaf blades and the ground of a RenderGeometry, with
/// labels, Lambert-shaded sRGB colour and optional D435-like Gaussian depth noise
/// σ = z² · 0.08 / (f · 0.05).
#include <Eigen/Geometry>
#include <cstdint>

#include "core/depth_frame.h"
#include "core/render_geometry.h"

namespace cropsim::testing {

struct SyntheticOptions {
  bool d435_noise = false;
  uint64_t seed = 1;
};

DepthFrame RenderSynthetic(const RenderGeometry& geometry, const CameraIntrinsics& K,
                           const Eigen::Isometry3d& X_WC, const SyntheticOptions& options = {});

/// A camera at p_W looking at target_W, image "up" as close to +z as possible.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& p_W, const Eigen::Vector3d& target_W);

/// Primitives with the usual materials: a green stem (cylinder along z through base..top),
/// a red fruit (ellipsoid or sphere), a green leaf blade.
RenderPrimitive StemPrimitive(const Eigen::Vector3d& bottom, const Eigen::Vector3d& top,
                              double radius_m, int plant, int index = 0);
RenderPrimitive FruitPrimitive(const Eigen::Vector3d& center, double radius_m, double half_length_m,
                               int plant, int index = 0);
RenderPrimitive LeafPrimitive(const Eigen::Isometry3d& X_WP, double length_m, double width_m,
                              int plant, int index = 0);

}  // namespace cropsim::testing
