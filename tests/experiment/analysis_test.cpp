// The paired analysis and the answer paragraph on a hand-built set of records whose
// paired differences and McNemar p-values are computed by hand.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "experiment/analysis.h"

namespace cropsim::experiment {
namespace {

using nlohmann::json;

constexpr int kPerCell = 10;

// Planners a and b × stem estimate oracle / perceived, lab crop. Planner a: oracle harvests
// every repetition, perceived only repetitions 0–4 (5 pairs lost, none won: −50 points,
// McNemar p = 2·½⁵ = 0.0625). Planner b: oracle harvests 0–7, perceived 2–9 (2 won, 2 lost:
// ±0, p = 1).
std::vector<json> Trials() {
  std::vector<json> trials;
  const char* planners[] = {"a", "b"};
  const json estimates[] = {json::array({"oracle", "none"}), json::array({"perceived", "none"})};
  for (int p = 0; p < 2; ++p)
    for (int e = 0; e < 2; ++e)
      for (int rep = 0; rep < kPerCell; ++rep) {
        const int cell = p * 2 + e;
        bool harvested;
        if (p == 0)
          harvested = e == 0 || rep < 5;
        else
          harvested = e == 0 ? rep < 8 : rep >= 2;
        json record = {{"outcome", harvested ? "harvested" : "unreachable"},
                       {"crop_preset", "lab"},
                       {"stem_error_m", e == 0 ? 0.0 : 0.001 * rep}};
        record["estimate"] = {{"mode", e == 0 ? "oracle" : "perceived"}, {"stem_detected", true}};
        trials.push_back({{"index", cell * kPerCell + rep},
                          {"cell", cell},
                          {"factors",
                           {{"crop.preset", "lab"},
                            {"planner.name", planners[p]},
                            {"stem_estimate.mode+camera.noise", estimates[e]}}},
                          {"record", record}});
      }
  return trials;
}

json Header() {
  return {{"experiment",
           {{"trials_per_cell", kPerCell},
            {"factors",
             json::array({{{"path", "crop.preset"}, {"label", "crop"}, {"levels", {"lab"}}},
                          {{"path", "planner.name"}, {"label", "planner"}, {"levels", {"a", "b"}}},
                          {{"path", "stem_estimate.mode+camera.noise"},
                           {"label", "stem estimate"},
                           {"levels", json::array({json::array({"oracle", "none"}),
                                                   json::array({"perceived", "none"})})}}})}}}};
}

const PairedRow* Find(const Analysis& a, const std::string& stratum) {
  for (const auto& r : a.paired)
    if (r.factor == "stem estimate" && r.stratum == stratum) return &r;
  return nullptr;
}

TEST(Analysis, PairedDifferencePerPlannerMatchesHandCount) {
  const Analysis a = Analyse(Header(), Trials());
  const PairedRow* ra = Find(a, "planner = a");
  ASSERT_NE(ra, nullptr);
  EXPECT_EQ(ra->comparison.pairs, kPerCell);
  EXPECT_EQ(ra->comparison.only_baseline, 5);
  EXPECT_EQ(ra->comparison.only_level, 0);
  EXPECT_DOUBLE_EQ(ra->comparison.difference, -0.5);
  EXPECT_DOUBLE_EQ(ra->comparison.mcnemar_p, 0.0625);
  const PairedRow* rb = Find(a, "planner = b");
  ASSERT_NE(rb, nullptr);
  EXPECT_EQ(rb->comparison.only_baseline, 2);
  EXPECT_EQ(rb->comparison.only_level, 2);
  EXPECT_DOUBLE_EQ(rb->comparison.mcnemar_p, 1.0);
  const PairedRow* all = Find(a, "all");
  ASSERT_NE(all, nullptr);
  EXPECT_EQ(all->comparison.pairs, 2 * kPerCell);
  EXPECT_DOUBLE_EQ(all->comparison.difference, -0.25);
}

TEST(Analysis, AnswerStatesEachPlannersSuccessDifferenceAndPower) {
  const std::string md = Analyse(Header(), Trials()).answer_md;
  EXPECT_NE(md.find("- **a**: oracle/none 100 % (72–100, n = 10); perceived/none 50 % (24–76, "
                    "n = 10), -50 points"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("- **b**: oracle/none 80 %"), std::string::npos) << md;
  EXPECT_NE(md.find("perceived/none 80 % (49–94, n = 10), +0 points"), std::string::npos) << md;
  // The perceived trials' measured errors 0–9 mm: median 4.5 mm, 95th percentile 8.6 mm.
  EXPECT_NE(md.find("error 4.5 / 8.6 mm"), std::string::npos) << md;
  EXPECT_NE(md.find("With at least 10 pairs per planner and level"), std::string::npos) << md;
  // The per-crop table: one row per crop and planner.
  EXPECT_NE(md.find("| lab | a | 100 % | 50 % (-50, p 0.062) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| lab | b | 80 % | 80 % (+0, p 1) |"), std::string::npos) << md;
}

}  // namespace
}  // namespace cropsim::experiment
