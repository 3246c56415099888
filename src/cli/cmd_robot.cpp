// `cropsim robot`: prints the chain and the TCP pose at zero and at a given configuration.
#include <array>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <numbers>

#include "cli/commands.h"
#include "core/error.h"
#include "core/geometry.h"
#include "core/robot_model.h"

namespace cropsim::cli {
namespace {

struct RobotArgs {
  std::string urdf;
  std::string base = kBuiltInBaseLink;
  std::string tip = kBuiltInTipLink;
  std::vector<double> q;
};

void PrintPose(const char* label, const Eigen::Isometry3d& X) {
  const Vector6d w = WFromPose(X);
  std::cout << std::fixed << std::setprecision(4) << label << "  p = (" << w[0] << ", " << w[1]
            << ", " << w[2] << ") m   (alpha, beta, gamma) = (" << w[3] << ", " << w[4] << ", "
            << w[5] << ") rad\n";
}

void Run(const RobotArgs& a) {
  const RobotModel model = a.urdf.empty() ? BuiltInArm() : LoadRobotModel(a.urdf, a.base, a.tip);
  for (const auto& w : model.warnings) std::cerr << "warning: " << w << "\n";
  std::cout << "robot '" << model.name << "' from " << model.source << ": " << model.dof()
            << " DOF, chain " << model.base_link << " -> " << model.tip_link << "\n";
  // Columns as wide as their longest entry, so long joint names do not push the rest out.
  std::vector<std::array<std::string, 6>> rows;
  for (int i = 0; i < model.dof(); ++i) {
    const auto& j = model.joints[i];
    const bool lin = j.type == JointType::kPrismatic;
    std::ostringstream axis, lim, vel;
    axis << std::fixed << std::setprecision(2) << "(" << j.axis_J.x() << ", " << j.axis_J.y()
         << ", " << j.axis_J.z() << ")";
    if (j.type == JointType::kContinuous) {
      lim << "continuous";
    } else if (lin) {
      lim << std::fixed << std::setprecision(3) << "[" << j.lower << ", " << j.upper << "] m";
    } else {
      lim << std::fixed << std::setprecision(1) << "[" << j.lower * 180 / std::numbers::pi << ", "
          << j.upper * 180 / std::numbers::pi << "] deg";
    }
    vel << std::fixed << std::setprecision(2) << j.velocity_max << (lin ? " m/s" : " rad/s");
    rows.push_back(
        {std::to_string(i + 1), j.name, JointTypeName(j.type), axis.str(), lim.str(), vel.str()});
  }
  const std::array<std::string, 6> head = {"#", "joint", "type", "axis", "limits", "v_max"};
  std::array<size_t, 6> width{};
  for (size_t c = 0; c < 6; ++c) width[c] = head[c].size();
  for (const auto& r : rows)
    for (size_t c = 0; c < 6; ++c) width[c] = std::max(width[c], r[c].size());
  auto print = [&](const std::array<std::string, 6>& r) {
    std::cout << std::left;
    for (size_t c = 0; c < 5; ++c) std::cout << std::setw(static_cast<int>(width[c] + 2)) << r[c];
    std::cout << r[5] << "\n";
  };
  print(head);
  for (const auto& r : rows) print(r);
  std::cout << std::right << model.capsules.size() << " collision capsules, "
            << model.collision_pairs.size() << " self-collision pairs\n";
  RobotData data(model);
  ForwardKinematics(model, Eigen::VectorXd::Zero(model.dof()), &data);
  PrintPose("TCP at q = 0:", data.X_BT);
  if (!a.q.empty()) {
    if (static_cast<int>(a.q.size()) != model.dof())
      throw InputError("--q has " + std::to_string(a.q.size()) + " values; the chain has " +
                       std::to_string(model.dof()) + " joints");
    Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(a.q.data(), a.q.size());
    for (int i = 0; i < q.size(); ++i)
      if (!std::isfinite(q[i]))
        throw InputError("--q value " + std::to_string(i + 1) + " is not finite");
    ForwardKinematics(model, q, &data);
    PrintPose("TCP at q:    ", data.X_BT);
    if (!model.WithinLimits(q)) std::cout << "note: q is outside the joint limits\n";
    std::cout << "self-collision distance at q: " << SelfCollisionDistance(model, data) << " m\n";
  }
}

}  // namespace

void AddRobotCommand(CLI::App& app) {
  auto args = std::make_shared<RobotArgs>();
  auto* cmd = app.add_subcommand("robot", "Print the kinematic chain and TCP poses of a URDF");
  cmd->add_option("--urdf", args->urdf, "URDF file (default: the built-in 9-DOF arm)");
  cmd->add_option("--base", args->base, "base link of the chain")->capture_default_str();
  cmd->add_option("--tip", args->tip, "tip (TCP) link of the chain")->capture_default_str();
  cmd->add_option("--q", args->q, "a configuration to evaluate [m or rad per joint]");
  cmd->callback([args] { Run(*args); });
}

}  // namespace cropsim::cli
