#pragma once
/// Counter-based random draws for the depth camera's per-pixel noise.
///
/// Each frame takes one 64-bit key from the caller's Rng; draw `stream` of pixel k is the
/// splitmix64 output function of position 4k + stream of the key's Weyl sequence, so a pixel's
/// noise depends only on the key and its index (not on the order pixels are visited) and one
/// 64-bit mix gives 64 independent bits. A row's hashes are mixed first (scalar: SSE2 has no
/// 64-bit multiply), then turned into normals in a batch by Box–Muller (r cos θ and r sin θ
/// from 24 bits of radius and 24 of angle: one pair for two neighbouring pixels) with a
/// polynomial log and sine/cosine in plain float arithmetic that the compiler vectorises
/// (four lanes with SSE2; no libm call, no branch, no table). The remaining 16 bits of each
/// pixel's axial draw are its dropout coin.
#include <bit>
#include <cstdint>

namespace cropsim::sim {

/// The draws of one pixel.
enum PixelStream : uint64_t {
  kAxialStream = 0,    // axial normals (bits 0–47, even pixels) and the dropout coin (48–63)
  kLateralStream = 1,  // Kinect v1: lateral jitter along u and v (a pair of normals)
  kEdgeStream = 3,     // mixed pixel: whether (bits 0–23) and the mixing weight (24–47)
};

/// 64 random bits for draw `stream` of pixel `pixel` in the frame keyed `key`.
inline uint64_t PixelBits(uint64_t key, uint64_t pixel, uint64_t stream) {
  uint64_t z = key + (4 * pixel + stream + 1) * 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// Uniform in [0, 1) from 24 bits of `bits` starting at `shift`.
inline float Uniform24(uint64_t bits, int shift) {
  return static_cast<float>(static_cast<int32_t>((bits >> shift) & 0xffffff)) * 0x1.0p-24f;
}

/// The dropout coin: uniform in [0, 1) from the axial draw's top 16 bits.
inline float DropoutCoin(uint64_t axial_bits) {
  return static_cast<float>(static_cast<int32_t>(axial_bits >> 48)) * 0x1.0p-16f;
}

/// Two independent standard normals from bits 0–47 (Box–Muller): r cos θ and r sin θ with
/// r = √(−2 ln u₁), u₁ ∈ (0, 1] from bits 0–23, and θ = φ + qπ/2 uniform on a turn, the
/// quadrant q from bits 46–47 and the phase φ ∈ [−π/4, π/4) from bits 24–45. ln by a
/// polynomial on a mantissa in [√½, √2), sine and cosine by Taylor series to the 9th and 8th
/// power on |φ| ≤ π/4 (< 2e-9); the test holds the results to libm's within 2e-6.
/// |x| ≤ 5.77 (u₁ ≥ 2⁻²⁴): a tail mass of 8e-9 is cut.
struct NormalPair {
  float cos, sin;
};
inline NormalPair NormalsFromBits(uint64_t bits) {
  const int32_t a = static_cast<int32_t>(bits & 0xffffff);
  const int32_t b = static_cast<int32_t>((bits >> 24) & 0x3fffff);
  const int32_t quadrant = static_cast<int32_t>((bits >> 46) & 3);
  // ln u₁ = e ln 2 + ln m, m ∈ [√½, √2) by integer operations on the float's bits.
  const float u1 = static_cast<float>(a + 1) * 0x1.0p-24f;
  const int32_t ib = std::bit_cast<int32_t>(u1);
  int32_t mb = (ib & 0x7fffff) | 0x3f800000;  // m ∈ [1, 2)
  const int32_t halve = mb > 0x3fb504f3;      // m > √2
  mb -= halve << 23;
  const int32_t e = (ib >> 23) - 127 + halve;
  const float m = std::bit_cast<float>(mb);
  // ln(1 + x) = x − x²/2 + x³ P(x), x = m − 1 ∈ [−0.29, 0.41]: Cephes' logf polynomial
  // (Moshier 1984; relative error ~1e-7), no division.
  const float x = m - 1, x2 = x * x;
  float p = 7.0376836292e-2f;
  for (float c : {-1.1514610310e-1f, 1.1676998740e-1f, -1.2420140846e-1f, 1.4249322787e-1f,
                  -1.6668057665e-1f, 2.0000714765e-1f, -2.4999993993e-1f, 3.3333331174e-1f})
    p = p * x + c;  // Horner
  const float ln_m = x - 0.5f * x2 + x * x2 * p;
  const float r = __builtin_sqrtf(-2 * (static_cast<float>(e) * 0.693147180559945f + ln_m));
  const float phi = (static_cast<float>(b) * 0x1.0p-22f - 0.5f) * 1.5707963267948966f;
  const float p2 = phi * phi;
  const float sin_phi =
      phi * (1 + p2 * (-1.f / 6 + p2 * (1.f / 120 + p2 * (-1.f / 5040 + p2 * (1.f / 362880)))));
  const float cos_phi = 1 + p2 * (-0.5f + p2 * (1.f / 24 + p2 * (-1.f / 720 + p2 * (1.f / 40320))));
  // cos θ by quadrant: cos φ, −sin φ, −cos φ, sin φ; sin θ: sin φ, cos φ, −sin φ, −cos φ.
  const int32_t odd = quadrant & 1;
  const float c = odd ? sin_phi : cos_phi, s = odd ? cos_phi : sin_phi;
  const float cos_sign = static_cast<float>(1 - 2 * ((quadrant ^ (quadrant >> 1)) & 1));
  const float sin_sign = static_cast<float>(1 - 2 * (quadrant >> 1));
  return {cos_sign * r * c, sin_sign * r * s};
}

/// n standard normals for n pixels from their draws: pixels 2i and 2i + 1 share the pair of
/// pixel 2i's bits (an odd last one takes its own cosine). A loop the compiler vectorises
/// (where the translation unit allows it: -fno-math-errno -fno-trapping-math, see
/// sim/CMakeLists.txt).
inline void NormalsFromBits(const uint64_t* __restrict bits, float* __restrict out, int n) {
  for (int i = 0; i < n / 2; ++i) {
    const NormalPair pair = NormalsFromBits(bits[2 * i]);
    out[2 * i] = pair.cos;
    out[2 * i + 1] = pair.sin;
  }
  if (n % 2) out[n - 1] = NormalsFromBits(bits[n - 1]).cos;
}

}  // namespace cropsim::sim
