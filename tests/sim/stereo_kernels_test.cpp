// The stereo camera's AVX2 kernels (sim/stereo_kernels.h) against their scalar references:
// the registration's splat and the light of a row, over varied random inputs (sizes that are
// and are not multiples of the vector width, invalid depths, the sky, mixed and uniform
// surfaces, textured and untextured materials, points off the dot raster). Every float must
// be the reference's bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "sim/sgbm_matcher.h"
#include "sim/stereo_kernels.h"

namespace cropsim::sim {
namespace {

/// Words whose bits differ (NaN compares by its bits, as a hash of the frame would).
size_t BitDifferences(const std::vector<float>& a, const std::vector<float>& b) {
  size_t n = 0;
  for (size_t i = 0; i < a.size(); ++i) n += std::memcmp(&a[i], &b[i], sizeof(float)) != 0;
  return n;
}

TEST(StereoKernels, SplatOnAvx2IsTheScalarSplatBitForBit) {
  if (!CpuHasAvx2()) GTEST_SKIP() << "no AVX2 on this CPU";
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(0, 1);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  struct Case {
    int lw, lh;         // left image
    double f;           // its focal length [px]
    Eigen::Vector3d o;  // p_CL [m]
  };
  for (const Case& c : {Case{598, 426, 502.5, {0.015, 0, 0}}, Case{494, 298, 337, {0.015, 0, 0}},
                        Case{61, 37, 300, {0.02, -0.01, 0.005}}, Case{3, 5, 200, {0, 0, 0}},
                        Case{123, 50, 615, {-0.03, 0.002, -0.004}}}) {
    CameraIntrinsics K;
    K.width = c.lw, K.height = c.lh, K.fx = K.fy = c.f;
    K.cx = 0.37 * c.lw, K.cy = 0.55 * c.lh;
    CameraIntrinsics C;  // the colour camera: 640 × 480, f 615
    C.near_m = 0.1, C.far_m = 3.0;
    std::vector<float> depth(static_cast<size_t>(K.width) * K.height);
    for (float& z : depth) {
      const double r = uni(rng);
      z = r < 0.05   ? nan
          : r < 0.07 ? 0.0f
          : r < 0.08 ? -0.3f
          : r < 0.09 ? inf
          : r < 0.10 ? static_cast<float>(0.05 + 0.1 * uni(rng))  // about the near limit
          : r < 0.12 ? static_cast<float>(2.9 + 0.2 * uni(rng))   // about the far limit
                     : static_cast<float>(0.2 + 1.5 * uni(rng));
    }
    std::vector<float> scalar(static_cast<size_t>(C.width) * C.height), avx2(scalar.size(), 123.0f);
    stereo_kernels::SplatScalar(K, C, c.o, depth.data(), scalar.data());
    stereo_kernels::SplatAvx2(K, C, c.o, depth.data(), avx2.data());
    EXPECT_EQ(BitDifferences(scalar, avx2), 0u) << c.lw << " x " << c.lh;
    size_t landed = 0;
    for (float z : scalar) landed += std::isfinite(z);
    EXPECT_GT(landed, 0u) << "the case splats nothing: it would test nothing";
  }
}

TEST(StereoKernels, LightRowOnAvx2IsTheScalarLightBitForBit) {
  if (!CpuHasAvx2()) GTEST_SKIP() << "no AVX2 on this CPU";
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> uni(0, 1);
  std::vector<float> lattice(16 * 16 * 16);
  for (float& v : lattice) v = 2 * uni(rng) - 1;
  const int dw = 90, dh = 70;
  std::vector<float> dots(static_cast<size_t>(dw) * dh);
  for (float& v : dots) v = 2 * uni(rng);
  constexpr int kPrimitives = 6;
  std::vector<stereo_kernels::LightMaterial> materials(kPrimitives + 2);
  for (size_t i = 0; i < materials.size(); ++i) {
    stereo_kernels::LightMaterial& m = materials[i];
    m.albedo = 0.2f + 0.6f * uni(rng);
    // Untextured (0 and below) and textured materials.
    m.amplitude = i % 3 == 0 ? 0.0f : i % 3 == 1 ? -0.1f + 0.5f * uni(rng) : 0.3f * uni(rng);
    m.inv_scale = 1.0f / (0.002f + 0.01f * uni(rng));
    for (float& o : m.offset) o = static_cast<float>(static_cast<int>(16 * uni(rng)));
    m.specular = 0.5f * uni(rng);
  }
  const float inf = std::numeric_limits<float>::infinity();
  for (bool active : {true, false}) {
    for (int W : {1, 7, 8, 37, 61, 598}) {
      const int H = 5;
      DepthCamera::Surfaces q;
      q.Resize(static_cast<size_t>(W) * H);
      int run = 0, who = 0;
      for (size_t k = 0; k < q.t.size(); ++k) {
        // Runs of one surface (eight pixels alike) and mixed stretches; the ground, the sky.
        if (run-- <= 0) {
          run = uni(rng) < 0.5 ? 1 : static_cast<int>(24 * uni(rng));
          who = static_cast<int>((kPrimitives + 2) * uni(rng)) - 2;
        }
        q.primitive[k] = who;
        const float r = uni(rng);
        q.t[k] = r < 0.03f ? inf : r < 0.05f ? -inf : 0.15f + 2.0f * uni(rng);
        if (r > 0.99f) q.t[k] = std::numeric_limits<float>::quiet_NaN();
        q.cos[k] = uni(rng);
        for (int i = 0; i < 3; ++i) {
          q.n_C[i][k] = 2 * uni(rng) - 1;
          q.q_P[i][k] = 0.4f * uni(rng) - 0.2f;
        }
      }
      stereo_kernels::LightSetup L;
      L.active = active;
      L.projector = 1.0f, L.flash = 0.8f, L.ambient = 0.13f;
      L.p_PX[0] = -0.025f, L.p_PX[1] = 0.001f, L.p_PX[2] = 0.002f;
      L.sun_X[0] = 0.3f, L.sun_X[1] = -0.8f, L.sun_X[2] = 0.52f;
      L.dots = dots.data(), L.dots_width = dw, L.dots_height = dh;
      L.dots_scale = 60.0f, L.dots_cx = 44.5f, L.dots_cy = 34.5f;  // some rays leave the raster
      L.lattice = lattice.data();
      L.materials = materials.data();
      std::vector<float> xs(W);
      for (int u = 0; u < W; ++u) xs[u] = -0.9f + 1.8f * u / std::max(1, W - 1);
      for (int v = 0; v < H; ++v) {
        const float y = -0.7f + 0.35f * v;
        std::vector<float> scalar(W), avx2(W, 123.0f);
        const size_t k0 = static_cast<size_t>(v) * W;
        stereo_kernels::LightRowScalar(L, q, k0, W, xs.data(), y, scalar.data());
        stereo_kernels::LightRowAvx2(L, q, k0, W, xs.data(), y, avx2.data());
        EXPECT_EQ(BitDifferences(scalar, avx2), 0u)
            << (active ? "active" : "passive") << ", W " << W << ", row " << v;
      }
    }
  }
}

}  // namespace
}  // namespace cropsim::sim
