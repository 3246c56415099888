// The data of the paper's Figures 4-6 with the paper's parameters (PlannerConfig{}) are
// pinned: the paths' samples and metrics are compared with the values the planners produced
// before the gripper-aware options existed (tests/data/paper_figures_golden.txt, written by
// this test with CROPSIM_WRITE_GOLDEN=1 at commit bff8045). Any change to the paper's planners
// or their defaults shows up here.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "planning/harvest.h"
#include "planning/paper_scenes.h"

namespace cropsim::planning {
namespace {

const char* kGoldenFile = CROPSIM_SHARED_TEST_DATA_DIR "/paper_figures_golden.txt";

// One line per value: "name value", values with 12 significant digits.
std::vector<std::pair<std::string, double>> FigureData() {
  std::vector<std::pair<std::string, double>> out;
  auto add = [&](const std::string& name, double v) { out.emplace_back(name, v); };
  const auto cmp = CompareOnPaperGoals(Figure4Scene(), PlannerConfig{});
  for (size_t i = 0; i < cmp.size(); ++i) {
    for (int h = 0; h < 2; ++h) {
      const PlanarPlan& plan = h ? cmp[i].heuristic : cmp[i].navfn;
      const PlanMetrics& m = h ? cmp[i].heuristic_metrics : cmp[i].navfn_metrics;
      const std::string who = std::string(h ? "fig4" : "fig6") + ".goal" + std::to_string(i);
      add(who + ".status", static_cast<double>(plan.status));
      add(who + ".blend_end_s", plan.blend_end_s);
      for (int k = 0; k <= 16; ++k) {
        const Eigen::Vector2d p = plan.path.Position(k / 16.0);
        add(who + ".p" + std::to_string(k) + ".x", p.x());
        add(who + ".p" + std::to_string(k) + ".y", p.y());
      }
      add(who + ".path_length_m", m.path_length_m);
      add(who + ".min_stem_distance_m", m.min_stem_distance_before_grasp_m);
      add(who + ".tcp_swept_area_m2", m.tcp_swept_area_m2);
    }
  }
  const Figure5Scene f5 = MakeFigure5Scene();
  NavigationFunctionOptions o;
  o.kappa = f5.kappa;
  const DescentResult d = DescendNavigationFunction(f5.world, f5.start, o);
  add("fig5.iterations", d.iterations);
  const Eigen::Index n = d.points.cols();
  for (int k = 0; k <= 8; ++k) {
    const Eigen::Index c = std::min<Eigen::Index>(n - 1, k * (n - 1) / 8);
    add("fig5.p" + std::to_string(k) + ".x", d.points(0, c));
    add("fig5.p" + std::to_string(k) + ".y", d.points(1, c));
  }
  return out;
}

TEST(PaperFigures, DataWithThePapersParametersAreUnchanged) {
  const auto data = FigureData();
  if (std::getenv("CROPSIM_WRITE_GOLDEN")) {
    std::ofstream out(kGoldenFile);
    out.precision(12);
    for (const auto& [name, v] : data) out << name << " " << v << "\n";
    GTEST_SKIP() << "wrote " << kGoldenFile;
  }
  std::ifstream in(kGoldenFile);
  ASSERT_TRUE(in) << "missing " << kGoldenFile;
  std::string name;
  double v = 0;
  size_t i = 0;
  while (in >> name >> v) {
    ASSERT_LT(i, data.size()) << "golden file has more values than the figures: " << name;
    EXPECT_EQ(data[i].first, name);
    EXPECT_NEAR(data[i].second, v, 1e-9 * std::max(1.0, std::abs(v))) << name;
    ++i;
  }
  EXPECT_EQ(i, data.size()) << "golden file has fewer values than the figures";
}

}  // namespace
}  // namespace cropsim::planning
