#pragma once
/// Surface texture: smooth value noise in [−1, 1] on a point of a primitive's own frame, so a
/// surface looks the same from every viewpoint (both images of a stereo pair, every view of a
/// trial). A periodic 16³ lattice of fixed random values (period 16 lattice steps, 6.4 cm at
/// the default 4 mm: longer than any part's texture needs), offset per seed, trilinear with a
/// smoothstep; a table, not a hash per corner, because it runs once per pixel and image.
#include <cmath>
#include <cstdint>

#include "core/render_geometry.h"

namespace cropsim::sim {

class SurfaceTexture {
 public:
  SurfaceTexture() {
    uint64_t z = 0x7e97u;
    for (float& v : lattice_) {
      z += 0x9E3779B97F4A7C15ull;
      uint64_t x = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
      v = static_cast<float>((x ^ (x >> 31)) >> 40) * 0x1.0p-23f - 1.0f;
    }
  }
  /// The noise at q [m] for `seed` on a lattice of `scale_m`.
  float operator()(const Eigen::Vector3f& q, float scale_m, uint32_t seed) const {
    const float inv = 1.0f / scale_m;
    // The seed shifts the lattice by a whole number of steps in each axis.
    const float x = q.x() * inv + static_cast<float>(seed & 15u);
    const float y = q.y() * inv + static_cast<float>((seed >> 4) & 15u);
    const float z = q.z() * inv + static_cast<float>((seed >> 8) & 15u);
    const float fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
    const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
    const float tx = Smooth(x - fx), ty = Smooth(y - fy), tz = Smooth(z - fz);
    auto at = [&](int i, int j, int k) {
      return lattice_[((ix + i) & 15) | (((iy + j) & 15) << 4) | (((iz + k) & 15) << 8)];
    };
    auto lerp = [](float a, float b, float t) { return a + t * (b - a); };
    const float x00 = lerp(at(0, 0, 0), at(1, 0, 0), tx), x10 = lerp(at(0, 1, 0), at(1, 1, 0), tx);
    const float x01 = lerp(at(0, 0, 1), at(1, 0, 1), tx), x11 = lerp(at(0, 1, 1), at(1, 1, 1), tx);
    return lerp(lerp(x00, x10, ty), lerp(x01, x11, ty), tz);
  }
  /// The albedo factor of `m` at q: 1 + amplitude · noise (1 for an untextured material).
  float Factor(const Material& m, const Eigen::Vector3f& q) const {
    if (m.texture_amplitude <= 0) return 1.0f;
    return 1.0f + m.texture_amplitude * (*this)(q, m.texture_scale_m, m.texture_seed);
  }
  /// The 16³ lattice, index x | y << 4 | z << 8 (the stereo light's vector kernel reads it).
  const float* lattice() const { return lattice_; }

 private:
  static float Smooth(float t) { return t * t * (3 - 2 * t); }
  float lattice_[16 * 16 * 16];
};

/// The one table (built at start-up, read-only after).
const SurfaceTexture& Texture();

}  // namespace cropsim::sim
