#pragma once
/// The peer our kinematics are checked and benchmarked against: an Orocos KDL chain built by
/// hand from the urdfdom model of a URDF (independent of cropsim::RobotModel; no kdl_parser,
/// which drags in ROS). Bench and test only. KDL types stay in the .cpp.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

namespace cropsim::bench {

struct KdlIkOptions {
  unsigned max_iterations = 500;  // ChainIkSolverPos_NR_JL maxiter
  double eps = 1e-6;              // its convergence threshold on each twist component
};

class KdlPeer {
 public:
  /// Throws InputError naming the file on a missing or malformed URDF, unknown links, a tip
  /// not below the base, or a floating/planar joint.
  static KdlPeer FromFile(const std::string& urdf_file, const std::string& base_link,
                          const std::string& tip_link, const KdlIkOptions& ik = {});
  static KdlPeer FromString(const std::string& urdf_xml, const std::string& source_name,
                            const std::string& base_link, const std::string& tip_link,
                            const KdlIkOptions& ik = {});
  KdlPeer(KdlPeer&&) noexcept;
  KdlPeer& operator=(KdlPeer&&) noexcept;
  ~KdlPeer();

  int dof() const;
  /// Names of the moving joints, base to tip.
  const std::vector<std::string>& joint_names() const;

  /// Poses in the base link of each moving joint's child link (one per joint) and of the tip.
  void ForwardKinematics(const Eigen::VectorXd& q, std::vector<Eigen::Isometry3d>* X_B_child,
                         Eigen::Isometry3d* X_BT);
  /// Tip Jacobian (6×n, rows v; ω, reference point at the tip, in the base link).
  Eigen::Matrix<double, 6, Eigen::Dynamic> Jacobian(const Eigen::VectorXd& q);
  /// Tip pose and Jacobian with KDL's ChainFkSolverPos_recursive + ChainJntToJacSolver,
  /// kept in KDL types (no conversion), for timing; returns a checksum so the work is used.
  double FkAndJacobianChecksum(const Eigen::VectorXd& q);

  /// ChainIkSolverPos_NR_JL (with ChainIkSolverVel_pinv) from q_init; returns KDL's error
  /// code (≥ 0 on success) and writes the final configuration.
  int SolvePoseIk(const Eigen::VectorXd& q_init, const Eigen::Isometry3d& X_BT_target,
                  Eigen::VectorXd* q_out);

 private:
  struct Impl;
  explicit KdlPeer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace cropsim::bench
