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

namespace {

/// SurfaceTexture's value noise (sim/surface_texture.h) on a material's lattice.
float Noise(const float* lattice, const LightMaterial& m, float qx, float qy, float qz) {
  const float x = qx * m.inv_scale + m.offset[0];
  const float y = qy * m.inv_scale + m.offset[1];
  const float z = qz * m.inv_scale + m.offset[2];
  const float fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
  auto smooth = [](float t) { return t * t * (3 - 2 * t); };
  const float tx = smooth(x - fx), ty = smooth(y - fy), tz = smooth(z - fz);
  auto at = [&](int i, int j, int k) {
    return lattice[((ix + i) & 15) | (((iy + j) & 15) << 4) | (((iz + k) & 15) << 8)];
  };
  auto lerp = [](float a, float b, float t) { return a + t * (b - a); };
  const float x00 = lerp(at(0, 0, 0), at(1, 0, 0), tx), x10 = lerp(at(0, 1, 0), at(1, 1, 0), tx);
  const float x01 = lerp(at(0, 0, 1), at(1, 0, 1), tx), x11 = lerp(at(0, 1, 1), at(1, 1, 1), tx);
  return lerp(lerp(x00, x10, ty), lerp(x01, x11, ty), tz);
}

/// DotPattern::At: bilinear at the normalised (x, y), 0 outside the raster.
float Dots(const LightSetup& L, float x, float y) {
  const float u = x * L.dots_scale + L.dots_cx;
  const float v = y * L.dots_scale + L.dots_cy;
  if (!(u >= 0 && v >= 0 && u < L.dots_width - 1 && v < L.dots_height - 1)) return 0;
  const int iu = static_cast<int>(u), iv = static_cast<int>(v);
  const float a = u - static_cast<float>(iu), b = v - static_cast<float>(iv);
  const float* p = &L.dots[static_cast<size_t>(iv) * L.dots_width + iu];
  const int w = L.dots_width;
  return (1 - b) * ((1 - a) * p[0] + a * p[1]) + b * ((1 - a) * p[w] + a * p[w + 1]);
}

/// x^40 by squaring (the flash's highlight).
float Pow40(float x) {
  const float x2 = x * x, x4 = x2 * x2, x8 = x4 * x4, x16 = x8 * x8, x32 = x16 * x16;
  return x32 * x8;
}

}  // namespace

void LightRowScalar(const LightSetup& L, const DepthCamera::Surfaces& q, size_t k0, int W,
                    const float* xs, float y, float* out) {
  for (int u = 0; u < W; ++u) {
    const size_t k = k0 + u;
    const int who = q.primitive[k];
    const float t = q.t[k];
    if (who == -1 || !std::isfinite(t)) {
      out[u] = 0;  // the sky through the roof: no return of the projector's light
      continue;
    }
    const LightMaterial& m = L.materials[who + 2];
    const float px = t * xs[u], py = t * y, pz = t;
    // Sums of three as Eigen's dot and squaredNorm form them: x0 + (x1 + x2).
    const float n_sun =
        q.n_C[0][k] * L.sun_X[0] + (q.n_C[1][k] * L.sun_X[1] + q.n_C[2][k] * L.sun_X[2]);
    const float sunlit = 0.3f + 0.7f * std::max(0.0f, n_sun);
    const float texture = m.amplitude <= 0 ? 1.0f
                                           : 1.0f + m.amplitude * Noise(L.lattice, m, q.q_P[0][k],
                                                                        q.q_P[1][k], q.q_P[2][k]);
    const float cos = q.cos[k];
    if (L.active) {
      const float x = px + L.p_PX[0], yy = py + L.p_PX[1], z = pz + L.p_PX[2];
      const float inv_z = 1.0f / z;
      const float dots = Dots(L, x * inv_z, yy * inv_z);
      out[u] = m.albedo * texture *
               (L.projector / (x * x + (yy * yy + z * z)) * dots * cos + L.ambient * sunlit);
    } else {  // the flash at the camera, daylight, and the flash's highlight on shiny skin
      const float inv_d2 = L.flash / (px * px + (py * py + pz * pz));
      out[u] = m.albedo * texture * (inv_d2 * cos + L.ambient * sunlit) +
               m.specular * inv_d2 * Pow40(cos);
    }
  }
}

}  // namespace cropsim::sim::stereo_kernels
