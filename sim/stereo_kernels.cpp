// The scalar references of sim/stereo_kernels.h (what StereoCamera ran before its AVX2
// kernels, and what it runs on a CPU without AVX2).
#include "sim/stereo_kernels.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cropsim::sim::stereo_kernels {

void SplatScalar(const CameraIntrinsics& K, const CameraIntrinsics& C, const Eigen::Vector3d& o,
                 const float* depth_left, float* depth_out) {
  const size_t n_out = static_cast<size_t>(C.width) * C.height;
  std::fill(depth_out, depth_out + n_out, std::numeric_limits<float>::infinity());
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const float z = depth_left[static_cast<size_t>(v) * K.width + u];
      if (!(z > 0)) continue;
      const double zc = z + o.z();
      if (zc <= C.near_m || zc > C.far_m) continue;
      const double ax = z / K.fx, ay = z / K.fy;
      const double ulo = C.fx * ((u - 0.5 - K.cx) * ax + o.x()) / zc + C.cx;
      const double uhi = C.fx * ((u + 0.5 - K.cx) * ax + o.x()) / zc + C.cx;
      const double vlo = C.fy * ((v - 0.5 - K.cy) * ay + o.y()) / zc + C.cy;
      const double vhi = C.fy * ((v + 0.5 - K.cy) * ay + o.y()) / zc + C.cy;
      // A quarter pixel of overlap: neighbours at slightly different depths (noise) would
      // otherwise leave one-pixel cracks between their footprints.
      const int u0 = std::max(0, static_cast<int>(std::ceil(ulo - 0.25)));
      const int u1 = std::min(C.width, static_cast<int>(std::ceil(uhi + 0.25)));
      const int v0 = std::max(0, static_cast<int>(std::ceil(vlo - 0.25)));
      const int v1 = std::min(C.height, static_cast<int>(std::ceil(vhi + 0.25)));
      const float zf = static_cast<float>(zc);
      for (int j = v0; j < v1; ++j)
        for (int i = u0; i < u1; ++i) {
          float& out = depth_out[static_cast<size_t>(j) * C.width + i];
          out = std::min(out, zf);
        }
    }
  }
  for (size_t k = 0; k < n_out; ++k)
    if (std::isinf(depth_out[k])) depth_out[k] = std::numeric_limits<float>::quiet_NaN();
}

}  // namespace cropsim::sim::stereo_kernels
