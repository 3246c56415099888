#include "planning/planner_config.h"

#include <gtest/gtest.h>

#include <regex>
#include <set>

#include "tests/common/input_error.h"

#include "core/error.h"

namespace cropsim::planning {
namespace {

using cropsim::testing::InputErrorOf;

std::string Emit(const YAML::Node& n) {
  YAML::Emitter e;
  e << n;
  return e.c_str();
}

PlannerConfig Load(const std::string& yaml, const std::string& file = "p.yaml") {
  YamlMap m(YAML::Load(yaml), file);
  return LoadPlannerConfig(m);
}

/// Every leaf of a mapping as "a.b" -> its scalar text.
void Leaves(const YAML::Node& n, const std::string& prefix,
            std::map<std::string, std::string>* out) {
  for (const auto& kv : n) {
    const std::string key = (prefix.empty() ? "" : prefix + ".") + kv.first.Scalar();
    if (kv.second.IsMap())
      Leaves(kv.second, key, out);
    else
      (*out)[key] = kv.second.Scalar();
  }
}

PlannerConfig Awkward() {
  PlannerConfig c;
  c.planner = PlannerKind::kNavigationFunction;
  c.heuristic.entry_radius_m = 1.0 / 7;
  c.heuristic.s_a = 0.1 + 0.2;
  c.heuristic.s_e = 0.55;
  c.heuristic_entry_from_gripper = true;
  c.heuristic_entry_margin_m = 0.012;
  c.navfn.descent.kappa = 6.5;
  c.navfn.descent.goal_tolerance_m = 2e-4;
  c.navfn.descent.max_iterations = 12345;
  c.navfn.stem_margin_m = 0.03;
  c.navfn.include_other_obstacles = true;
  c.navfn_gripper_footprint = true;
  c.navfn.jaw_margin_m = 1.0 / 3 * 0.01;
  c.gripper_check = true;
  c.limits.tcp_speed_max_m_s = 0.3;
  c.ik.integrator = IkIntegrator::kEuler;
  c.ik.saturate_joint_limits = false;
  c.ik.seed = 12345678901234567ULL;
  c.ik.gain_position = 30;
  c.sample_rate_hz = 120;
  c.max_trajectory_samples = 400000;
  c.time_scaling_min_gain = 0.97;
  return c;
}

TEST(PlannerConfigFields, ReadingTheWrittenConfigGivesBackTheOriginal) {
  const PlannerConfig c = Awkward();
  const std::string text = Emit(PlannerConfigToYaml(c));
  const PlannerConfig b = Load(text);
  EXPECT_EQ(b.planner, PlannerKind::kNavigationFunction);
  EXPECT_EQ(b.heuristic.entry_radius_m, 1.0 / 7);
  EXPECT_EQ(b.heuristic.s_a, 0.1 + 0.2);
  EXPECT_EQ(b.heuristic.s_e, 0.55);
  EXPECT_TRUE(b.heuristic_entry_from_gripper);
  EXPECT_EQ(b.heuristic_entry_margin_m, 0.012);
  EXPECT_EQ(b.navfn.descent.kappa, 6.5);
  EXPECT_EQ(b.navfn.descent.goal_tolerance_m, 2e-4);
  EXPECT_EQ(b.navfn.descent.max_iterations, 12345);
  EXPECT_EQ(b.navfn.stem_margin_m, 0.03);
  EXPECT_TRUE(b.navfn.include_other_obstacles);
  EXPECT_TRUE(b.navfn_gripper_footprint);
  EXPECT_EQ(b.navfn.jaw_margin_m, 1.0 / 3 * 0.01);
  EXPECT_TRUE(b.gripper_check);
  EXPECT_EQ(b.limits.tcp_speed_max_m_s, 0.3);
  EXPECT_EQ(b.ik.integrator, IkIntegrator::kEuler);
  EXPECT_FALSE(b.ik.saturate_joint_limits);
  EXPECT_EQ(b.ik.seed, 12345678901234567ULL);
  EXPECT_EQ(b.ik.gain_position, 30);
  EXPECT_EQ(b.sample_rate_hz, 120);
  EXPECT_EQ(b.max_trajectory_samples, 400000);
  EXPECT_EQ(b.time_scaling_min_gain, 0.97);
  EXPECT_EQ(Emit(PlannerConfigToYaml(b)), text);
  // Shortest numbers: 0.55 and 0.3, not 0.55000000000000004 and 0.29999999999999999.
  EXPECT_NE(text.find("s_e: 0.55\n"), std::string::npos) << text;
  EXPECT_NE(text.find("s_a: 0.30000000000000004\n"), std::string::npos) << text;
  EXPECT_NE(text.find("tcp_speed_max_m_s: 0.3\n"), std::string::npos) << text;
  EXPECT_NE(text.find("max_trajectory_samples: 400000\n"), std::string::npos) << text;
  EXPECT_FALSE(std::regex_search(Emit(PlannerConfigToYaml(PlannerConfig{})),
                                 std::regex("(0000000000|9999999999)")));
}

// Each key is tied to its own member: changing one written value and reading the file back
// changes that value, and only that one, in what is written again.
TEST(PlannerConfigFields, EveryKeyReadsIntoItsOwnMember) {
  const YAML::Node defaults = PlannerConfigToYaml(PlannerConfig{});
  std::map<std::string, std::string> base;
  Leaves(defaults, "", &base);
  int checked = 0;
  for (const PlannerConfigBlock& b : PlannerConfigBlocks())
    for (const ConfigField<PlannerConfig>& f : b.fields) {
      const std::string path = (*b.section ? std::string(b.section) + "." : "") + f.key;
      ASSERT_TRUE(base.count(path)) << path;
      const std::string was = base[path];
      std::string now;
      if (!f.choices.empty()) {
        now = f.choices[0] == was ? f.choices[1] : f.choices[0];
      } else if (was == "true" || was == "false") {
        now = was == "true" ? "false" : "true";
      } else {
        const double v = std::stod(was);
        double n = v == 0 ? f.lo + 1e-3 * (f.hi - f.lo) : v * 1.01;
        if (n > f.hi) n = v * 0.99;
        if (std::holds_alternative<FieldRef<PlannerConfig, int>>(f.member) ||
            std::holds_alternative<FieldRef<PlannerConfig, uint64_t>>(f.member))
          n = v + 1;
        now = FormatNumber(n);
      }
      YAML::Node doc = YAML::Clone(defaults);
      if (*b.section)
        doc[b.section][f.key] = now;
      else
        doc[f.key] = now;
      std::map<std::string, std::string> back;
      Leaves(PlannerConfigToYaml(Load(Emit(doc))), "", &back);
      for (const auto& [key, value] : base)
        EXPECT_EQ(back[key], key == path ? now : value) << "changed " << path << " to " << now;
      ++checked;
    }
  EXPECT_EQ(checked, static_cast<int>(base.size()));
}

TEST(PlannerConfigFields, ErrorsNameTheFileTheKeyItsLineAndWhatWasExpected) {
  const std::string yaml =
      "planner: navfn\n"                // line 1
      "navfn:\n"                        // 2
      "  stem_margin_m: 0.02\n"         // 3
      "  kappa: 500\n"                  // 4
      "ik:\n"                           // 5
      "  integrator: midpoint\n"        // 6
      "limits: {min_duration_s: 0}\n";  // 7
  std::string e = InputErrorOf([&] { Load(yaml, "cell.yaml"); });
  EXPECT_NE(e.find("cell.yaml: key 'navfn.kappa' (line 4): value 500 is out of range; expected "
                   "[1, 100]"),
            std::string::npos)
      << e;
  e = InputErrorOf([&] { Load("ik:\n  seed: 3\n  integrator: midpoint\n"); });
  EXPECT_NE(e.find("'ik.integrator' (line 3): value 'midpoint' is not one of: euler, rk4"),
            std::string::npos)
      << e;
  e = InputErrorOf([&] { Load("gripper_check: true\nlimits: {min_duration_s: 0}\n"); });
  EXPECT_NE(e.find("'limits.min_duration_s' (line 2)"), std::string::npos) << e;
  e = InputErrorOf([&] { Load("heuristic:\n  s_e: 0.5\n  s_a: 0.7\n"); });
  EXPECT_NE(e.find("'heuristic.s_a' (line 3): s_a = 0.7 and s_e = 0.5 must satisfy"),
            std::string::npos)
      << e;
  e = InputErrorOf([&] { Load("navfn:\n  footprint: tcp\n  kapa: 3\n"); });
  EXPECT_NE(e.find("unknown key 'navfn.kapa' (line 3)"), std::string::npos) << e;
  e = InputErrorOf([&] { Load("sample_rate_hz: 100\nmax_duration_s: -1\n"); });
  EXPECT_NE(e.find("'max_duration_s' (line 2)"), std::string::npos) << e;
}

TEST(PlannerConfigFields, TheKeyReferenceHasEveryWrittenKeyWithUnitsAndDefault) {
  PlannerConfig d;
  d.navfn_gripper_footprint = true;
  const auto docs = PlannerKeyDocs("planner", d);
  std::map<std::string, std::string> written;
  Leaves(PlannerConfigToYaml(d), "planner", &written);
  written.erase("planner.planner");  // the kind: a scenario's planner.name
  std::set<std::string> documented;
  for (const std::string& line : docs) {
    const std::string key = line.substr(0, line.find("  "));
    EXPECT_TRUE(documented.insert(key).second) << "twice: " << key;
    EXPECT_TRUE(written.count(key)) << "documents an unwritten key: " << key;
    // Every number has its units ("[-]" for ratios).
    if (line.find("  number") != std::string::npos) {
      EXPECT_TRUE(std::regex_search(line, std::regex(R"(\] \[[^\]]+\]  default )"))) << line;
    }
  }
  EXPECT_EQ(documented.size(), written.size());
  auto line = [&](const std::string& key) {
    for (const auto& l : docs)
      if (l.rfind(key + "  ", 0) == 0) return l;
    return std::string();
  };
  EXPECT_NE(line("planner.navfn.kappa").find("number [1, 100] [-]  default 4  "), std::string::npos)
      << line("planner.navfn.kappa");
  EXPECT_NE(line("planner.navfn.footprint").find("tcp|gripper  default gripper"), std::string::npos)
      << line("planner.navfn.footprint");
  EXPECT_NE(line("planner.ik.integrator").find("euler|rk4  default rk4"), std::string::npos);
  EXPECT_NE(line("planner.limits.tcp_speed_max_m_s").find("[m/s]  default 0.25"),
            std::string::npos);
  EXPECT_NE(line("planner.max_trajectory_samples").find("integer [2, 100000000]  default 400000"),
            std::string::npos)
      << line("planner.max_trajectory_samples");
}

TEST(PlannerConfigFields, TheKindKeyCanBeNamedAsTheScenarioNamesIt) {
  const YAML::Node n = PlannerConfigToYaml(Awkward(), "name");
  EXPECT_EQ(n["name"].Scalar(), "navfn");
  EXPECT_FALSE(n["planner"]);
  EXPECT_EQ(n.begin()->first.Scalar(), "name");  // first, as before
}

}  // namespace
}  // namespace cropsim::planning
