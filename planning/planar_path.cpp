#include "planning/planar_path.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/geometry.h"

namespace cropsim::planning {

double QuinticBlend(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10 + u * (-15 + 6 * u));
}
double QuinticBlendDerivative(double u) {
  if (u <= 0 || u >= 1) return 0;
  return 30 * u * u * (1 + u * (-2 + u));
}
double QuinticBlendSecondDerivative(double u) {
  if (u <= 0 || u >= 1) return 0;
  return u * (60 + u * (-180 + 120 * u));
}

Quintic Quintic::Hermite(double p0, double v0, double a0, double p1, double v1, double a1) {
  const double d = p1 - p0;
  Quintic q;
  q.c[0] = p0;
  q.c[1] = v0;
  q.c[2] = a0 / 2;
  q.c[3] = 10 * d - 6 * v0 - 4 * v1 - (3 * a0 - a1) / 2;
  q.c[4] = -15 * d + 8 * v0 + 7 * v1 + (3 * a0 - 2 * a1) / 2;
  q.c[5] = 6 * d - 3 * v0 - 3 * v1 - (a0 - a1) / 2;
  return q;
}

void Quintic::Evaluate(double u, double* p, double* dp, double* d2p) const {
  *p = c[0] + u * (c[1] + u * (c[2] + u * (c[3] + u * (c[4] + u * c[5]))));
  *dp = c[1] + u * (2 * c[2] + u * (3 * c[3] + u * (4 * c[4] + u * 5 * c[5])));
  *d2p = 2 * c[2] + u * (6 * c[3] + u * (12 * c[4] + u * 20 * c[5]));
}

namespace {
std::string Num(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}
}  // namespace

std::string ValidateHeuristicInput(const Eigen::Vector2d& p_s, const Eigen::Vector2d& p_g,
                                   const Eigen::Vector2d& c, const HeuristicParams& params) {
  if (!p_s.allFinite() || !p_g.allFinite() || !c.allFinite())
    return "heuristic planner: start, goal or stem centre is not finite (NaN or inf)";
  const double r_e = params.entry_radius_m, s_a = params.s_a, s_e = params.s_e;
  const double L = params.length_scale_m;
  if (!std::isfinite(r_e) || r_e <= 0)
    return "heuristic planner: entry_radius_m = " + Num(r_e) + "; expected > 0";
  if (!std::isfinite(L) || L <= 0)
    return "heuristic planner: length_scale_m = " + Num(L) + "; expected > 0";
  if (!std::isfinite(s_a) || !std::isfinite(s_e) || !(0 < s_a && s_a < s_e && s_e < 1))
    return "heuristic planner: s_a = " + Num(s_a) + ", s_e = " + Num(s_e) +
           "; expected 0 < s_a < s_e < 1";
  const double r_s = (p_s - c).norm();
  if (r_s < 1e-9 || (p_g - c).norm() < 1e-9)
    return "heuristic planner: the start or the goal is on the stem centre";
  if (r_s >= r_e + L)
    return "heuristic planner: start radius r_s = " + Num(r_s) +
           " m about the stem is not below r_e + L = " + Num(r_e + L) +
           " m; the exponential radius piece is undefined";
  return "";
}

HeuristicCurve MakeHeuristicCurve(const Eigen::Vector2d& p_s, const Eigen::Vector2d& p_g,
                                  const Eigen::Vector2d& c, const HeuristicParams& params) {
  const std::string why = ValidateHeuristicInput(p_s, p_g, c, params);
  if (!why.empty()) throw InputError(why);
  const double r_e = params.entry_radius_m, s_a = params.s_a, s_e = params.s_e;
  const double L = params.length_scale_m;
  HeuristicCurve h;
  h.center = c;
  h.r_s = (p_s - c).norm();
  h.r_g = (p_g - c).norm();
  h.r_e = r_e;
  h.phi_s = std::atan2(p_s.y() - c.y(), p_s.x() - c.x());
  const double phi_g = std::atan2(p_g.y() - c.y(), p_g.x() - c.x());
  h.delta_phi = WrapAngle(phi_g - h.phi_s);  // (−π, π]: the shorter way round
  h.s_a = s_a;
  h.s_e = s_e;
  h.L = L;
  h.b = h.r_s - L;
  h.a = -std::log((r_e - h.b) / L) / s_e;
  // C² transition at s_e: r̄ in u = (s − s_e)/(1 − s_e) inherits the exponential's rates.
  const double e = L * std::exp(-h.a * s_e);
  const double span = 1 - s_e;
  h.r_bar = Quintic::Hermite(r_e, -h.a * e * span, h.a * h.a * e * span * span, h.r_g, 0, 0);
  return h;
}

void HeuristicCurve::Polar(double s, double r[3], double phi[3]) const {
  s = std::clamp(s, 0.0, 1.0);
  if (s <= s_e) {
    const double e = L * std::exp(-a * s);
    r[0] = e + b;
    r[1] = -a * e;
    r[2] = a * a * e;
  } else {
    const double span = 1 - s_e;
    r_bar.Evaluate((s - s_e) / span, &r[0], &r[1], &r[2]);
    r[1] /= span;
    r[2] /= span * span;
  }
  const double span_phi = s_e - s_a;
  const double u = (s - s_a) / span_phi;
  phi[0] = phi_s + delta_phi * QuinticBlend(u);
  phi[1] = delta_phi * QuinticBlendDerivative(u) / span_phi;
  phi[2] = delta_phi * QuinticBlendSecondDerivative(u) / (span_phi * span_phi);
}

