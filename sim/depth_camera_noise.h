#pragma once
/// The depth camera's noise pass (private to sim/depth_camera*): noisy depth from the
/// noise-free depth and incidence of a whole frame, row by row in batches (see
/// depth_camera_rng.h for the draws and sim/depth_camera.h for the models).
#include <cstdint>
#include <vector>

#include "core/depth_frame.h"

namespace cropsim::sim {

struct NoiseParams;

/// Scratch reused across rows and frames (DepthCamera keeps it).
struct NoiseScratch {
  std::vector<float>* floats;
  std::vector<uint64_t>* bits;
  std::vector<int>* ints;
};

/// depth[k] for every pixel of the frame: `t` the noise-free depth along the axis (+∞ where
/// nothing was hit), `cos` the cosine of the incidence angle, `key` the frame's noise key.
void AddDepthNoise(const NoiseParams& noise, const CameraIntrinsics& K, const double* t,
                   const float* cos, uint64_t key, float* depth, NoiseScratch scratch);

}  // namespace cropsim::sim
