// ArmSweptArea solves each column of a capsule's box for its interval instead of testing every
// cell; the count must be the cell-by-cell test's, exactly.
#include <gtest/gtest.h>

#include <algorithm>

#include "core/random.h"
#include "planning/harvest.h"
#include "planning/ik.h"

namespace cropsim::planning {
namespace {

// The straightforward rasteriser: every cell of each capsule's bounding box tested.
double CellByCellSweptArea(const RobotModel& model, const JointTrajectory& traj, double cell_m) {
  struct Seg {
    Eigen::Vector2d a, b;
    double r;
  };
  std::vector<Seg> segs;
  RobotData data(model);
  const size_t stride = std::max<size_t>(1, static_cast<size_t>(std::lround(0.02 / traj.dt_s)));
  for (size_t k = 0; k < traj.q.size(); k += stride) {
    ForwardKinematics(model, traj.q[k], &data);
    for (const auto& c : model.capsules) {
      const auto& X = data.X_BF[static_cast<size_t>(c.frame)];
      segs.push_back({(X * c.a_F).head<2>(), (X * c.b_F).head<2>(), c.radius_m});
    }
  }
  if (segs.empty()) return 0;
  Eigen::Vector2d lo = segs[0].a, hi = segs[0].a;
  for (const auto& s : segs) {
    lo = lo.cwiseMin(s.a.cwiseMin(s.b) - Eigen::Vector2d::Constant(s.r));
    hi = hi.cwiseMax(s.a.cwiseMax(s.b) + Eigen::Vector2d::Constant(s.r));
  }
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / cell_m)) + 1;
  const int ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / cell_m)) + 1;
  std::vector<uint8_t> grid(static_cast<size_t>(nx) * static_cast<size_t>(ny), 0);
  for (const auto& s : segs) {
    const Eigen::Vector2d smin = s.a.cwiseMin(s.b) - Eigen::Vector2d::Constant(s.r);
    const Eigen::Vector2d smax = s.a.cwiseMax(s.b) + Eigen::Vector2d::Constant(s.r);
    const Eigen::Vector2d ab = s.b - s.a;
    const double len2 = ab.squaredNorm();
    for (int ix = static_cast<int>((smin.x() - lo.x()) / cell_m);
         ix <= (smax.x() - lo.x()) / cell_m && ix < nx; ++ix) {
      for (int iy = static_cast<int>((smin.y() - lo.y()) / cell_m);
           iy <= (smax.y() - lo.y()) / cell_m && iy < ny; ++iy) {
        const Eigen::Vector2d c = lo + cell_m * Eigen::Vector2d(ix + 0.5, iy + 0.5);
        const double t = len2 > 0 ? std::clamp((c - s.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
        if ((c - s.a - t * ab).norm() <= s.r) grid[static_cast<size_t>(ix) * ny + iy] = 1;
      }
    }
  }
  size_t n = 0;
  for (uint8_t g : grid) n += g;
  return static_cast<double>(n) * cell_m * cell_m;
}

// Random joint-space segments within the limits, sampled at dt.
JointTrajectory RandomTrajectory(const RobotModel& model, Rng* rng, int legs, double dt) {
  JointTrajectory t;
  t.dt_s = dt;
  Eigen::VectorXd from = model.MidConfiguration();
  for (int leg = 0; leg < legs; ++leg) {
    Eigen::VectorXd to(model.dof());
    for (int i = 0; i < model.dof(); ++i)
      to[i] = rng->Uniform(model.joints[i].lower, model.joints[i].upper);
    for (int k = 0; k < 50; ++k) {
      t.t_s.push_back(static_cast<double>(t.t_s.size()) * dt);
      t.q.push_back(from + (to - from) * (k / 50.0));
      t.qdot.push_back(Eigen::VectorXd::Zero(model.dof()));
    }
    from = to;
  }
  return t;
}

TEST(ArmSweptArea, EqualsTheCellByCellCountOnRandomMotions) {
  const RobotModel model = BuiltInArm();
  Rng rng(7);
  for (int trial = 0; trial < 30; ++trial) {
    const JointTrajectory t = RandomTrajectory(model, &rng, 1 + trial % 4, 0.01);
    for (double cell : {0.01, 0.0037}) {
      const double expected = CellByCellSweptArea(model, t, cell);
      EXPECT_GT(expected, 0);
      EXPECT_EQ(ArmSweptArea(model, t, cell), expected) << "trial " << trial << " cell " << cell;
    }
  }
}

TEST(ArmSweptArea, EqualsTheCellByCellCountWithAxisAlignedLinks) {
  // At q = 0 the links lie along the axes: vertical and horizontal projected segments, and
  // points (vertical links) whose columns graze the discs' sides.
  const RobotModel model = BuiltInArm();
  JointTrajectory t;
  t.dt_s = 0.02;
  for (int k = 0; k < 40; ++k) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(model.dof());
    q[1] = k < 20 ? 0.0 : (k - 20) * M_PI / 40;  // then quarter turns of the column
    t.t_s.push_back(k * t.dt_s);
    t.q.push_back(q);
    t.qdot.push_back(Eigen::VectorXd::Zero(model.dof()));
  }
  for (double cell : {0.01, 0.005, 0.0125})
    EXPECT_EQ(ArmSweptArea(model, t, cell), CellByCellSweptArea(model, t, cell)) << cell;
}

TEST(ArmSweptArea, ASingleStillPoseCoversAboutTheCapsulesProjectedArea) {
  // An independent figure: the union of the capsules' top-view areas at one pose, by a fine
  // Monte-Carlo count, within the rasterisation error of 1 mm cells.
  const RobotModel model = BuiltInArm();
  JointTrajectory t;
  t.dt_s = 0.02;
  t.t_s = {0};
  t.q = {model.MidConfiguration()};
  t.qdot = {Eigen::VectorXd::Zero(model.dof())};
  RobotData data(model);
  ForwardKinematics(model, t.q[0], &data);
  Rng rng(3);
  const double half = 1.5;
  int hits = 0, n = 400000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d p(rng.Uniform(-half, half), rng.Uniform(-half, half));
    for (const auto& c : model.capsules) {
      const auto& X = data.X_BF[static_cast<size_t>(c.frame)];
      const Eigen::Vector2d a = (X * c.a_F).head<2>(), b = (X * c.b_F).head<2>();
      const Eigen::Vector2d ab = b - a;
      const double s =
          ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0;
      if ((p - a - s * ab).norm() <= c.radius_m) {
        ++hits;
        break;
      }
    }
  }
  const double monte_carlo = 4 * half * half * hits / n;
  EXPECT_NEAR(ArmSweptArea(model, t, 0.001), monte_carlo, 0.03 * monte_carlo);
}

}  // namespace
}  // namespace cropsim::planning
