#include "core/robot_model.h"

#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/geometry.h"

namespace cropsim {

const char* JointTypeName(JointType type) {
  switch (type) {
    case JointType::kRevolute:
      return "revolute";
    case JointType::kContinuous:
      return "continuous";
    case JointType::kPrismatic:
      return "prismatic";
  }
  return "?";
}

Eigen::VectorXd RobotModel::LowerLimits() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v[i] = joints[i].lower;
  return v;
}

Eigen::VectorXd RobotModel::UpperLimits() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v[i] = joints[i].upper;
  return v;
}

Eigen::VectorXd RobotModel::VelocityLimits() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v[i] = joints[i].velocity_max;
  return v;
}

Eigen::VectorXd RobotModel::MidConfiguration() const {
  Eigen::VectorXd q(dof());
  for (int i = 0; i < dof(); ++i) {
    const auto& j = joints[i];
    q[i] = std::isfinite(j.lower) && std::isfinite(j.upper) ? 0.5 * (j.lower + j.upper) : 0.0;
  }
  return q;
}

bool RobotModel::WithinLimits(const Eigen::VectorXd& q, double tolerance) const {
  if (q.size() != dof()) return false;
  for (int i = 0; i < dof(); ++i) {
    if (!(q[i] >= joints[i].lower - tolerance && q[i] <= joints[i].upper + tolerance)) return false;
  }
  return true;
}

int RobotModel::FindLink(const std::string& link_name) const {
  for (size_t i = 0; i < links.size(); ++i)
    if (links[i].name == link_name) return static_cast<int>(i);
  return -1;
}

namespace {

Eigen::Isometry3d ToIsometry(const urdf::Pose& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  X.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return X;
}

// Axis-aligned bounds of the vertices of an STL (ASCII or binary) or OBJ file, scaled.
bool MeshBounds(const std::string& path, const Eigen::Vector3d& scale, Eigen::Vector3d* lo,
                Eigen::Vector3d* hi) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::vector<Eigen::Vector3d> vertices;
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  if (ext == ".obj") {
    std::string line;
    while (std::getline(in, line)) {
      if (line.size() > 2 && line[0] == 'v' && line[1] == ' ') {
        std::istringstream s(line.substr(2));
        Eigen::Vector3d v;
        if (s >> v.x() >> v.y() >> v.z()) vertices.push_back(v);
      }
    }
  } else if (ext == ".stl") {
    std::string head(5, '\0');
    in.read(head.data(), 5);
    in.seekg(0);
    bool ascii = head == "solid";
    if (ascii) {
      std::string word;
      while (in >> word) {
        if (word == "vertex") {
          Eigen::Vector3d v;
          if (in >> v.x() >> v.y() >> v.z()) vertices.push_back(v);
        }
      }
      ascii = !vertices.empty();  // some binary files start with "solid" too
      in.clear();
      in.seekg(0);
    }
    if (!ascii) {
      char header[80];
      uint32_t n = 0;
      if (!in.read(header, 80) || !in.read(reinterpret_cast<char*>(&n), 4)) return false;
      for (uint32_t t = 0; t < n; ++t) {
        float f[12];
        uint16_t attr;
        if (!in.read(reinterpret_cast<char*>(f), 48) || !in.read(reinterpret_cast<char*>(&attr), 2))
          return false;
        for (int k = 1; k < 4; ++k) vertices.emplace_back(f[3 * k], f[3 * k + 1], f[3 * k + 2]);
      }
    }
  }
  if (vertices.empty()) return false;
  *lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  *hi = -*lo;
  for (const auto& v : vertices) {
    const Eigen::Vector3d s = v.cwiseProduct(scale);
    *lo = lo->cwiseMin(s);
    *hi = hi->cwiseMax(s);
  }
  return true;
}

// Resolves a URDF mesh file name relative to the URDF's folder ("package://" is not
// resolvable without ROS; the folder-relative part is tried).
std::string ResolveMesh(const std::string& filename, const std::string& urdf_source) {
  std::string f = filename;
  for (const std::string prefix : {"file://", "package://"}) {
    if (f.rfind(prefix, 0) == 0) {
      f = f.substr(prefix.size());
      if (prefix == "package://") {
        const auto slash = f.find('/');
        f = slash == std::string::npos ? f : f.substr(slash + 1);
      }
    }
  }
  if (std::filesystem::path(f).is_absolute()) return f;
  return (std::filesystem::path(urdf_source).parent_path() / f).string();
}

