// The AVX2 kernels of sim/stereo_kernels.h: the scalar references' arithmetic on four doubles
// or eight floats at a time, the same IEEE operations in the same order (no FMA: the target is
// "avx2" only, so nothing can be contracted), hence the same results bit for bit. As in
// sim/sgbm_avx2.cpp the functions carry the target instead of the file's flags, so no inline
// library template is emitted here with AVX2 for code that runs on any CPU.
#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "sim/stereo_kernels.h"

namespace cropsim::sim::stereo_kernels {
namespace {

// Everything from here to the pop runs only where CpuHasAvx2(); no library template is
// instantiated inside (std::min and the like are spelt out).
#pragma GCC push_options
#pragma GCC target("avx2")

inline int MinInt(int a, int b) { return a < b ? a : b; }
inline int MaxInt(int a, int b) { return a > b ? a : b; }

/// SplatAvx2 on a depth_out already +∞; lo_x, hi_x: (u ∓ 0.5 − cx) per column of K.
void SplatRows(const CameraIntrinsics& K, const CameraIntrinsics& C, const double o[3],
               const float* depth_left, const double* lo_x, const double* hi_x, float* depth_out) {
  const size_t n_out = static_cast<size_t>(C.width) * C.height;
  const float inf = std::numeric_limits<float>::infinity();
  const int W = K.width;
  const __m256d kfx = _mm256_set1_pd(K.fx), kfy = _mm256_set1_pd(K.fy);
  const __m256d cfx = _mm256_set1_pd(C.fx), cfy = _mm256_set1_pd(C.fy);
  const __m256d ccx = _mm256_set1_pd(C.cx), ccy = _mm256_set1_pd(C.cy);
  const __m256d ox = _mm256_set1_pd(o[0]), oy = _mm256_set1_pd(o[1]), oz = _mm256_set1_pd(o[2]);
  const __m256d near = _mm256_set1_pd(C.near_m), far = _mm256_set1_pd(C.far_m);
  const __m256d quarter = _mm256_set1_pd(0.25), zero = _mm256_setzero_pd();
  const __m128i izero = _mm_setzero_si128();
  const __m128i cw = _mm_set1_epi32(C.width), ch = _mm_set1_epi32(C.height);
  alignas(16) int u0s[4], u1s[4], v0s[4], v1s[4];
  alignas(16) float zfs[4];
  auto splat = [&](int u0, int u1, int v0, int v1, float zf) {
    for (int j = v0; j < v1; ++j)
      for (int i = u0; i < u1; ++i) {
        float& out = depth_out[static_cast<size_t>(j) * C.width + i];
        out = zf < out ? zf : out;  // std::min(out, zf)
      }
  };
  for (int v = 0; v < K.height; ++v) {
    const float* row = depth_left + static_cast<size_t>(v) * W;
    const __m256d lo_y = _mm256_set1_pd(v - 0.5 - K.cy), hi_y = _mm256_set1_pd(v + 0.5 - K.cy);
    int u = 0;
    for (; u + 4 <= W; u += 4) {
      const __m256d z = _mm256_cvtps_pd(_mm_loadu_ps(row + u));
      const __m256d zc = _mm256_add_pd(z, oz);
      // z > 0 (not NaN), near < zc ≤ far: the scalar loop's tests (zc is no NaN where z > 0).
      const __m256d keep = _mm256_and_pd(
          _mm256_cmp_pd(z, zero, _CMP_GT_OQ),
          _mm256_and_pd(_mm256_cmp_pd(zc, near, _CMP_GT_OQ), _mm256_cmp_pd(zc, far, _CMP_LE_OQ)));
      const int mask = _mm256_movemask_pd(keep);
      if (!mask) continue;
      const __m256d ax = _mm256_div_pd(z, kfx), ay = _mm256_div_pd(z, kfy);
      auto project = [&](__m256d a, __m256d off, __m256d f, __m256d o_, __m256d c) {
        return _mm256_add_pd(
            _mm256_div_pd(_mm256_mul_pd(f, _mm256_add_pd(_mm256_mul_pd(off, a), o_)), zc), c);
      };
      const __m256d ulo = project(ax, _mm256_loadu_pd(lo_x + u), cfx, ox, ccx);
      const __m256d uhi = project(ax, _mm256_loadu_pd(hi_x + u), cfx, ox, ccx);
      const __m256d vlo = project(ay, lo_y, cfy, oy, ccy);
      const __m256d vhi = project(ay, hi_y, cfy, oy, ccy);
      // ceil, then truncation to int32 (out of range: INT_MIN, as cvttsd2si gives the scalar).
      auto up = [](__m256d x) { return _mm256_cvttpd_epi32(_mm256_ceil_pd(x)); };
      _mm_store_si128(reinterpret_cast<__m128i*>(u0s),
                      _mm_max_epi32(izero, up(_mm256_sub_pd(ulo, quarter))));
      _mm_store_si128(reinterpret_cast<__m128i*>(u1s),
                      _mm_min_epi32(cw, up(_mm256_add_pd(uhi, quarter))));
      _mm_store_si128(reinterpret_cast<__m128i*>(v0s),
                      _mm_max_epi32(izero, up(_mm256_sub_pd(vlo, quarter))));
      _mm_store_si128(reinterpret_cast<__m128i*>(v1s),
                      _mm_min_epi32(ch, up(_mm256_add_pd(vhi, quarter))));
      _mm_store_ps(zfs, _mm256_cvtpd_ps(zc));
      for (int l = 0; l < 4; ++l)
        if (mask & (1 << l)) splat(u0s[l], u1s[l], v0s[l], v1s[l], zfs[l]);
    }
    for (; u < W; ++u) {  // the row's last columns, as the scalar reference does them
      const float z = row[u];
      if (!(z > 0)) continue;
      const double zc = z + o[2];
      if (zc <= C.near_m || zc > C.far_m) continue;
      const double ax = z / K.fx, ay = z / K.fy;
      const double ulo = C.fx * ((u - 0.5 - K.cx) * ax + o[0]) / zc + C.cx;
      const double uhi = C.fx * ((u + 0.5 - K.cx) * ax + o[0]) / zc + C.cx;
      const double vlo = C.fy * ((v - 0.5 - K.cy) * ay + o[1]) / zc + C.cy;
      const double vhi = C.fy * ((v + 0.5 - K.cy) * ay + o[1]) / zc + C.cy;
      splat(MaxInt(0, static_cast<int>(std::ceil(ulo - 0.25))),
            MinInt(C.width, static_cast<int>(std::ceil(uhi + 0.25))),
            MaxInt(0, static_cast<int>(std::ceil(vlo - 0.25))),
            MinInt(C.height, static_cast<int>(std::ceil(vhi + 0.25))), static_cast<float>(zc));
    }
  }
  // +∞ (no footprint) to NaN, eight at a time.
  const __m256 vinf = _mm256_set1_ps(inf),
               vnan = _mm256_set1_ps(std::numeric_limits<float>::quiet_NaN());
  size_t k = 0;
  for (; k + 8 <= n_out; k += 8) {
    const __m256 x = _mm256_loadu_ps(depth_out + k);
    _mm256_storeu_ps(depth_out + k, _mm256_blendv_ps(x, vnan, _mm256_cmp_ps(x, vinf, _CMP_EQ_OQ)));
  }
  for (; k < n_out; ++k)
    if (depth_out[k] == inf) depth_out[k] = std::numeric_limits<float>::quiet_NaN();
}

#pragma GCC pop_options

}  // namespace

void SplatAvx2(const CameraIntrinsics& K, const CameraIntrinsics& C, const Eigen::Vector3d& o,
               const float* depth_left, float* depth_out) {
  std::fill(depth_out, depth_out + static_cast<size_t>(C.width) * C.height,
            std::numeric_limits<float>::infinity());
  // (u ∓ 0.5 − cx) per column, as the scalar loop forms them from the integer u.
  thread_local std::vector<double> lo_x, hi_x;
  lo_x.resize(K.width), hi_x.resize(K.width);
  for (int u = 0; u < K.width; ++u) lo_x[u] = u - 0.5 - K.cx, hi_x[u] = u + 0.5 - K.cx;
  const double o_xyz[3] = {o.x(), o.y(), o.z()};
  SplatRows(K, C, o_xyz, depth_left, lo_x.data(), hi_x.data(), depth_out);
}

}  // namespace cropsim::sim::stereo_kernels
