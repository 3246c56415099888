#include "trial/look.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/random.h"
#include "planning/ik.h"
#include "sim/camera_rig.h"
#include "sim/depth_camera.h"
#include "sim/execution.h"
#include "sim/world.h"

namespace cropsim::trial {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

/// A smooth joint-space move from qa to qb (cosine profile), each joint within
/// speed_fraction of its limit, sampled at rate_hz.
JointTrajectory JointMove(const RobotModel& robot, const Eigen::VectorXd& qa,
                          const Eigen::VectorXd& qb, double speed_fraction, double rate_hz) {
  double T = 0.3;
  for (int i = 0; i < robot.dof(); ++i) {
    const double v = robot.joints[i].velocity_max > 0 ? robot.joints[i].velocity_max : 1.0;
    // Peak speed of a cosine profile over T is (π/2)·|Δq|/T.
    T = std::max(T, 0.5 * std::numbers::pi * std::abs(qb[i] - qa[i]) / (speed_fraction * v));
  }
  JointTrajectory traj;
  traj.dt_s = 1 / rate_hz;
  const int n = static_cast<int>(std::ceil(T * rate_hz));
  RobotData data(robot);
  for (int k = 0; k <= n; ++k) {
    const double t = std::min(T, k * traj.dt_s);
    const double s = 0.5 * (1 - std::cos(std::numbers::pi * t / T));
    const double sd = 0.5 * std::numbers::pi / T * std::sin(std::numbers::pi * t / T);
    traj.t_s.push_back(t);
    traj.q.push_back(qa + s * (qb - qa));
    traj.qdot.push_back(sd * (qb - qa));
    ForwardKinematics(robot, traj.q.back(), &data);
    traj.w_d.push_back(WFromPose(data.X_BT));
  }
  return traj;
}

}  // namespace

nlohmann::json LookResult::ToJson() const {
  return {
      {"views_planned", views_planned},
      {"views_reached", views_reached},
      {"frames", frames.size()},
      {"motion_s", motion_s},
      {"diverged", diverged},
      {"failure", failure},
      {"reason", reason},
      {"skipped", skipped},
      {"moves_s", moves_s},
      {"p_W_first_camera_m", {p_W_first_camera.x(), p_W_first_camera.y(), p_W_first_camera.z()}},
      {"p_W_looked_at_m", {p_W_looked_at.x(), p_W_looked_at.y(), p_W_looked_at.z()}}};
}

std::vector<Eigen::Isometry3d> ViewingPoses(const LookConfig& look,
                                            const Eigen::Vector3d& p_W_target,
                                            const Eigen::Vector3d& p_W_robot) {
  Eigen::Vector2d to_robot = (p_W_robot - p_W_target).head<2>();
  to_robot =
      to_robot.norm() > 1e-9 ? Eigen::Vector2d(to_robot.normalized()) : Eigen::Vector2d(-1, 0);
  const double heading = std::atan2(to_robot.y(), to_robot.x());
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < look.views; ++k) {
    // 0: frontal; then from below, alternately left and right, the pairs spreading out.
    const int pair = (k + 1) / 2;
    const double side = k == 0 ? 0.0 : (k % 2 ? 1.0 : -1.0);
    const double azimuth = heading + side * pair * look.spread_deg * kDeg;
    const double elevation = k == 0 ? 0.0 : -look.below_deg * kDeg;
    const Eigen::Vector3d dir(std::cos(elevation) * std::cos(azimuth),
                              std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
    poses.push_back(sim::LookAtPose(p_W_target + look.distance_m * dir, p_W_target));
  }
  return poses;
}

Eigen::Vector3d LookTarget(const Scenario& s, const SceneSpec& scene) {
  const Eigen::Vector3d base = scene.X_WB.translation();
  Eigen::Vector2d best = Eigen::Vector2d(s.crop.row_x_m, 0);
  double best_d = INFINITY;
  for (const auto& p : scene.plants) {
    const double d = (p.p_W_base - base.head<2>()).norm();
    if (d < best_d) {
      best_d = d;
      best = p.p_W_base;
    }
  }
  const double z = s.look.height_m > 0
                       ? s.look.height_m
                       : 0.5 * (s.crop.fruit_height_m.lo + s.crop.fruit_height_m.hi);
  return {best.x(), best.y(), z};
}