// A capsule bounding a box of half-extents h centred at X_FB: its segment along the box's
// longest axis, its radius the half-diagonal of the cross-section.
CapsuleModel BoundingCapsule(const Eigen::Isometry3d& X_FB, const Eigen::Vector3d& h) {
  int axis = 0;
  h.maxCoeff(&axis);
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  CapsuleModel c;
  c.radius_m = std::hypot(h[u], h[v]);
  Eigen::Vector3d e = Eigen::Vector3d::Zero();
  e[axis] = std::max(h[axis] - c.radius_m, 0.0);
  c.a_F = X_FB * (-e);
  c.b_F = X_FB * e;
  return c;
}

struct Loader {
  const urdf::ModelInterface& urdf;
  std::string source;
  RobotModel model;

  [[noreturn]] void Fail(const std::string& what) const { throw InputError(source + ": " + what); }

  void AddShapes(const urdf::Link& link, int frame, const Eigen::Isometry3d& X_FL) {
    LinkModel lm;
    lm.name = link.name;
    lm.frame = frame;
    lm.X_FL = X_FL;
    if (link.inertial) {
      lm.mass_kg = link.inertial->mass;
      lm.X_LI = ToIsometry(link.inertial->origin);
      const auto& in = *link.inertial;
      lm.inertia_I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    }
    for (const auto& col : link.collision_array) {
      if (!col || !col->geometry) continue;
      const Eigen::Isometry3d X_LS = ToIsometry(col->origin);
      const Eigen::Isometry3d X_FS = X_FL * X_LS;
      LinkModel::Shape shape;
      shape.X_LS = X_LS;
      CapsuleModel cap;
      switch (col->geometry->type) {
        case urdf::Geometry::SPHERE: {
          const double r = static_cast<const urdf::Sphere&>(*col->geometry).radius;
          shape.type = "sphere";
          shape.size = Eigen::Vector3d::Constant(r);
          cap.a_F = cap.b_F = X_FS.translation();
          cap.radius_m = r;
          break;
        }
        case urdf::Geometry::BOX: {
          const auto& d = static_cast<const urdf::Box&>(*col->geometry).dim;
          shape.type = "box";
          shape.size = Eigen::Vector3d(d.x, d.y, d.z);
          cap = BoundingCapsule(X_FS, 0.5 * shape.size);
          break;
        }
        case urdf::Geometry::CYLINDER: {
          const auto& c = static_cast<const urdf::Cylinder&>(*col->geometry);
          shape.type = "cylinder";
          shape.size = Eigen::Vector3d(c.radius, c.radius, c.length);
          // The capsule along the axis with the cylinder's radius and length covers it.
          cap.radius_m = c.radius;
          cap.a_F = X_FS * Eigen::Vector3d(0, 0, -0.5 * c.length);
          cap.b_F = X_FS * Eigen::Vector3d(0, 0, 0.5 * c.length);
          break;
        }
        case urdf::Geometry::MESH: {
          const auto& m = static_cast<const urdf::Mesh&>(*col->geometry);
          const Eigen::Vector3d scale(m.scale.x, m.scale.y, m.scale.z);
          const std::string path = ResolveMesh(m.filename, source);
          Eigen::Vector3d lo, hi;
          Eigen::Isometry3d X_FB = X_FS;
          std::string how = "its bounding capsule";
          if (MeshBounds(path, scale, &lo, &hi)) {
            X_FB.translation() = X_FS * (0.5 * (lo + hi));
          } else if (link.inertial && link.inertial->mass > 0) {
            // Unreadable mesh: the box with the link's mass and principal inertia stands in
            // for it (Ixx = m (b² + c²) / 12, ...), placed at the inertial frame.
            const auto& in = *link.inertial;
            const double k = 6.0 / in.mass;
            const Eigen::Vector3d extents2(k * (in.iyy + in.izz - in.ixx),
                                           k * (in.ixx + in.izz - in.iyy),
                                           k * (in.ixx + in.iyy - in.izz));
            const Eigen::Vector3d half = 0.5 * extents2.cwiseMax(0.0).cwiseSqrt();
            lo = -half;
            hi = half;
            X_FB = X_FL * ToIsometry(in.origin);
            how = "the bounding capsule of its equivalent-inertia box (the mesh '" + path +
                  "' could not be read)";
          } else {
            model.warnings.push_back("link '" + link.name + "': mesh '" + m.filename +
                                     "' could not be read and the link has no inertia to " +
                                     "size a stand-in; its collision shape is skipped");
            continue;
          }
          cap = BoundingCapsule(X_FB, 0.5 * (hi - lo));
          shape.type = "capsule";
          // Store the capsule in the link frame L as a z-aligned shape for the simulator.
          const Eigen::Vector3d a_L = X_FL.inverse() * cap.a_F, b_L = X_FL.inverse() * cap.b_F;
          const Eigen::Vector3d axis = b_L - a_L;
          shape.X_LS.translation() = 0.5 * (a_L + b_L);
          shape.X_LS.linear() = axis.norm() > 1e-12 ? Eigen::Quaterniond::FromTwoVectors(
                                                          Eigen::Vector3d::UnitZ(), axis)
                                                          .toRotationMatrix()
                                                    : Eigen::Matrix3d::Identity();
          shape.size = Eigen::Vector3d(cap.radius_m, cap.radius_m, axis.norm());
          model.warnings.push_back("link '" + link.name + "': mesh '" + m.filename +
                                   "' approximated by " + how + " (radius " +
                                   std::to_string(cap.radius_m) + " m)");
          break;
        }
      }
      cap.frame = frame;
      cap.link = link.name;
      model.capsules.push_back(cap);
      lm.shapes.push_back(shape);
    }
    model.links.push_back(std::move(lm));
  }

