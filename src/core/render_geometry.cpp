#include "core/render_geometry.h"

#include <algorithm>
#include <cmath>

namespace cropsim {

const char* PartKindName(PartKind kind) {
  switch (kind) {
    case PartKind::kNone:
      return "none";
    case PartKind::kGround:
      return "ground";
    case PartKind::kWire:
      return "wire";
    case PartKind::kStem:
      return "stem";
    case PartKind::kPetiole:
      return "petiole";
    case PartKind::kLeaf:
      return "leaf";
    case PartKind::kPeduncle:
      return "peduncle";
    case PartKind::kFruit:
      return "fruit";
    case PartKind::kArm:
      return "arm";
    case PartKind::kGripper:
      return "gripper";
  }
  return "unknown";
}

uint32_t InstanceLabel::Code() const {
  if (kind == PartKind::kNone) return 0;
  const auto plant_bits = static_cast<uint32_t>(std::clamp(plant + 1, 0, 0xFFF));
  const auto index_bits = static_cast<uint32_t>(std::clamp(index + 1, 0, 0xFFF));
  return (static_cast<uint32_t>(kind) << 24) | (plant_bits << 12) | index_bits;
}

InstanceLabel InstanceLabel::FromCode(uint32_t code) {
  InstanceLabel label;
  if (code == 0) return label;
  label.kind = static_cast<PartKind>(code >> 24);
  label.plant = static_cast<int>((code >> 12) & 0xFFF) - 1;
  label.index = static_cast<int>(code & 0xFFF) - 1;
  return label;
}

double LeafBladeHalfWidthFraction(double t) {
  if (t <= 0 || t >= 1) return 0;
  // A lanceolate outline: sin-shaped, skewed so the widest point is at t = 0.4.
  const double s = t < 0.4 ? 0.5 * t / 0.4 : 0.5 + 0.5 * (t - 0.4) / 0.6;
  return std::sin(M_PI * s);
}

}  // namespace cropsim
