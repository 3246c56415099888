#include "planning/tcp_path.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace cropsim::planning {

TcpPath::TcpPath(PlanarPath planar, const Vector6d& w_start, double z_goal, double blend_end_s)
    : planar_(std::move(planar)), w_start_(w_start), blend_end_s_(blend_end_s) {
  CROPSIM_CHECK(blend_end_s > 0 && blend_end_s <= 1, "blend_end_s = " << blend_end_s);
  CROPSIM_CHECK(!planar_.empty(), "completing an empty planar path");
  const Eigen::Vector2d tangent = planar_.GoalTangent();
  const double heading = std::atan2(tangent.y(), tangent.x());
  w_goal_.head<2>() = planar_.Position(1.0);
  w_goal_[2] = z_goal;
  w_goal_[3] = 0;  // level gripper
  w_goal_[4] = 0;
  w_goal_[5] = w_start[5] + WrapAngle(heading - w_start[5]);  // the shorter turn
}

void TcpPath::Evaluate(double s, Vector6d* w, Vector6d* dw_ds, Vector6d* d2w_ds2) const {
  s = std::clamp(s, 0.0, 1.0);
  Eigen::Vector2d p, dp, d2p;
  planar_.Evaluate(s, &p, &dp, &d2p);
  const double u = s / blend_end_s_;
  const double b = QuinticBlend(u);
  const double db = QuinticBlendDerivative(u) / blend_end_s_;
  const double d2b = QuinticBlendSecondDerivative(u) / (blend_end_s_ * blend_end_s_);
  const Eigen::Vector4d delta = w_goal_.tail<4>() - w_start_.tail<4>();
  if (w) {
    w->head<2>() = p;
    w->tail<4>() = w_start_.tail<4>() + b * delta;
  }
  if (dw_ds) {
    dw_ds->head<2>() = dp;
    dw_ds->tail<4>() = db * delta;
  }
  if (d2w_ds2) {
    d2w_ds2->head<2>() = d2p;
    d2w_ds2->tail<4>() = d2b * delta;
  }
}

Eigen::Matrix3d CardanRateToAngularVelocity(double alpha, double beta, double gamma) {
  // ω = α̇ Rz(γ)Ry(β) e_x + β̇ Rz(γ) e_y + γ̇ e_z.
  (void)alpha;
  const double cb = std::cos(beta), sb = std::sin(beta), cg = std::cos(gamma), sg = std::sin(gamma);
  Eigen::Matrix3d E;
  E << cg * cb, -sg, 0, sg * cb, cg, 0, -sb, 0, 1;
  return E;
}

Vector6d TcpPath::TwistPerUnitRate(double s) const {
  Vector6d w, dw;
  Evaluate(s, &w, &dw);
  Vector6d twist;
  twist.head<3>() = dw.head<3>();
  twist.tail<3>() = CardanRateToAngularVelocity(w[3], w[4], w[5]) * dw.tail<3>();
  return twist;
}

double TimeScaling::s(double t) const { return QuinticBlend(t / duration_s); }
double TimeScaling::s_dot(double t) const {
  return QuinticBlendDerivative(t / duration_s) / duration_s;
}
double TimeScaling::s_ddot(double t) const {
  return QuinticBlendSecondDerivative(t / duration_s) / (duration_s * duration_s);
}

double MinimumDurationForTcpLimits(const TcpPath& path, const SpeedLimits& limits) {
  CROPSIM_CHECK(limits.tcp_speed_max_m_s > 0 && limits.tcp_angular_speed_max_rad_s > 0,
                "speed limits must be positive");
  // With T = 1 the speeds are |dw/ds| σ'(τ); they scale as 1/T.
  constexpr int kSamples = 2001;
  double need = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double tau = static_cast<double>(i) / (kSamples - 1);
    const Vector6d tw = path.TwistPerUnitRate(QuinticBlend(tau)) * QuinticBlendDerivative(tau);
    need = std::max({need, tw.head<3>().norm() / limits.tcp_speed_max_m_s,
                     tw.tail<3>().norm() / limits.tcp_angular_speed_max_rad_s});
  }
  // 0.1 % margin for peaks between the samples.
  return std::max(1.001 * need, limits.min_duration_s);
}

}  // namespace cropsim::planning