  // Adds links fixed (through fixed joints only) to `link`, which sits in `frame` at X_FL.
  void AddFixedChildren(const urdf::Link& link, int frame, const Eigen::Isometry3d& X_FL,
                        const std::set<std::string>& chain_links) {
    for (const auto& child : link.child_links) {
      if (!child || chain_links.count(child->name)) continue;
      const auto& j = child->parent_joint;
      if (!j || j->type != urdf::Joint::FIXED) continue;
      const Eigen::Isometry3d X_FC = X_FL * ToIsometry(j->parent_to_joint_origin_transform);
      AddShapes(*child, frame, X_FC);
      AddFixedChildren(*child, frame, X_FC, chain_links);
    }
  }

  void Build(const std::string& base, const std::string& tip) {
    auto base_link = urdf.getLink(base);
    if (!base_link) Fail("unknown base link '" + base + "'");
    auto tip_link = urdf.getLink(tip);
    if (!tip_link) Fail("unknown tip link '" + tip + "'");
    model.name = urdf.getName();
    model.source = source;
    model.base_link = base;
    model.tip_link = tip;

    // Walk tip → base.
    std::vector<urdf::JointConstSharedPtr> chain;
    std::vector<urdf::LinkConstSharedPtr> chain_links{tip_link};
    for (auto link = tip_link; link->name != base;) {
      auto parent = link->getParent();
      if (!parent || !link->parent_joint)
        Fail("tip link '" + tip + "' is not below base link '" + base + "'");
      chain.push_back(link->parent_joint);
      chain_links.push_back(parent);
      link = parent;
    }
    std::reverse(chain.begin(), chain.end());
    std::reverse(chain_links.begin(), chain_links.end());
    std::set<std::string> chain_names;
    for (const auto& l : chain_links) chain_names.insert(l->name);

    Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();  // accumulated since last joint
    int frame = 0;
    AddShapes(*chain_links[0], 0, Eigen::Isometry3d::Identity());
    AddFixedChildren(*chain_links[0], 0, Eigen::Isometry3d::Identity(), chain_names);
    for (size_t i = 0; i < chain.size(); ++i) {
      const auto& j = *chain[i];
      const Eigen::Isometry3d X_origin = ToIsometry(j.parent_to_joint_origin_transform);
      if (j.type == urdf::Joint::FIXED) {
        X_PJ = X_PJ * X_origin;
        AddShapes(*chain_links[i + 1], frame, X_PJ);
        AddFixedChildren(*chain_links[i + 1], frame, X_PJ, chain_names);
        continue;
      }
      JointModel jm;
      jm.name = j.name;
      jm.child_link = chain_links[i + 1]->name;
      jm.X_PJ = X_PJ * X_origin;
      switch (j.type) {
        case urdf::Joint::REVOLUTE:
          jm.type = JointType::kRevolute;
          break;
        case urdf::Joint::CONTINUOUS:
          jm.type = JointType::kContinuous;
          break;
        case urdf::Joint::PRISMATIC:
          jm.type = JointType::kPrismatic;
          break;
        case urdf::Joint::FLOATING:
          Fail("joint '" + j.name + "' is floating; only revolute, continuous, prismatic and " +
               "fixed joints can be on the chain");
        case urdf::Joint::PLANAR:
          Fail("joint '" + j.name + "' is planar; only revolute, continuous, prismatic and " +
               "fixed joints can be on the chain");
        default:
          Fail("joint '" + j.name + "' has an unknown type");
      }
      Eigen::Vector3d axis(j.axis.x, j.axis.y, j.axis.z);
      if (!(axis.norm() > 1e-9) || !axis.allFinite())
        Fail("joint '" + j.name + "' has a zero or invalid axis");
      jm.axis_J = axis.normalized();
      if (jm.type == JointType::kContinuous) {
        jm.lower = -std::numeric_limits<double>::infinity();
        jm.upper = std::numeric_limits<double>::infinity();
      } else if (j.limits) {
        jm.lower = j.limits->lower;
        jm.upper = j.limits->upper;
        if (!(jm.lower <= jm.upper))
          Fail("joint '" + j.name + "' has lower limit " + std::to_string(jm.lower) +
               " above its upper limit " + std::to_string(jm.upper));
      } else {
        Fail("joint '" + j.name + "' (" + JointTypeName(jm.type) + ") has no <limit>");
      }
      if (j.limits) {
        jm.velocity_max = j.limits->velocity;
        jm.effort_max = j.limits->effort;
      }
      model.joints.push_back(jm);
      ++frame;
      X_PJ = Eigen::Isometry3d::Identity();
      AddShapes(*chain_links[i + 1], frame, X_PJ);
      AddFixedChildren(*chain_links[i + 1], frame, X_PJ, chain_names);
    }
    model.X_NT = X_PJ;
    if (model.joints.empty()) Fail("chain '" + base + "' → '" + tip + "' has no moving joint");
    BuildCollisionPairs();
  }

