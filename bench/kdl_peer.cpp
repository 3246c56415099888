#include "bench/kdl_peer.h"

#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace cropsim::bench {
namespace {

KDL::Frame ToKdl(const urdf::Pose& p) {
  return KDL::Frame(
      KDL::Rotation::Quaternion(p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w),
      KDL::Vector(p.position.x, p.position.y, p.position.z));
}

Eigen::Isometry3d ToEigen(const KDL::Frame& F) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    X.translation()[r] = F.p(r);
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = F.M(r, c);
  }
  return X;
}

KDL::Frame ToKdl(const Eigen::Isometry3d& X) {
  const auto& R = X.linear();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                  R(2, 1), R(2, 2)),
                    KDL::Vector(X.translation().x(), X.translation().y(), X.translation().z()));
}

}  // namespace

struct KdlPeer::Impl {
  KDL::Chain chain;
  std::vector<std::string> joints;
  std::vector<int> child_segment;  // segment index of each moving joint's child link
  KDL::JntArray q_min, q_max, q_kdl, q_out;
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac;
  std::unique_ptr<KDL::ChainIkSolverVel_pinv> ik_vel;
  std::unique_ptr<KDL::ChainIkSolverPos_NR_JL> ik;
  KDL::Jacobian J;
  KDL::Frame frame;
  std::vector<KDL::Frame> frames;

  void Load(const urdf::ModelInterface& urdf, const std::string& source, const std::string& base,
            const std::string& tip, const KdlIkOptions& options) {
    auto fail = [&](const std::string& what) { throw InputError(source + ": " + what); };
    if (!urdf.getLink(base)) fail("unknown base link '" + base + "'");
    auto link = urdf.getLink(tip);
    if (!link) fail("unknown tip link '" + tip + "'");
    std::vector<urdf::LinkConstSharedPtr> path;  // tip → just below base
    for (; link->name != base; link = link->getParent()) {
      if (!link->getParent() || !link->parent_joint)
        fail("tip link '" + tip + "' is not below base link '" + base + "'");
      path.push_back(link);
    }
    std::reverse(path.begin(), path.end());
    std::vector<double> lo, hi;
    for (const auto& child : path) {
      const urdf::Joint& j = *child->parent_joint;
      const KDL::Frame F = ToKdl(j.parent_to_joint_origin_transform);
      const KDL::Vector axis(j.axis.x, j.axis.y, j.axis.z);
      KDL::Joint kj(j.name, KDL::Joint::None);
      switch (j.type) {
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS:
          // Axis and origin in the parent link frame: the joint rotates the child about it.
          kj = KDL::Joint(j.name, F.p, F.M * axis, KDL::Joint::RotAxis);
          break;
        case urdf::Joint::PRISMATIC:
          kj = KDL::Joint(j.name, F.p, F.M * axis, KDL::Joint::TransAxis);
          break;
        case urdf::Joint::FIXED:
          break;
        default:
          fail("joint '" + j.name + "' is floating or planar; the KDL peer takes revolute, " +
               "continuous, prismatic and fixed joints");
      }
      chain.addSegment(KDL::Segment(child->name, kj, F));
      if (j.type == urdf::Joint::FIXED) continue;
      joints.push_back(j.name);
      child_segment.push_back(static_cast<int>(chain.getNrOfSegments()) - 1);
      const bool bounded = j.type != urdf::Joint::CONTINUOUS && j.limits;
      lo.push_back(bounded ? j.limits->lower : -std::numeric_limits<double>::max());
      hi.push_back(bounded ? j.limits->upper : std::numeric_limits<double>::max());
    }
    const unsigned n = chain.getNrOfJoints();
    q_min.resize(n);
    q_max.resize(n);
    q_kdl.resize(n);
    q_out.resize(n);
    for (unsigned i = 0; i < n; ++i) {
      q_min(i) = lo[i];
      q_max(i) = hi[i];
    }
    J.resize(n);
    frames.resize(chain.getNrOfSegments());
    fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(chain);
    jac = std::make_unique<KDL::ChainJntToJacSolver>(chain);
    ik_vel = std::make_unique<KDL::ChainIkSolverVel_pinv>(chain);
    ik = std::make_unique<KDL::ChainIkSolverPos_NR_JL>(chain, q_min, q_max, *fk, *ik_vel,
                                                       options.max_iterations, options.eps);
  }

  void SetQ(const Eigen::VectorXd& q) {
    if (q.size() != static_cast<int>(joints.size()))
      throw InputError("KDL peer: q has " + std::to_string(q.size()) + " entries, the chain " +
                       std::to_string(joints.size()));
    q_kdl.data = q;
  }
};

KdlPeer::KdlPeer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
KdlPeer::KdlPeer(KdlPeer&&) noexcept = default;
KdlPeer& KdlPeer::operator=(KdlPeer&&) noexcept = default;
KdlPeer::~KdlPeer() = default;

KdlPeer KdlPeer::FromFile(const std::string& urdf_file, const std::string& base_link,
                          const std::string& tip_link, const KdlIkOptions& ik) {
  std::ifstream in(urdf_file);
  if (!std::filesystem::is_regular_file(urdf_file) || !in)
    throw InputError(urdf_file + ": no such URDF file");
  std::stringstream text;
  text << in.rdbuf();
  return FromString(text.str(), urdf_file, base_link, tip_link, ik);
}

KdlPeer KdlPeer::FromString(const std::string& urdf_xml, const std::string& source_name,
                            const std::string& base_link, const std::string& tip_link,
                            const KdlIkOptions& ik) {
  const auto urdf = urdf::parseURDF(urdf_xml);
  if (!urdf) throw InputError(source_name + ": not a valid URDF (urdfdom could not parse it)");
  auto impl = std::make_unique<Impl>();
  impl->Load(*urdf, source_name, base_link, tip_link, ik);
  return KdlPeer(std::move(impl));
}

int KdlPeer::dof() const { return static_cast<int>(impl_->joints.size()); }
const std::vector<std::string>& KdlPeer::joint_names() const { return impl_->joints; }

void KdlPeer::ForwardKinematics(const Eigen::VectorXd& q, std::vector<Eigen::Isometry3d>* X_B_child,
                                Eigen::Isometry3d* X_BT) {
  impl_->SetQ(q);
  impl_->fk->JntToCart(impl_->q_kdl, impl_->frames);
  X_B_child->clear();
  for (int s : impl_->child_segment) X_B_child->push_back(ToEigen(impl_->frames[s]));
  *X_BT = ToEigen(impl_->frames.back());
}

Eigen::Matrix<double, 6, Eigen::Dynamic> KdlPeer::Jacobian(const Eigen::VectorXd& q) {
  impl_->SetQ(q);
  impl_->jac->JntToJac(impl_->q_kdl, impl_->J);
  return impl_->J.data;
}

double KdlPeer::FkAndJacobianChecksum(const Eigen::VectorXd& q) {
  impl_->q_kdl.data = q;
  impl_->fk->JntToCart(impl_->q_kdl, impl_->frame);
  impl_->jac->JntToJac(impl_->q_kdl, impl_->J);
  return impl_->frame.p.x() + impl_->J.data(0, 0);
}

int KdlPeer::SolvePoseIk(const Eigen::VectorXd& q_init, const Eigen::Isometry3d& X_BT_target,
                         Eigen::VectorXd* q_out) {
  impl_->SetQ(q_init);
  const int rc = impl_->ik->CartToJnt(impl_->q_kdl, ToKdl(X_BT_target), impl_->q_out);
  *q_out = impl_->q_out.data;
  return rc;
}

}  // namespace cropsim::bench
