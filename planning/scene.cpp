#include "planning/scene.h"

#include <cmath>
#include <sstream>

#include "core/error.h"

namespace cropsim::planning {

Eigen::Vector3d CylinderObstacle::AxisPointAtHeight(double z) const {
  return p_BA + direction * ((z - p_BA.z()) / direction.z());
}

double CylinderObstacle::AxisDistance(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - p_BA;
  return (d - direction * d.dot(direction)).norm();
}

PlanarBounds PlanningScene::EffectiveBounds() const {
  if (bounds.radius_m > 0) return bounds;
  PlanarBounds b;
  b.center = StemCenter().head<2>();
  b.radius_m =
      std::max((w_start.head<2>() - b.center).norm(), (fruit.p_BC.head<2>() - b.center).norm()) +
      0.25;
  return b;
}

namespace {

std::string V3(const Eigen::Vector3d& v) {
  std::ostringstream out;
  out << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return out.str();
}

std::string CheckCylinder(const CylinderObstacle& c, const std::string& name) {
  std::ostringstream out;
  if (!c.p_BA.allFinite() || !c.direction.allFinite() || !std::isfinite(c.radius_m))
    out << name << ": point " << V3(c.p_BA) << ", direction " << V3(c.direction) << ", radius "
        << c.radius_m << " must be finite";
  else if (c.radius_m <= 0)
    out << name << ": radius " << c.radius_m << " m; expected > 0";
  else if (std::abs(c.direction.norm() - 1) > 1e-9)
    out << name << ": direction " << V3(c.direction) << " is not a unit vector";
  else if (std::abs(c.direction.z()) < 0.2)
    out << name << ": direction " << V3(c.direction)
        << " is within 12 degrees of horizontal; stems must cross the fruit's height";
  return out.str();
}

std::string CheckSphere(const SphereObstacle& s, const std::string& name) {
  std::ostringstream out;
  if (!s.p_BC.allFinite() || !std::isfinite(s.radius_m))
    out << name << ": centre " << V3(s.p_BC) << ", radius " << s.radius_m << " must be finite";
  else if (s.radius_m <= 0)
    out << name << ": radius " << s.radius_m << " m; expected > 0";
  return out.str();
}

}  // namespace

std::string ValidatePlanningScene(const PlanningScene& scene) {
  std::ostringstream out;
  if (!scene.w_start.allFinite()) return "tcp_start is not finite (NaN or inf)";
  for (const auto& msg : {CheckSphere(scene.fruit, "fruit"), CheckCylinder(scene.stem, "stem")})
    if (!msg.empty()) return msg;
  for (size_t i = 0; i < scene.other_stems.size(); ++i) {
    const auto m = CheckCylinder(scene.other_stems[i], "other_stems[" + std::to_string(i) + "]");
    if (!m.empty()) return m;
  }
  for (size_t i = 0; i < scene.other_fruits.size(); ++i) {
    const auto m = CheckSphere(scene.other_fruits[i], "other_fruits[" + std::to_string(i) + "]");
    if (!m.empty()) return m;
  }
  if (!scene.bounds.center.allFinite() || !std::isfinite(scene.bounds.radius_m) ||
      scene.bounds.radius_m < 0)
    return "bounds: radius " + std::to_string(scene.bounds.radius_m) +
           " must be finite and >= 0 (0: derived)";
  const Eigen::Vector3d goal = scene.fruit.p_BC;
  const Eigen::Vector3d start = scene.w_start.head<3>();
  const double goal_axis = scene.stem.AxisDistance(goal);
  if (goal_axis <= scene.stem.radius_m) {
    out << "the goal (fruit centre " << V3(goal) << ") is inside the stem: " << goal_axis
        << " m from its axis, stem radius " << scene.stem.radius_m << " m";
    return out.str();
  }
  const double start_axis = scene.stem.AxisDistance(start);
  if (start_axis <= scene.stem.radius_m) {
    out << "the start (TCP " << V3(start) << ") is inside the stem: " << start_axis
        << " m from its axis, stem radius " << scene.stem.radius_m << " m";
    return out.str();
  }
  for (size_t i = 0; i < scene.other_stems.size(); ++i) {
    const double d = scene.other_stems[i].AxisDistance(start);
    if (d <= scene.other_stems[i].radius_m) {
      out << "the start (TCP " << V3(start) << ") is inside obstacle other_stems[" << i
          << "]: " << d << " m from its axis, radius " << scene.other_stems[i].radius_m << " m";
      return out.str();
    }
  }
  for (size_t i = 0; i < scene.other_fruits.size(); ++i) {
    const double d = (scene.other_fruits[i].p_BC - start).norm();
    if (d <= scene.other_fruits[i].radius_m) {
      out << "the start (TCP " << V3(start) << ") is inside obstacle other_fruits[" << i
          << "]: " << d << " m from its centre, radius " << scene.other_fruits[i].radius_m << " m";
      return out.str();
    }
  }
  const PlanarBounds b = scene.EffectiveBounds();
  for (const auto& [name, p] : {std::pair{"start", start}, std::pair{"goal", goal}}) {
    const double d = (p.head<2>() - b.center).norm();
    if (d >= b.radius_m) {
      out << "the " << name << " " << V3(p) << " is outside the bounds (centre (" << b.center.x()
          << ", " << b.center.y() << "), radius " << b.radius_m << " m)";
      return out.str();
    }
  }
  return "";
}

namespace {

Eigen::Vector3d ReadVec3(YamlMap& m, const std::string& key, bool required) {
  if (required && !m.Has(key)) m.Fail(key, "is required (a list of 3 numbers)");
  std::vector<double> v;
  m.ReadVector(key, &v, 3);
  if (v.empty()) return Eigen::Vector3d::Zero();
  return {v[0], v[1], v[2]};
}

SphereObstacle ReadSphere(YamlMap m) {
  SphereObstacle s;
  s.p_BC = ReadVec3(m, "center_m", true);
  if (!m.Has("radius_m")) m.Fail("radius_m", "is required [m]");
  m.Read("radius_m", &s.radius_m, 1e-6, 10);
  m.Finish();
  return s;
}

CylinderObstacle ReadCylinder(YamlMap m) {
  CylinderObstacle c;
  c.p_BA = ReadVec3(m, "point_m", true);
  if (m.Has("direction")) {
    const Eigen::Vector3d d = ReadVec3(m, "direction", true);
    if (d.norm() < 1e-9) m.Fail("direction", "must not be the zero vector");
    if (std::abs(d.normalized().z()) < 0.2)
      m.Fail("direction",
             "is within 12 degrees of horizontal; a stem must cross the fruit's height");
    c.direction = d.normalized();
  }
  if (!m.Has("radius_m")) m.Fail("radius_m", "is required [m]");
  m.Read("radius_m", &c.radius_m, 1e-6, 1);
  m.Finish();
  return c;
}

}  // namespace

PlanningScene LoadPlanningScene(YamlMap& map) {
  PlanningScene s;
  if (!map.Has("tcp_start")) map.Fail("tcp_start", "is required: [x, y, z, alpha, beta, gamma]");
  std::vector<double> w;
  map.ReadVector("tcp_start", &w, 6);
  s.w_start = Eigen::Map<const Vector6d>(w.data());
  auto fruit = map.Child("fruit");
  if (!fruit) map.Fail("fruit", "is required: {center_m: [x, y, z], radius_m: r}");
  s.fruit = ReadSphere(*fruit);
  auto stem = map.Child("stem");
  if (!stem)
    map.Fail("stem", "is required: {point_m: [x, y, z], direction: [dx, dy, dz], radius_m: r}");
  s.stem = ReadCylinder(*stem);
  for (auto& c : map.ChildList("other_stems")) s.other_stems.push_back(ReadCylinder(c));
  for (auto& c : map.ChildList("other_fruits")) s.other_fruits.push_back(ReadSphere(c));
  if (auto b = map.Child("bounds")) {
    std::vector<double> c;
    if (!b->Has("center_m")) b->Fail("center_m", "is required: [x, y]");
    b->ReadVector("center_m", &c, 2);
    s.bounds.center = {c[0], c[1]};
    if (!b->Has("radius_m")) b->Fail("radius_m", "is required [m]");
    b->Read("radius_m", &s.bounds.radius_m, 1e-3, 100);
    b->Finish();
  }
  const std::string why = ValidatePlanningScene(s);
  if (!why.empty()) throw InputError(map.file() + ": inconsistent scene: " + why);
  return s;
}

PlanningScene LoadPlanningSceneFile(const std::string& file) {
  YamlMap map = YamlMap::LoadFile(file);
  PlanningScene s = LoadPlanningScene(map);
  map.Finish();
  return s;
}

}  // namespace cropsim::planning