  void BuildCollisionPairs() {
    std::set<int> geometry_frames;
    for (const auto& c : model.capsules) geometry_frames.insert(c.frame);
    std::vector<int> order(geometry_frames.begin(), geometry_frames.end());
    auto rank = [&](int f) { return std::find(order.begin(), order.end(), f) - order.begin(); };
    RobotData data(model);
    ForwardKinematics(model, model.MidConfiguration(), &data);
    for (size_t a = 0; a < model.capsules.size(); ++a) {
      for (size_t b = a + 1; b < model.capsules.size(); ++b) {
        const auto &ca = model.capsules[a], &cb = model.capsules[b];
        if (std::abs(rank(ca.frame) - rank(cb.frame)) < 2) continue;  // same or neighbours
        // Pairs already touching at the mid configuration touch by design (like MoveIt's
        // "default" disabled pairs): checking them would only report noise.
        const auto& Xa = data.X_BF[ca.frame];
        const auto& Xb = data.X_BF[cb.frame];
        const double d = SegmentSegmentDistance(Xa * ca.a_F, Xa * ca.b_F, Xb * cb.a_F, Xb * cb.b_F,
                                                nullptr, nullptr) -
                         ca.radius_m - cb.radius_m;
        if (d <= 0) continue;
        model.collision_pairs.emplace_back(static_cast<int>(a), static_cast<int>(b));
      }
    }
  }
};

RobotModel LoadFromUrdf(const urdf::ModelInterfaceSharedPtr& urdf, const std::string& source,
                        const std::string& base, const std::string& tip) {
  if (!urdf) throw InputError(source + ": not a valid URDF (urdfdom could not parse it)");
  Loader loader{*urdf, source, {}};
  loader.Build(base, tip);
  return std::move(loader.model);
}

}  // namespace

RobotModel LoadRobotModel(const std::string& urdf_file, const std::string& base_link,
                          const std::string& tip_link) {
  std::ifstream in(urdf_file);
  if (!std::filesystem::is_regular_file(urdf_file) || !in)
    throw InputError(urdf_file + ": no such URDF file");
  std::stringstream text;
  text << in.rdbuf();
  return LoadRobotModelFromString(text.str(), urdf_file, base_link, tip_link);
}

RobotModel LoadRobotModelFromString(const std::string& urdf_xml, const std::string& source_name,
                                    const std::string& base_link, const std::string& tip_link) {
  if (urdf_xml.find_first_not_of(" \t\r\n") == std::string::npos)
    throw InputError(source_name + ": the URDF is empty");
  return LoadFromUrdf(urdf::parseURDF(urdf_xml), source_name, base_link, tip_link);
}

RobotModel BuiltInArm() {
  static const RobotModel model = LoadRobotModelFromString(BuiltInArmUrdf(), "<built-in crops9>",
                                                           kBuiltInBaseLink, kBuiltInTipLink);
  return model;
}

RobotData::RobotData(const RobotModel& model)
    : X_BF(model.dof() + 1, Eigen::Isometry3d::Identity()), J(6, model.dof()) {
  J.setZero();
}

