#include "experiment/report.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "experiment/runner.h"

namespace cropsim::experiment {
namespace {

namespace fs = std::filesystem;

TEST(WilsonInterval, MatchesHandComputedValues) {
  // p = 0.8, n = 10, z = 1.96: centre (0.8 + 0.19208) / 1.38416 = 0.71674,
  // half 1.96 · sqrt(0.016 + 0.009604) / 1.38416 = 0.22658.
  const Interval a = WilsonInterval(8, 10);
  EXPECT_NEAR(a.lo, 0.4902, 1e-4);
  EXPECT_NEAR(a.hi, 0.9433, 1e-4);
  // k = 0: lower bound 0, upper z²/(n + z²) = 3.8415 / 13.8415.
  const Interval b = WilsonInterval(0, 10);
  EXPECT_NEAR(b.lo, 0.0, 1e-12);
  EXPECT_NEAR(b.hi, 0.27753, 1e-4);
  const Interval c = WilsonInterval(50, 100);
  EXPECT_NEAR(c.lo, 0.40383, 1e-4);
  EXPECT_NEAR(c.hi, 0.59617, 1e-4);
  const Interval d = WilsonInterval(0, 0);
  EXPECT_EQ(d.lo, 0.0);
  EXPECT_EQ(d.hi, 1.0);
}

TEST(Median, HandlesOddEvenAndNaN) {
  EXPECT_EQ(Median({3, 1, 2}), 2);
  EXPECT_EQ(Median({4, 1, 3, 2}), 2.5);
  EXPECT_EQ(Median({NAN, 5}), 5);
  EXPECT_TRUE(std::isnan(Median({})));
}

TEST(Report, SuccessRateAndBreakdownPerCell) {
  const fs::path dir = fs::temp_directory_path() / ("cropsim-report-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const Experiment e = LoadExperimentString(
      "name: r\ntrials_per_cell: 4\nfactors:\n  - {path: planner.name, levels: [a, b]}\n",
      "r.yaml");
  std::ofstream out(dir / kRecordsFile);
  out << MakeHeader(e, {}).dump() << "\n";
  const char* outcomes[8] = {"harvested", "harvested",    "harvested",    "stem_damage",
                             "harvested", "grasp_missed", "grasp_missed", "unreachable"};
  for (int k = 0; k < 8; ++k) {
    const nlohmann::json rec = {
        {"outcome", outcomes[k]}, {"stem_error_m", 0.001 * k}, {"cycle_time_s", 2.0 + k}};
    out << nlohmann::json{{"type", "trial"},
                          {"index", k},
                          {"cell", k / 4},
                          {"factors", CellFactors(e, k / 4)},
                          {"record", rec}}
               .dump()
        << "\n";
  }
  out.close();
  ReportOptions o;
  o.plots = false;
  const ReportResult r = WriteReport(dir.string(), o);
  ASSERT_EQ(r.cells.size(), 2u);
  EXPECT_EQ(r.cells[0].harvested, 3);
  EXPECT_DOUBLE_EQ(r.cells[0].success_rate, 0.75);
  EXPECT_EQ(r.cells[0].outcomes.at("stem_damage"), 1);
  EXPECT_DOUBLE_EQ(r.cells[0].median_stem_error_m, 0.0015);
  EXPECT_DOUBLE_EQ(r.cells[0].median_cycle_time_s, 3.0);  // harvested trials: 2, 3, 4
  EXPECT_DOUBLE_EQ(r.cells[1].success_rate, 0.25);
  EXPECT_EQ(r.cells[1].outcomes.at("grasp_missed"), 2);
  EXPECT_NEAR(r.cells[1].interval.lo, WilsonInterval(1, 4).lo, 1e-12);
  std::ifstream csv(dir / "summary.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_NE(header.find("success_rate,ci95_lo,ci95_hi"), std::string::npos) << header;
  EXPECT_TRUE(fs::exists(dir / "summary.md"));
  EXPECT_TRUE(fs::exists(dir / "trials.csv"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace cropsim::experiment
