// End-to-end: `cropsim plan` and `cropsim figures` run as a user would.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cmath>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;

struct CliRun {
  int code = -1;
  std::string output;
};

CliRun Cropsim(const std::string& args) {
  const fs::path log =
      fs::temp_directory_path() / ("cropsim_plan_cli_" + std::to_string(::getpid()) + ".log");
  const std::string cmd = std::string(CROPSIM_BINARY) + " " + args + " > " + log.string() + " 2>&1";
  CliRun r;
  const int status = std::system(cmd.c_str());
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  r.output = ss.str();
  fs::remove(log);
  return r;
}

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

const std::string kScenes = std::string(CROPSIM_SOURCE_DIR) + "/planning/scenes/";

TEST(CropsimPlan, WritesCsvJsonAndTopViewAndPrintsTheSummary) {
  const fs::path out = TempDir("cropsim_plan");
  const CliRun r = Cropsim("plan --scene " + kScenes +
                           "front.yaml --planner navfn --rate 200 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* key : {"path length", "duration", "min distance to stem axis", "max joint speed",
                          "feasibility:", "feasible", "planning time"})
    EXPECT_NE(r.output.find(key), std::string::npos) << key << "\n" << r.output;
  ASSERT_TRUE(fs::exists(out / "topview.png"));
  EXPECT_GT(fs::file_size(out / "topview.png"), 10000u);

  std::ifstream csv(out / "path.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header, "s,t,x,y,z,alpha,beta,gamma,q1,q2,q3,q4,q5,q6,q7,q8,q9");
  int rows = 0;
  std::string last;
  double chord_length_m = 0;  // the TCP path length summed over the CSV's samples
  std::vector<double> prev;
  while (std::getline(csv, line)) {
    ++rows;
    last = line;
    std::stringstream cells(line);
    std::vector<double> row;
    for (std::string cell; std::getline(cells, cell, ',');) row.push_back(std::stod(cell));
    if (!prev.empty())
      chord_length_m += std::hypot(row[2] - prev[2], row[3] - prev[3], row[4] - prev[4]);
    prev = row;
  }
  std::ifstream js(out / "path.json");
  const nlohmann::json j = nlohmann::json::parse(js);
  EXPECT_EQ(j["planner"], "navfn");
  EXPECT_EQ(j["status"], "success");
  const double T = j["metrics"]["duration_s"];
  EXPECT_EQ(rows, static_cast<int>(std::ceil(T * 200 - 1e-9)) + 1) << "one row per 5 ms sample";
  EXPECT_EQ(j["samples"]["t"].size(), static_cast<size_t>(rows));
  EXPECT_EQ(j["samples"]["q"][0].size(), 9u);
  // The last row ends at s = 1, on the fruit centre.
  std::stringstream ls(last);
  std::vector<double> v;
  for (std::string cell; std::getline(ls, cell, ',');) v.push_back(std::stod(cell));
  ASSERT_EQ(v.size(), 17u);
  EXPECT_NEAR(v[0], 1.0, 1e-12);
  EXPECT_NEAR(v[2], 0.89, 1e-9);
  EXPECT_NEAR(v[3], 0.03, 1e-9);
  EXPECT_NEAR(v[4], 0.95, 1e-9);
  // The metrics agree with the samples: the path length (from 4001 samples of s) and the
  // chord sum of the 200 Hz rows differ by the chords' shortfall only; the fastest joint is
  // one of the CSV's joints; the wall-clock times are there (plan.json, not a record).
  const nlohmann::json& m = j["metrics"];
  EXPECT_NEAR(m["path_length_m"].get<double>(), chord_length_m, 1e-3 * chord_length_m);
  EXPECT_NE(header.find(std::string(",") + m["max_joint_speed_joint"].get<std::string>()),
            std::string::npos);
  EXPECT_GT(m["planning_time_s"].get<double>(), 0);
  EXPECT_GT(m["min_obstacle_clearance_m"].get<double>(), 0);  // the other stems and fruit
  fs::remove_all(out);
}

TEST(CropsimPlan, BadSceneIsAnInputErrorNamingTheKey) {
  const fs::path dir = TempDir("cropsim_plan_bad");
  fs::create_directories(dir);
  std::ofstream(dir / "s.yaml") << "tcp_start: [0.6, -0.1, 0.9, 0, 0, 0]\nfruit: {center_m: [0.95, "
                                   "0.02, 0.9], radius_m: 0.04}\n"
                                   "stem: {point_m: [0.95, 0.02, 0], radius_m: 0.006}\n";
  const CliRun r = Cropsim("plan --scene " + (dir / "s.yaml").string() +
                           " --planner heuristic --out " + (dir / "o").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("s.yaml: inconsistent scene: the goal (fruit centre (0.95, 0.02, 0.9)) "
                          "is inside the stem"),
            std::string::npos)
      << r.output;
  fs::remove_all(dir);
}

TEST(CropsimFigures, WritesThePapersPlanningFigures) {
  const fs::path out = TempDir("cropsim_figures");
  const CliRun r = Cropsim("figures --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f :
       {"fig4_heuristic.png", "fig5_navigation_function.png", "fig6_navfn_paths.png"}) {
    ASSERT_TRUE(fs::exists(out / f)) << f;
    EXPECT_GT(fs::file_size(out / f), 20000u) << f;
  }
  std::ifstream js(out / "fig4_heuristic.json");
  const nlohmann::json j = nlohmann::json::parse(js);
  EXPECT_EQ(j["entry_radius_m"], 0.1);
  EXPECT_EQ(j["goals"].size(), 8u);
  EXPECT_NE(r.output.find("total TCP swept area"), std::string::npos) << r.output;
  fs::remove_all(out);
}

}  // namespace