LookResult Look(const Scenario& s, const SceneSpec& scene, const RobotModel& robot,
                const planning::IkOptions& ik, const Eigen::VectorXd& q0, sim::World* world,
                const LookWatch& watch) {
  LookResult r;
  const CameraConfig camera = sim::FindCamera(s, s.look.camera);
  sim::DepthCamera cam(camera.intrinsics, sim::NoiseFromName(camera.noise));
  r.p_W_looked_at = LookTarget(s, scene);
  const Eigen::Vector3d p_W_robot = scene.X_WB.translation();
  std::vector<Eigen::Isometry3d> views;
  const bool moving = camera.mount == "eye_in_hand";
  if (moving)
    views = ViewingPoses(s.look, r.p_W_looked_at, p_W_robot);
  else
    views = {sim::CameraPose(camera, *world)};
  r.views_planned = static_cast<int>(views.size());
  // The camera rides on the tool: X_TC is fixed, so a camera pose gives the TCP pose.
  const Eigen::Isometry3d X_TC = world->TcpPose().inverse() * sim::CameraPose(camera, *world);
  const Eigen::Isometry3d X_BW = scene.X_WB.inverse();
  sim::ExecutionOptions eo;
  eo.stem_damage_force_N = s.thresholds.stem_damage_force_N;
  std::string phase;  // for the watcher
  auto watched = [&](const std::string& now) {
    phase = now;
    if (watch.on_step) watch.on_step(*world, phase);
  };
  if (watch.on_step) eo.on_step = [&](const sim::World& w) { watch.on_step(w, phase); };
  world->ResetContacts();
  // A failure of a viewing move (damage, a fruit torn off, divergence) ends the look.
  auto failed = [&](const sim::ExecutionResult& ex, const std::string& during) {
    if (ex.outcome == sim::Outcome::kHarvested) return false;
    r.diverged = ex.outcome == sim::Outcome::kSimulationDiverged;
    r.failure = sim::OutcomeName(ex.outcome);
    r.reason = "during the viewing motion (" + during + "): " + ex.reason;
    return true;
  };
  const double rate = std::min(s.physics.rate_hz, 120.0);
  Eigen::VectorXd q = q0;
  const double t_start = world->time_s();
  std::vector<std::string>& skipped = r.skipped;
  // Visit the views in azimuth order (a sweep round the plant, not across it and back: a
  // joint-space move from the left view to the right one swings the arm through the
  // neighbouring plants), starting from the end nearer the arm's start.
  std::vector<int> order(views.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
  if (moving && views.size() > 2) {
    const Eigen::Vector3d p_WC0 = sim::CameraPose(camera, *world).translation();
    auto azimuth = [&](int k) {
      const Eigen::Vector3d d = views[k].translation() - r.p_W_looked_at;
      return std::atan2(d.y(), d.x());
    };
    std::sort(order.begin(), order.end(), [&](int a, int b) { return azimuth(a) < azimuth(b); });
    if ((views[order.back()].translation() - p_WC0).norm() <
        (views[order.front()].translation() - p_WC0).norm())
      std::reverse(order.begin(), order.end());
  }
  for (int k : order) {
    if (moving) {
      const Eigen::Isometry3d X_BT = X_BW * views[k] * X_TC.inverse();
      const planning::IkResult sol = planning::SolvePoseIk(robot, X_BT, q, ik);
      if (!sol.converged()) {
        skipped.push_back("view " + std::to_string(k) + " (" + planning::IkStatusName(sol.status) +
                          ", " + std::to_string(sol.position_error_m) + " m)");
        continue;
      }
      const JointTrajectory move = JointMove(robot, q, sol.q, s.look.speed_fraction, rate);
      r.moves_s.push_back(move.duration_s());
      phase = "look: to view " + std::to_string(k);
      if (failed(sim::ExecuteTrajectory(*world, robot, move, eo), "to view " + std::to_string(k)))
        break;
      q = sol.q;
      const bool held = sim::Settle(*world, q, s.look.hold_s);
      phase = "look: holding at view " + std::to_string(k);
      if (!held) {
        watched(phase);
        r.diverged = true;
        r.failure = sim::OutcomeName(sim::Outcome::kSimulationDiverged);
        r.reason =
            "simulation diverged holding at view " + std::to_string(k) + ": " + *world->diverged();
        break;
      }
    }
    Rng rng(DeriveSeed(s.seed, "sensor", static_cast<uint64_t>(k)));
    const Eigen::Isometry3d X_WC = sim::CameraPose(camera, *world);
    // The frontal view gives the viewing ray; without it, the first view taken.
    if (k == 0 || r.frames.empty()) r.p_W_first_camera = X_WC.translation();
    r.frames.push_back(cam.Render(world->ExportRenderGeometry(), X_WC, &rng, world->time_s()));
    ++r.views_reached;
    if (watch.on_frame) watch.on_frame(r.frames.back(), k);
    if (moving) watched(phase);  // the hold's video frames, with the frame just taken
  }
  if (moving && r.failure.empty() && (q - q0).norm() > 1e-12) {
    const JointTrajectory back = JointMove(robot, q, q0, s.look.speed_fraction, rate);
    r.moves_s.push_back(back.duration_s());
    phase = "look: back to the start";
    if (!failed(sim::ExecuteTrajectory(*world, robot, back, eo), "back to the start")) {
      sim::SettleToRestOptions so;
      so.min_s = s.look.hold_s;
      so.max_s = std::max(s.look.hold_s, s.look.settle_max_s);
      const bool settled = sim::SettleToRest(*world, q0, so).ok;
      watched("look: plants settling");
      if (!settled) {
        r.diverged = true;
        r.failure = sim::OutcomeName(sim::Outcome::kSimulationDiverged);
        r.reason = "simulation diverged after the viewing motion: " + *world->diverged();
      }
    }
  }
  r.contacts = world->contacts();
  r.motion_s = world->time_s() - t_start;
  if (r.frames.empty() && r.reason.empty()) {
    r.reason = "the arm reaches none of the " + std::to_string(r.views_planned) + " viewing poses:";
    for (const auto& v : skipped) r.reason += " " + v;
  }
  return r;
}

}  // namespace cropsim::trial
