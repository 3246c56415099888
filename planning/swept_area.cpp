// The arm's top-view swept area (harvest.h ArmSweptArea), one column at a time.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "planning/harvest.h"

namespace cropsim::planning {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A closed interval [lo, hi] of y; empty when lo > hi.
struct Interval {
  double lo = kInf, hi = -kInf;
  void Hull(double a, double b) {
    lo = std::min(lo, a);
    hi = std::max(hi, b);
  }
  bool empty() const { return !(lo <= hi); }
};

// Keeps the y of *in with lo <= slope * y + offset <= hi (y relative to some origin).
void Clip(double slope, double offset, double lo, double hi, Interval* in) {
  if (slope == 0) {
    if (!(offset >= lo && offset <= hi)) *in = Interval{};
    return;
  }
  double y0 = (lo - offset) / slope, y1 = (hi - offset) / slope;
  if (slope < 0) std::swap(y0, y1);
  in->lo = std::max(in->lo, y0);
  in->hi = std::min(in->hi, y1);
}

// A capsule projected to the plane: axis a-b, radius r [m].
struct Capsule2 {
  Eigen::Vector2d a, b;
  double r;
};

// Where the vertical line x = cx meets the capsule of radius `radius` (not c.r) about c's axis:
// the hull of its two end discs' and its band's intervals (the capsule is convex: one interval).
Interval Column(const Capsule2& c, const Eigen::Vector2d& u, double len, double radius, double cx) {
  Interval out;
  if (!(radius >= 0)) return out;
  for (const Eigen::Vector2d* e : {&c.a, &c.b}) {
    const double dx = cx - e->x(), h2 = radius * radius - dx * dx;
    if (h2 >= 0) {
      const double h = std::sqrt(h2);
      out.Hull(e->y() - h, e->y() + h);
    }
  }
  if (len > 0) {
    const double dx = cx - c.a.x();
    Interval band{-kInf, kInf};
    Clip(u.x(), -u.y() * dx, -radius, radius, &band);  // within radius of the axis line
    Clip(u.y(), u.x() * dx, 0, len, &band);            // between the end points
    if (!band.empty()) out.Hull(c.a.y() + band.lo, c.a.y() + band.hi);
  }
  return out;
}

}  // namespace

