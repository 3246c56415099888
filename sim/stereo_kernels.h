#pragma once
/// sim::stereo_kernels: the stereo camera's per-pixel phases after the matching, each as a
/// scalar reference and an AVX2 kernel that gives the same floats bit for bit (same operations
/// in the same order, no fused multiply-add; tests/sim/stereo_kernels_test.cpp compares them).
/// StereoCamera runs the AVX2 kernel where the CPU has it (CpuHasAvx2()).
#include <Eigen/Core>
#include <cstdint>

#include "core/depth_frame.h"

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

}  // namespace cropsim::sim::stereo_kernels