CubicSplineCurve CubicSplineCurve::Through(std::vector<Eigen::Vector2d> points) {
  CROPSIM_CHECK(points.size() >= 2, "a spline needs two points, got " << points.size());
  CubicSplineCurve c;
  const size_t n = points.size();
  c.second.assign(n, Eigen::Vector2d::Zero());
  if (n > 2) {
    // Natural spline, uniform knots h = 1/(n−1): M_{i−1} + 4 M_i + M_{i+1} = 6 Δ²y_i / h².
    const double h = 1.0 / static_cast<double>(n - 1);
    const size_t m = n - 2;
    std::vector<double> diag(m, 4.0);
    std::vector<Eigen::Vector2d> rhs(m);
    for (size_t i = 0; i < m; ++i)
      rhs[i] = 6.0 * (points[i + 2] - 2.0 * points[i + 1] + points[i]) / (h * h);
    for (size_t i = 1; i < m; ++i) {  // Thomas algorithm, off-diagonals are 1
      const double w = 1.0 / diag[i - 1];
      diag[i] -= w;
      rhs[i] -= w * rhs[i - 1];
    }
    c.second[m] = rhs[m - 1] / diag[m - 1];
    for (size_t i = m - 1; i-- > 0;) c.second[i + 1] = (rhs[i] - c.second[i + 2]) / diag[i];
  }
  c.points = std::move(points);
  return c;
}

void CubicSplineCurve::Evaluate(double s, Eigen::Vector2d* p, Eigen::Vector2d* dp,
                                Eigen::Vector2d* d2p) const {
  const size_t n = points.size();
  const double h = 1.0 / static_cast<double>(n - 1);
  s = std::clamp(s, 0.0, 1.0);
  const size_t i = std::min(static_cast<size_t>(s / h), n - 2);
  const double A = (static_cast<double>(i + 1) * h - s), B = s - static_cast<double>(i) * h;
  const Eigen::Vector2d& M0 = second[i];
  const Eigen::Vector2d& M1 = second[i + 1];
  const Eigen::Vector2d c0 = points[i] / h - M0 * h / 6, c1 = points[i + 1] / h - M1 * h / 6;
  if (p) *p = (M0 * A * A * A + M1 * B * B * B) / (6 * h) + c0 * A + c1 * B;
  if (dp) *dp = (-M0 * A * A + M1 * B * B) / (2 * h) - c0 + c1;
  if (d2p) *d2p = (M0 * A + M1 * B) / h;
}

void PlanarPath::Evaluate(double s, Eigen::Vector2d* p, Eigen::Vector2d* dp,
                          Eigen::Vector2d* d2p) const {
  if (const auto* h = std::get_if<HeuristicCurve>(&curve_)) {
    double r[3], phi[3];
    h->Polar(s, r, phi);
    const Eigen::Vector2d e_r(std::cos(phi[0]), std::sin(phi[0]));
    const Eigen::Vector2d e_phi(-e_r.y(), e_r.x());
    if (p) *p = h->center + r[0] * e_r;
    if (dp) *dp = r[1] * e_r + r[0] * phi[1] * e_phi;
    if (d2p)
      *d2p = (r[2] - r[0] * phi[1] * phi[1]) * e_r + (2 * r[1] * phi[1] + r[0] * phi[2]) * e_phi;
  } else if (const auto* c = std::get_if<CubicSplineCurve>(&curve_)) {
    c->Evaluate(s, p, dp, d2p);
  } else {
    CROPSIM_CHECK(false, "evaluating an empty planar path");
  }
}

Eigen::Vector2d PlanarPath::Position(double s) const {
  Eigen::Vector2d p;
  Evaluate(s, &p);
  return p;
}

std::vector<Eigen::Vector2d> PlanarPath::Sample(int n) const {
  CROPSIM_CHECK(n >= 2, "n = " << n);
  std::vector<Eigen::Vector2d> out(n);
  for (int i = 0; i < n; ++i) out[i] = Position(static_cast<double>(i) / (n - 1));
  return out;
}

Eigen::Vector2d PlanarPath::GoalTangent() const {
  if (const auto* h = heuristic()) {
    // p'(1) = p''(1) = 0 on the radial piece: its direction is the chord from the entry point.
    const Eigen::Vector2d chord = Position(1.0) - Position(h->s_e);
    if (chord.norm() > 1e-12) return chord.normalized();
    return -Eigen::Vector2d(std::cos(h->phi_s + h->delta_phi), std::sin(h->phi_s + h->delta_phi));
  }
  Eigen::Vector2d p, dp;
  Evaluate(1.0, &p, &dp);
  if (dp.norm() > 1e-12) return dp.normalized();
  return Eigen::Vector2d::UnitX();  // a degenerate (zero-length) path has no direction
}

double PlanarPath::Length(int n) const {
  const auto pts = Sample(n);
  double len = 0;
  for (size_t i = 1; i < pts.size(); ++i) len += (pts[i] - pts[i - 1]).norm();
  return len;
}

}  // namespace cropsim::planning
