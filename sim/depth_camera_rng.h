#pragma once
/// Counter-based random draws for the depth camera's per-pixel noise.
///
/// Each frame takes one 64-bit key from the caller's Rng; pixel k then draws from its own
/// segment of a splitmix64 stream (positions k·2³² + 1, + 2, ...), so a pixel's noise
/// depends only on the key and its index (not on the order pixels are visited) and costs
/// one 64-bit mix per draw. Normal draws use a 128-layer ziggurat (Marsaglia & Tsang 2000,
/// with the layer and the abscissa taken from disjoint bits of one draw, as Doornik 2005
/// recommends): about one draw and no transcendental function per normal, where Box–Muller
/// needs a log, a sqrt and a cosine.
#include <cmath>
#include <cstdint>

namespace cropsim::sim {

/// The ziggurat's layer edges x_i and their densities f(x_i) = exp(−x_i²/2).
class ZigguratTables {
 public:
  static constexpr int kLayers = 128;
  static constexpr double kR = 3.442619855899;       // start of the tail
  static constexpr double kV = 9.91256303526217e-3;  // area of each layer
  ZigguratTables() {
    const auto f = [](double x) { return std::exp(-0.5 * x * x); };
    x_[0] = kV / f(kR);  // the base layer: a rectangle of area V holding the tail's share
    x_[1] = kR;
    for (int i = 1; i < kLayers - 1; ++i)
      x_[i + 1] = std::sqrt(-2 * std::log(kV / x_[i] + f(x_[i])));
    x_[kLayers] = 0;
    for (int i = 0; i <= kLayers; ++i) fx_[i] = f(x_[i]);
    for (int i = 0; i < kLayers; ++i) ratio_[i] = x_[i + 1] / x_[i];
  }
  double x(int i) const { return x_[i]; }
  double fx(int i) const { return fx_[i]; }
  double ratio(int i) const { return ratio_[i]; }

 private:
  double x_[kLayers + 1];
  double fx_[kLayers + 1];
  double ratio_[kLayers];
};

inline const ZigguratTables& Ziggurat() {
  static const ZigguratTables tables;
  return tables;
}

class PixelRng {
 public:
  PixelRng(uint64_t frame_key, uint64_t pixel) : state_(frame_key + (pixel << 32) * kGamma) {}

  uint64_t NextU64() {
    uint64_t z = (state_ += kGamma);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  double Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }
  /// Uniform in (0, 1].
  double UniformOpenZero() { return (static_cast<double>(NextU64() >> 11) + 1) * 0x1.0p-53; }

  /// Standard normal.
  double Normal() {
    const ZigguratTables& z = Ziggurat();
    for (;;) {
      const uint64_t bits = NextU64();
      const int i = static_cast<int>(bits & (ZigguratTables::kLayers - 1));
      const double u = static_cast<double>(bits >> 11) * 0x1.0p-52 - 1.0;  // [−1, 1)
      if (std::abs(u) < z.ratio(i)) return u * z.x(i);  // inside the layer's core rectangle
      if (i == 0) return Tail(u < 0);
      // The wedge between x_{i+1} and x_i: accept under the density.
      const double x = u * z.x(i);
      const double y = z.fx(i) + Uniform() * (z.fx(i + 1) - z.fx(i));
      if (y < std::exp(-0.5 * x * x)) return x;
    }
  }

 private:
  static constexpr uint64_t kGamma = 0x9E3779B97F4A7C15ull;

  /// |x| > R from the normal's tail (Marsaglia 1964).
  double Tail(bool negative) {
    double x, y;
    do {
      x = std::log(UniformOpenZero()) / ZigguratTables::kR;
      y = std::log(UniformOpenZero());
    } while (-2 * y < x * x);
    return negative ? x - ZigguratTables::kR : ZigguratTables::kR - x;
  }

  uint64_t state_;
};

}  // namespace cropsim::sim
