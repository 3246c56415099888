#pragma once
/// sim::stereo_kernels: the stereo camera's per-pixel phases after the matching, each as a
/// scalar reference and an AVX2 kernel that gives the same floats bit for bit (same operations
/// in the same order, no fused multiply-add; tests/sim/stereo_kernels_test.cpp compares them).
/// StereoCamera runs the AVX2 kernel where the CPU has it (CpuHasAvx2()).
#include <Eigen/Core>
#include <cstdint>

#include "core/depth_frame.h"
#include "sim/depth_camera.h"

namespace cropsim::sim::stereo_kernels {

/// Registration: each left pixel's footprint (u ± 0.5, v ± 0.5 at its depth z in L, with a
/// quarter pixel of overlap) projected into the colour camera C, whose centre sits at −p_CL
/// from L, and z-buffered; depth_out (C's size) is z in C, NaN where no footprint lands.
/// depth_left: K's size, NaN (or ≤ 0) where none.
void SplatScalar(const CameraIntrinsics& K, const CameraIntrinsics& C,
                 const Eigen::Vector3d& p_CL_m, const float* depth_left, float* depth_out);
/// The same; requires CpuHasAvx2().
void SplatAvx2(const CameraIntrinsics& K, const CameraIntrinsics& C, const Eigen::Vector3d& p_CL_m,
               const float* depth_left, float* depth_out);

/// A surface's light response, per primitive: the albedo (active: at 850 nm; passive: the
/// colour's luminance), the texture's amplitude (≤ 0: untextured), its lattice's inverse
/// spacing [1/m] and the seed's whole-step offsets, the shiny skin's highlight (passive).
struct LightMaterial {
  float albedo = 0, amplitude = 0, inv_scale = 0, offset[3] = {0, 0, 0}, specular = 0, pad = 0;
};

/// The light of one image (StereoCamera's Shade, docs/sensors.md step 2) in units of the
/// projector's (or flash's) level at 1 m.
struct LightSetup {
  bool active = true;  // dots from the projector; false: the flash at the camera
  float projector = 1, flash = 0, ambient = 0;
  float p_PX[3] = {0, 0, 0};   // this camera's centre from the projector [m] (active)
  float sun_X[3] = {0, 0, 1};  // the sun's direction in this camera's frame
  // The projector's dot raster over its normalised image plane: value(u, v) at
  // u = x/z · scale + cx, v = y/z · scale + cy, bilinear, 0 outside (active).
  const float* dots = nullptr;
  int dots_width = 0, dots_height = 0;
  float dots_scale = 0, dots_cx = 0, dots_cy = 0;
  const float* lattice = nullptr;  // the surface texture's 16³ values
  // Indexed by primitive + 2: [0] the ground, [1] unused (nothing hit), then the primitives.
  const LightMaterial* materials = nullptr;
};

/// The light of one row of W pixels whose surfaces start at index k0 of `q`, the pixels' ray
/// slopes xs[u] = x/z and y = y/z, into out[0 … W).
void LightRowScalar(const LightSetup& L, const DepthCamera::Surfaces& q, size_t k0, int W,
                    const float* xs, float y, float* out);
/// The same; requires CpuHasAvx2().
void LightRowAvx2(const LightSetup& L, const DepthCamera::Surfaces& q, size_t k0, int W,
                  const float* xs, float y, float* out);

}  // namespace cropsim::sim::stereo_kernels