namespace {
inline void JointMotion(const JointModel& j, double q, Eigen::Isometry3d* X_JF) {
  if (j.type == JointType::kPrismatic) {
    X_JF->linear().setIdentity();
    X_JF->translation() = j.axis_J * q;
  } else {
    X_JF->linear() = Eigen::AngleAxisd(q, j.axis_J).toRotationMatrix();
    X_JF->translation().setZero();
  }
}
}  // namespace

void ForwardKinematics(const RobotModel& model, const Eigen::VectorXd& q, RobotData* data) {
  CROPSIM_CHECK(q.size() == model.dof(),
                "q has " << q.size() << " entries, the model " << model.dof());
  // X_BF[k+1] = X_BF[k] X_PJ X_JF on the 3×3 and 3×1 blocks: Eigen's Isometry product is an
  // out-of-line call per factor, which dominated this loop.
  Eigen::Isometry3d X_JF = Eigen::Isometry3d::Identity();
  for (int k = 0; k < model.dof(); ++k) {
    const auto& j = model.joints[k];
    JointMotion(j, q[k], &X_JF);
    const Eigen::Isometry3d& X_BP = data->X_BF[k];
    Eigen::Isometry3d& X_BF = data->X_BF[k + 1];
    const Eigen::Matrix3d R_BJ = X_BP.linear() * j.X_PJ.linear();
    const Eigen::Vector3d p_BJ = X_BP.linear() * j.X_PJ.translation() + X_BP.translation();
    X_BF.linear().noalias() = R_BJ * X_JF.linear();
    X_BF.translation().noalias() = R_BJ * X_JF.translation();
    X_BF.translation() += p_BJ;
  }
  const Eigen::Isometry3d& X_BN = data->X_BF[model.dof()];
  data->X_BT.linear().noalias() = X_BN.linear() * model.X_NT.linear();
  data->X_BT.translation().noalias() = X_BN.linear() * model.X_NT.translation();
  data->X_BT.translation() += X_BN.translation();
}

void PointJacobian(const RobotModel& model, const RobotData& data, int frame,
                   const Eigen::Vector3d& p_BQ, Eigen::Matrix<double, 6, Eigen::Dynamic>* J) {
  J->resize(6, model.dof());
  J->setZero();
  for (int k = 0; k < std::min(frame, model.dof()); ++k) {
    const auto& j = model.joints[k];
    // The joint frame after motion shares the axis and origin with the frame before it.
    const Eigen::Isometry3d& X_BF = data.X_BF[k + 1];
    const Eigen::Vector3d z_B = X_BF.linear() * j.axis_J;
    if (j.type == JointType::kPrismatic) {
      J->col(k).head<3>() = z_B;
    } else {
      J->col(k).head<3>() = z_B.cross(p_BQ - X_BF.translation());
      J->col(k).tail<3>() = z_B;
    }
  }
}

void ForwardKinematicsAndJacobian(const RobotModel& model, const Eigen::VectorXd& q,
                                  RobotData* data) {
  ForwardKinematics(model, q, data);
  PointJacobian(model, *data, model.dof(), data->X_BT.translation(), &data->J);
}

Eigen::Isometry3d LinkPose(const RobotModel& model, const RobotData& data,
                           const std::string& link) {
  if (link == model.tip_link) return data.X_BT;
  const int i = model.FindLink(link);
  if (i < 0)
    throw InputError(model.source + ": link '" + link + "' is not on the chain '" +
                     model.base_link + "' → '" + model.tip_link + "' nor fixed to it");
  return data.X_BF[model.links[i].frame] * model.links[i].X_FL;
}

double SelfCollisionDistance(const RobotModel& model, const RobotData& data,
                             std::vector<SelfDistance>* all) {
  double best = std::numeric_limits<double>::infinity();
  if (all) all->clear();
  for (size_t p = 0; p < model.collision_pairs.size(); ++p) {
    const auto& ca = model.capsules[model.collision_pairs[p].first];
    const auto& cb = model.capsules[model.collision_pairs[p].second];
    const auto& Xa = data.X_BF[ca.frame];
    const auto& Xb = data.X_BF[cb.frame];
    SelfDistance sd;
    sd.pair = static_cast<int>(p);
    sd.distance_m = SegmentSegmentDistance(Xa * ca.a_F, Xa * ca.b_F, Xb * cb.a_F, Xb * cb.b_F,
                                           &sd.p_BA, &sd.p_BB) -
                    ca.radius_m - cb.radius_m;
    best = std::min(best, sd.distance_m);
    if (all) all->push_back(sd);
  }
  return best;
}

}  // namespace cropsim
