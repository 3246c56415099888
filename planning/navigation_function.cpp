#include "planning/navigation_function.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/enum_names.h"
#include "core/error.h"

namespace cropsim::planning {

constexpr EnumName<DescentStatus> kDescentStatusNames[] = {
    {DescentStatus::kConverged, "converged"},
    {DescentStatus::kLocalMinimum, "local_minimum"},
    {DescentStatus::kMaxIterations, "max_iterations"},
};

const char* DescentStatusName(DescentStatus status) { return NameOf(kDescentStatusNames, status); }

bool NavigationFunctionOptions::IsValid(std::string* why) const {
  std::ostringstream out;
  if (!std::isfinite(kappa) || kappa < 1)
    out << "kappa = " << kappa << "; expected >= 1";
  else if (!std::isfinite(goal_tolerance_m) || goal_tolerance_m <= 0)
    out << "goal_tolerance_m = " << goal_tolerance_m << "; expected > 0";
  else if (!std::isfinite(max_step_m) || max_step_m <= 0)
    out << "max_step_m = " << max_step_m << "; expected > 0";
  else if (!std::isfinite(clearance_step_fraction) || clearance_step_fraction <= 0 ||
           clearance_step_fraction >= 1)
    out << "clearance_step_fraction = " << clearance_step_fraction << "; expected in (0, 1)";
  else if (!std::isfinite(stall_step_m) || stall_step_m <= 0 || stall_step_m >= max_step_m)
    out << "stall_step_m = " << stall_step_m << "; expected in (0, max_step_m)";
  else if (max_iterations < 1)
    out << "max_iterations = " << max_iterations << "; expected >= 1";
  if (why) *why = out.str();
  return out.str().empty();
}

namespace {

std::string Vec(const Eigen::VectorXd& v) {
  std::ostringstream out;
  out << "(";
  for (int i = 0; i < v.size(); ++i) out << (i ? ", " : "") << v[i];
  out << ")";
  return out.str();
}

// The potential's pieces, templated on the dimension so the descent runs allocation-free.
template <int D>
struct World {
  using V = Eigen::Matrix<double, D, 1>;
  V goal, x0;
  double r0;
  std::vector<V> c;
  std::vector<double> r;
  explicit World(const SphereWorld& w) : goal(w.goal), x0(w.bound_center), r0(w.bound_radius_m) {
    for (size_t i = 0; i < w.centers.size(); ++i) {
      c.push_back(w.centers[i]);
      r.push_back(w.radii_m[i]);
    }
  }
  double Clearance(const V& x) const {
    double d = r0 - (x - x0).norm();
    for (size_t i = 0; i < c.size(); ++i) d = std::min(d, (x - c[i]).norm() - r[i]);
    return d;
  }
  // Returns φ; writes the un-normalised descent numerator N = β∇γ − (γ/κ)∇β, with
  // ∇φ = (γ^κ + β)^(−1/κ−1) N.
  double Evaluate(double kappa, const V& x, V* numerator, double* prefactor) const {
    const V dg = x - goal;
    const double gamma = dg.squaredNorm();
    // β = Π β_i and ∇β = Σ ∇β_i Π_{j≠i} β_j, accumulated as a running product rule.
    double beta = r0 * r0 - (x - x0).squaredNorm();
    V grad_beta = -2.0 * (x - x0);
    for (size_t i = 0; i < c.size(); ++i) {
      const V d = x - c[i];
      const double bi = d.squaredNorm() - r[i] * r[i];
      grad_beta = grad_beta * bi + beta * 2.0 * d;
      beta *= bi;
    }
    const double base = std::pow(gamma, kappa) + beta;
    if (numerator) *numerator = beta * 2.0 * dg - (gamma / kappa) * grad_beta;
    if (prefactor) *prefactor = std::pow(base, -1.0 / kappa - 1.0);
    return gamma / std::pow(base, 1.0 / kappa);
  }
};

template <int D>
double Potential(const SphereWorld& world, double kappa, const Eigen::VectorXd& x,
                 Eigen::VectorXd* gradient) {
  const World<D> w(world);
  typename World<D>::V n;
  double pre = 0;
  const double phi = w.Evaluate(kappa, x, &n, &pre);
  if (gradient) *gradient = pre * n;
  return phi;
}

template <int D>
DescentResult Descend(const SphereWorld& world, const Eigen::VectorXd& start,
                      const NavigationFunctionOptions& o) {
  using V = typename World<D>::V;
  const World<D> w(world);
  std::vector<V> pts;
  pts.reserve(512);
  V x = start;
  pts.push_back(x);
  DescentResult res;
  res.min_clearance_m = w.Clearance(x);
  V prev_dir = V::Zero();
  double step_scale = o.max_step_m;
  int it = 0;
  res.status = DescentStatus::kMaxIterations;
  for (; it < o.max_iterations; ++it) {
    const double dist = (x - w.goal).norm();
    if (dist <= o.goal_tolerance_m) {
      res.status = DescentStatus::kConverged;
      break;
    }
    V n;
    w.Evaluate(o.kappa, x, &n, nullptr);
    const double nn = n.norm();
    if (!(nn > 0)) {  // a critical point that is not the goal
      res.status = DescentStatus::kLocalMinimum;
      break;
    }
    const V dir = -n / nn;
    // Turning back means overshooting a minimum of φ along the path: shorten the step; a
    // step that keeps shrinking away from the goal is a stall in a local minimum.
    if (dir.dot(prev_dir) < 0) {
      step_scale *= 0.5;
    } else {
      step_scale = std::min(o.max_step_m, 1.25 * step_scale);
    }
    if (step_scale < o.stall_step_m) {
      res.status = DescentStatus::kLocalMinimum;
      break;
    }
    const double clearance = w.Clearance(x);
    const double step = std::min({o.clearance_step_fraction * clearance, dist, step_scale});
    x += step * dir;
    prev_dir = dir;
    pts.push_back(x);
    res.min_clearance_m = std::min(res.min_clearance_m, w.Clearance(x));
  }
  res.iterations = it;
  res.final_distance_m = (x - w.goal).norm();
  res.points.resize(D, static_cast<Eigen::Index>(pts.size()));
  for (size_t i = 0; i < pts.size(); ++i) res.points.col(static_cast<Eigen::Index>(i)) = pts[i];
  return res;
}

}  // namespace

std::string ValidateSphereWorld(const SphereWorld& world) {
  std::ostringstream out;
  const int n = world.dim;
  if (n != 2 && n != 3) {
    out << "navigation function: dimension " << n << "; expected 2 or 3";
    return out.str();
  }
  if (world.goal.size() != n || world.bound_center.size() != n)
    return "navigation function: goal or bound centre has the wrong dimension";
  if (world.centers.size() != world.radii_m.size())
    return "navigation function: obstacle centres and radii differ in number";
  if (!world.goal.allFinite())
    return "navigation function: goal " + Vec(world.goal) + " is not finite";
  if (!world.bound_center.allFinite() || !std::isfinite(world.bound_radius_m) ||
      world.bound_radius_m <= 0) {
    out << "navigation function: bounding sphere centre " << Vec(world.bound_center) << " radius "
        << world.bound_radius_m << "; expected finite values and radius > 0";
    return out.str();
  }
  for (size_t i = 0; i < world.centers.size(); ++i) {
    const auto& c = world.centers[i];
    const double r = world.radii_m[i];
    if (c.size() != n)
      return "navigation function: obstacle " + std::to_string(i) + " has the wrong dimension";
    if (!c.allFinite() || !std::isfinite(r) || r <= 0) {
      out << "navigation function: obstacle " << i << " centre " << Vec(c) << " radius " << r
          << "; expected finite values and radius > 0";
      return out.str();
    }
    if ((c - world.bound_center).norm() + r >= world.bound_radius_m) {
      out << "navigation function: obstacle " << i << " (centre " << Vec(c) << ", radius " << r
          << " m) is not inside the bounding sphere (centre " << Vec(world.bound_center)
          << ", radius " << world.bound_radius_m << " m)";
      return out.str();
    }
    for (size_t j = 0; j < i; ++j) {
      const double d = (c - world.centers[j]).norm();
      if (d <= r + world.radii_m[j]) {
        out << "navigation function: obstacles " << j << " (centre " << Vec(world.centers[j])
            << ", radius " << world.radii_m[j] << " m) and " << i << " (centre " << Vec(c)
            << ", radius " << r << " m) overlap: centre distance " << d << " m <= sum of radii "
            << r + world.radii_m[j] << " m";
        return out.str();
      }
    }
  }
  if (SphereWorldClearance(world, world.goal) <= 0) {
    out << "navigation function: goal " << Vec(world.goal)
        << " is not in free space (inside an obstacle or outside the bounding sphere)";
    return out.str();
  }
  return "";
}

double SphereWorldClearance(const SphereWorld& world, const Eigen::VectorXd& x) {
  double d = world.bound_radius_m - (x - world.bound_center).norm();
  for (size_t i = 0; i < world.centers.size(); ++i)
    d = std::min(d, (x - world.centers[i]).norm() - world.radii_m[i]);
  return d;
}

double NavigationPotential(const SphereWorld& world, double kappa, const Eigen::VectorXd& x,
                           Eigen::VectorXd* gradient) {
  CROPSIM_CHECK(x.size() == world.dim, "x has " << x.size() << " entries, world dim " << world.dim);
  return world.dim == 2 ? Potential<2>(world, kappa, x, gradient)
                        : Potential<3>(world, kappa, x, gradient);
}

DescentResult DescendNavigationFunction(const SphereWorld& world, const Eigen::VectorXd& start,
                                        const NavigationFunctionOptions& options) {
  std::string why = ValidateSphereWorld(world);
  if (!why.empty()) throw InputError(why);
  if (!options.IsValid(&why)) throw InputError("navigation function options: " + why);
  if (start.size() != world.dim || !start.allFinite())
    throw InputError("navigation function: start " + Vec(start) + " is not a finite " +
                     std::to_string(world.dim) + "-vector");
  if (SphereWorldClearance(world, start) <= 0)
    throw InputError("navigation function: start " + Vec(start) +
                     " is not in free space (inside an obstacle or outside the bounding sphere)");
  return world.dim == 2 ? Descend<2>(world, start, options) : Descend<3>(world, start, options);
}

Eigen::MatrixXd ResampleByArcLength(const Eigen::MatrixXd& points, int n) {
  CROPSIM_CHECK(n >= 2 && points.cols() >= 1, "n = " << n << ", " << points.cols() << " points");
  const Eigen::Index k = points.cols();
  std::vector<double> cum(static_cast<size_t>(k), 0.0);
  for (Eigen::Index i = 1; i < k; ++i)
    cum[i] = cum[i - 1] + (points.col(i) - points.col(i - 1)).norm();
  Eigen::MatrixXd out(points.rows(), n);
  const double total = cum.back();
  Eigen::Index seg = 0;
  for (int j = 0; j < n; ++j) {
    const double target = total * j / (n - 1);
    while (seg + 2 < k && cum[seg + 1] < target) ++seg;
    if (k == 1 || total <= 0) {
      out.col(j) = points.col(0);
      continue;
    }
    const double len = cum[seg + 1] - cum[seg];
    const double t = len > 0 ? std::clamp((target - cum[seg]) / len, 0.0, 1.0) : 0.0;
    out.col(j) = (1 - t) * points.col(seg) + t * points.col(seg + 1);
  }
  out.col(n - 1) = points.col(k - 1);
  return out;
}

}  // namespace cropsim::planning
