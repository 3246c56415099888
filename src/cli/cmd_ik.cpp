// `cropsim ik`: pose IK for one target pose of a URDF chain (default: the built-in arm).
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>

#include "cli/commands.h"
#include "core/error.h"
#include "core/geometry.h"
#include "core/robot_model.h"
#include "planning/ik.h"

namespace cropsim::cli {
namespace {

struct IkArgs {
  std::string urdf;
  std::string base = kBuiltInBaseLink;
  std::string tip = kBuiltInTipLink;
  std::vector<double> pose;
  std::vector<double> seed_q;
  int restarts = planning::IkOptions{}.max_restarts;
  uint64_t seed = planning::IkOptions{}.seed;
};

void Run(const IkArgs& a) {
  const RobotModel model = a.urdf.empty() ? BuiltInArm() : LoadRobotModel(a.urdf, a.base, a.tip);
  for (const auto& w : model.warnings) std::cerr << "warning: " << w << "\n";
  static const char* kNames[] = {"x", "y", "z", "roll", "pitch", "yaw"};
  Vector6d w;
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(a.pose[i]))
      throw InputError(std::string("--pose ") + kNames[i] + " = " + std::to_string(a.pose[i]) +
                       " is not a finite number");
    w[i] = a.pose[i];
  }
  Eigen::VectorXd q_seed = model.MidConfiguration();
  if (!a.seed_q.empty()) {
    if (static_cast<int>(a.seed_q.size()) != model.dof())
      throw InputError("--seed-q has " + std::to_string(a.seed_q.size()) +
                       " values; the chain has " + std::to_string(model.dof()) + " joints");
    q_seed = Eigen::Map<const Eigen::VectorXd>(a.seed_q.data(), a.seed_q.size());
    for (int i = 0; i < q_seed.size(); ++i)
      if (!std::isfinite(q_seed[i]))
        throw InputError("--seed-q value " + std::to_string(i + 1) + " is not finite");
  }
  planning::IkOptions options;
  options.max_restarts = a.restarts;
  options.seed = a.seed;
  const auto t0 = std::chrono::steady_clock::now();
  const planning::IkResult r = planning::SolvePoseIk(model, PoseFromW(w), q_seed, options);
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();

  std::cout << "robot '" << model.name << "' (" << model.dof() << " DOF), chain " << model.base_link
            << " -> " << model.tip_link << "\n";
  std::cout << "status: " << planning::IkStatusName(r.status);
  if (r.status == planning::IkStatus::kUnreachable)
    std::cout << " (the target is " << r.beyond_reach_m << " m beyond the chain's reach of "
              << planning::ReachBound(model) << " m from " << model.base_link << ")";
  std::cout << "\n";
  std::cout << std::setprecision(6) << "q:";
  for (int i = 0; i < r.q.size(); ++i) std::cout << " " << r.q[i];
  std::cout << "\n";
  std::cout << std::scientific << std::setprecision(2) << "residual: position "
            << r.position_error_m << " m, orientation " << r.orientation_error_rad << " rad\n";
  std::cout << std::defaultfloat << std::setprecision(4) << "iterations: " << r.iterations << " in "
            << r.attempts << " attempt(s); min self-collision distance " << r.min_self_distance_m
            << " m\n";
  std::cout << std::fixed << std::setprecision(1) << "time: " << us << " us\n";
}

}  // namespace

void AddIkCommand(CLI::App& app) {
  auto args = std::make_shared<IkArgs>();
  auto* cmd = app.add_subcommand(
      "ik", "Solve the pose IK of a URDF chain for one TCP pose (random restarts if needed)");
  cmd->add_option("--urdf", args->urdf, "URDF file (default: the built-in 9-DOF arm)");
  cmd->add_option("--base", args->base, "base link of the chain")->capture_default_str();
  cmd->add_option("--tip", args->tip, "tip (TCP) link of the chain")->capture_default_str();
  cmd->add_option("--pose", args->pose,
                  "target TCP pose in the base link: x y z [m] roll pitch yaw [rad], the "
                  "Cardan angles alpha beta gamma of core/geometry.h, R = Rz(yaw) Ry(pitch) "
                  "Rx(roll)")
      ->expected(6)
      ->required();
  cmd->add_option("--seed-q", args->seed_q,
                  "initial configuration [m or rad per joint] (default: mid-range)");
  cmd->add_option("--restarts", args->restarts, "random restarts after the seed")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--seed", args->seed, "seed of the random restarts")->capture_default_str();
  cmd->callback([args] { Run(*args); });
}

}  // namespace cropsim::cli