double ArmSweptArea(const RobotModel& model, const JointTrajectory& traj, double cell_m) {
  // Capsule axes projected to the plane, every 20 ms, rasterised at cell_m: a cell counts when
  // its centre c is within r of a capsule's axis by the test `inside` below. Rather than test
  // every cell of each capsule's bounding box, each column of the box is solved for the capsule
  // with radius r - margin (inner) and r + margin (outer): centres in the inner interval pass
  // the test for sure (its rounding is ~1e-15 m, far below the margin), centres outside the
  // outer one fail it, and only those between (none, but where a column grazes the capsule)
  // are tested. The count is the cell-by-cell test's (tests/planning/swept_area_test.cpp).
  constexpr double kMargin_m = 1e-8;
  std::vector<Capsule2> caps;
  RobotData data(model);
  const size_t stride = std::max<size_t>(1, static_cast<size_t>(std::lround(0.02 / traj.dt_s)));
  caps.reserve((traj.q.size() / stride + 1) * model.capsules.size());
  for (size_t k = 0; k < traj.q.size(); k += stride) {
    ForwardKinematics(model, traj.q[k], &data);
    for (const auto& c : model.capsules) {
      const auto& X = data.X_BF[static_cast<size_t>(c.frame)];
      caps.push_back({(X * c.a_F).head<2>(), (X * c.b_F).head<2>(), c.radius_m});
    }
  }
  if (caps.empty()) return 0;
  Eigen::Vector2d lo = caps[0].a, hi = caps[0].a;
  for (const auto& s : caps) {
    lo = lo.cwiseMin(s.a.cwiseMin(s.b) - Eigen::Vector2d::Constant(s.r));
    hi = hi.cwiseMax(s.a.cwiseMax(s.b) + Eigen::Vector2d::Constant(s.r));
  }
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / cell_m)) + 1;
  const int ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / cell_m)) + 1;
  std::vector<uint8_t> grid(static_cast<size_t>(nx) * static_cast<size_t>(ny), 0);
  // Cell centres, as the test computes them, and the first / last row whose centre is at or
  // above / at or below y (y clamped to the grid first).
  auto centre_y = [&](int iy) { return lo.y() + cell_m * (iy + 0.5); };
  auto clamp_y = [&](double y) { return std::clamp(y, lo.y() - cell_m, hi.y() + cell_m); };
  auto first_row_from = [&](double y) {
    y = clamp_y(y);
    int i = static_cast<int>(std::ceil((y - lo.y()) / cell_m - 0.5));
    while (centre_y(i) < y) ++i;
    while (centre_y(i - 1) >= y) --i;
    return i;
  };
  auto last_row_to = [&](double y) {
    y = clamp_y(y);
    int i = static_cast<int>(std::floor((y - lo.y()) / cell_m - 0.5));
    while (centre_y(i) > y) --i;
    while (centre_y(i + 1) <= y) ++i;
    return i;
  };
  for (const auto& s : caps) {
    const Eigen::Vector2d smin = s.a.cwiseMin(s.b) - Eigen::Vector2d::Constant(s.r);
    const Eigen::Vector2d smax = s.a.cwiseMax(s.b) + Eigen::Vector2d::Constant(s.r);
    const Eigen::Vector2d ab = s.b - s.a;
    const double len2 = ab.squaredNorm();
    const double len = std::sqrt(len2);
    const Eigen::Vector2d u = len > 0 ? Eigen::Vector2d(ab / len) : Eigen::Vector2d::Zero();
    auto inside = [&](int ix, int iy) {
      const Eigen::Vector2d c = lo + cell_m * Eigen::Vector2d(ix + 0.5, iy + 0.5);
      const double t = len2 > 0 ? std::clamp((c - s.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
      return (c - s.a - t * ab).norm() <= s.r;
    };
    // The rows of the box, as the cell-by-cell loop bounds them.
    const int row_begin = static_cast<int>((smin.y() - lo.y()) / cell_m);
    const int row_end =
        std::min(ny - 1, static_cast<int>(std::floor((smax.y() - lo.y()) / cell_m)));
    for (int ix = static_cast<int>((smin.x() - lo.x()) / cell_m);
         ix <= (smax.x() - lo.x()) / cell_m && ix < nx; ++ix) {
      const double cx = lo.x() + cell_m * (ix + 0.5);
      const Interval outer = Column(s, u, len, s.r + kMargin_m, cx);
      if (outer.empty()) continue;
      const int o0 = std::max(row_begin, first_row_from(outer.lo));
      const int o1 = std::min(row_end, last_row_to(outer.hi));
      if (o0 > o1) continue;
      const Interval inner = Column(s, u, len, s.r - kMargin_m, cx);
      int i0 = o1 + 1, i1 = o1;  // the rows surely inside: none yet
      if (!inner.empty()) {
        i0 = std::max(o0, first_row_from(inner.lo));
        i1 = std::min(o1, last_row_to(inner.hi));
      }
      uint8_t* column = &grid[static_cast<size_t>(ix) * ny];
      if (i0 <= i1) {
        std::memset(column + i0, 1, static_cast<size_t>(i1 - i0 + 1));
      } else {
        i0 = o1 + 1;
        i1 = o1;
      }
      for (int iy = o0; iy < i0; ++iy)
        if (!column[iy] && inside(ix, iy)) column[iy] = 1;
      for (int iy = i1 + 1; iy <= o1; ++iy)
        if (!column[iy] && inside(ix, iy)) column[iy] = 1;
    }
  }
  size_t n = 0;
  for (uint8_t g : grid) n += g;
  return static_cast<double>(n) * cell_m * cell_m;
}

}  // namespace cropsim::planning
