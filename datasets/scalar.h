#pragma once
/// The scalar types of binary point formats, decoded from raw bytes of either byte order:
/// PLY's property types and PointCloud2's PointField datatypes (1-8, in this order) alike.
#include <cstdint>
#include <cstring>

namespace cropsim::datasets {

enum class ScalarType { kI8, kU8, kI16, kU16, kI32, kU32, kF32, kF64 };

inline int ScalarSize(ScalarType t) {
  switch (t) {
    case ScalarType::kI8:
    case ScalarType::kU8:
      return 1;
    case ScalarType::kI16:
    case ScalarType::kU16:
      return 2;
    case ScalarType::kI32:
    case ScalarType::kU32:
    case ScalarType::kF32:
      return 4;
    case ScalarType::kF64:
      return 8;
  }
  return 1;
}

/// The value at p (ScalarSize(t) bytes, big- or little-endian) as a double.
inline double DecodeScalar(const void* p, ScalarType t, bool big_endian) {
  unsigned char b[8];
  const int n = ScalarSize(t);
  const auto* in = static_cast<const unsigned char*>(p);
  for (int i = 0; i < n; ++i) b[i] = big_endian ? in[n - 1 - i] : in[i];
  auto as = [&b](auto v) {
    std::memcpy(&v, b, sizeof v);
    return static_cast<double>(v);
  };
  switch (t) {
    case ScalarType::kI8:
      return as(int8_t{});
    case ScalarType::kU8:
      return as(uint8_t{});
    case ScalarType::kI16:
      return as(int16_t{});
    case ScalarType::kU16:
      return as(uint16_t{});
    case ScalarType::kI32:
      return as(int32_t{});
    case ScalarType::kU32:
      return as(uint32_t{});
    case ScalarType::kF32:
      return as(float{});
    case ScalarType::kF64:
      return as(double{});
  }
  return 0;
}

}  // namespace cropsim::datasets
