// `cropsim bench trial`: wall time of each stage and of a whole oracle-mode trial (lab and
// greenhouse), physics step time (arm alone; arm with a greenhouse row) and real-time factor.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <iomanip>
#include <iostream>

#include "cli/commands.h"
#include "core/scenario.h"
#include "core/version.h"
#include "sim/greenhouse.h"
#include "sim/world.h"
#include "trial/trial.h"

namespace cropsim::cli {
namespace {

struct BenchArgs {
  int lab_trials = 15;
  int greenhouse_trials = 5;
  int steps = 2000;
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void BenchTrials(const std::string& preset, int n, const RobotModel& robot) {
  if (n == 0) return;
  Scenario s = DefaultScenario();
  s.crop = CropPreset(preset);
  trial::TrialOptions o;
  o.robot = &robot;
  std::map<std::string, std::vector<double>> stages;
  std::map<std::string, int> outcomes;
  for (int i = 0; i < n; ++i) {
    s.seed = 1 + i;
    const nlohmann::json r = trial::RunTrial(s, o);
    ++outcomes[r["outcome"].get<std::string>()];
    for (const auto& [k, v] : r["timings_s"].items()) stages[k].push_back(v.get<double>());
  }
  std::cout << "oracle " << preset << " trial (" << n
            << " seeds, heuristic planner), median wall time [ms]:\n";
  for (const char* k : {"scene", "build", "settle", "plan", "approach", "carry", "total"})
    if (stages.count(k))
      std::cout << "  " << std::left << std::setw(10) << k << std::right << std::setw(10)
                << std::fixed << std::setprecision(2) << 1e3 * Median(stages[k])
                << (std::string(k) == "total" && preset == "lab" ? "   (goal: <= 300 ms)" : "")
                << "   [" << stages[k].size() << " trials]\n";
  double sum = 0;
  for (double v : stages["total"]) sum += v;
  std::cout << "  mean total " << std::setprecision(2) << 1e3 * sum / n << " ms\n  outcomes:";
  for (const auto& [k, v] : outcomes) std::cout << " " << k << " " << v;
  std::cout << "\n";
}

// FNV-1a over the bytes of every body's pose and velocity and the arm's joints after the
// row's steps: two rows (or two binaries) with the same digest stepped bit for bit alike.
uint64_t StateDigest(const sim::World& world) {
  const sim::WorldState s = world.SaveState();
  uint64_t h = 14695981039346656037ull;
  auto add = [&h](const std::vector<double>& v) {
    for (double x : v) {
      unsigned char b[sizeof x];
      std::memcpy(b, &x, sizeof x);
      for (unsigned char c : b) h = (h ^ c) * 1099511628211ull;
    }
  };
  add(s.bodies);
  add(s.arm_q);
  add(s.arm_qdot);
  return h;
}

void BenchSteps(const std::string& label, const SceneSpec& scene, const RobotModel& robot,
                int steps, bool sleeping, double goal_ms, bool bullets_narrowphase = false) {
  sim::WorldOptions wo;
  wo.allow_sleeping = sleeping;
  wo.skip_separated_pairs = wo.lean_compound_pairs = !bullets_narrowphase;
  sim::World world(scene, robot, trial::BuiltInReadyPose(), wo);
  world.SetJointTargets(trial::BuiltInReadyPose(), Eigen::VectorXd::Zero(robot.dof()));
  // Two halves: plants settling (all awake), then at rest (untouched islands asleep). Each
  // half is timed in blocks of 50 steps; the median block is robust to other load on the
  // machine, the mean is the plain average.
  double half_ms[2], mean_ms = 0;
  std::vector<double> blocks;
  constexpr int kBlock = 50;
  for (int h = 0; h < 2; ++h) {
    std::vector<double> half;
    for (int done = 0; done < steps / 2; done += kBlock) {
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < kBlock; ++i)
        if (!world.Step())
          throw std::runtime_error(label + ": the simulation diverged (" + *world.diverged() + ")");
      half.push_back(1e3 *
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() /
                     kBlock);
    }
    half_ms[h] = Median(half);
    for (double b : half) mean_ms += b / (2 * half.size());
    blocks.insert(blocks.end(), half.begin(), half.end());
  }
  const double step_ms = Median(blocks);
  std::cout << "  " << std::left << std::setw(40) << label << std::right << std::fixed
            << std::setprecision(4) << std::setw(8) << step_ms << " ms/step median (mean "
            << mean_ms << "; halves " << half_ms[0] << ", " << half_ms[1] << ")  real-time factor "
            << std::setprecision(0) << world.dt_s() * 1e3 / step_ms << "x  (" << world.body_count()
            << " bodies, " << world.awake_body_count() << " awake at the end, "
            << world.constraint_count() << " constraints; goal <= " << std::setprecision(1)
            << goal_ms << " ms)\n  " << std::string(40, ' ') << " state digest " << std::hex
            << std::setw(16) << std::setfill('0') << StateDigest(world) << std::dec
            << std::setfill(' ') << "\n";
}

void Run(const BenchArgs& a) {
  const RobotModel robot = BuiltInArm();
  std::cout << "cropsim bench trial (" << cropsim::GitRevision() << ", one thread)\n";
  std::cout << "physics step at 240 Hz, " << a.steps
            << " steps from build, arm holding its ready pose:\n";
  SceneSpec empty;
  BenchSteps("arm alone", empty, robot, a.steps, true, 0.1);
  Scenario s = DefaultScenario();
  s.crop = CropPreset("greenhouse");
  const SceneSpec row = sim::GenerateGreenhouse(s.crop, sim::RobotBasePose(s.robot), s.seed);
  BenchSteps("arm + greenhouse row (sleeping allowed)", row, robot, a.steps, true, 0.5);
  BenchSteps("arm + greenhouse row (no sleeping)", row, robot, a.steps, false, 0.5);
  // The same row through Bullet's own narrowphase (every box-overlapping convex pair through
  // GJK, Bullet's compound–compound algorithm): its digest must equal the row's above.
  BenchSteps("  the same, Bullet's own narrowphase", row, robot, a.steps, false, 0.5, true);
  s.crop = CropPreset("lab");
  const SceneSpec lab = sim::GenerateGreenhouse(s.crop, sim::RobotBasePose(s.robot), s.seed);
  BenchSteps("arm + lab plant (no sleeping)", lab, robot, a.steps, false, 0.5);
  BenchTrials("lab", a.lab_trials, robot);
  BenchTrials("greenhouse", a.greenhouse_trials, robot);
}

}  // namespace

void AddBenchTrialCommand(CLI::App& bench) {
  auto args = std::make_shared<BenchArgs>();
  auto* cmd = bench.add_subcommand("trial", "Trial stages, whole trials, physics step time");
  // CLI::PositiveNumber's message prints the double range ("0 to 1.79769e308..."); a Range
  // names the bounds a user can type.
  cmd->add_option("--lab-trials", args->lab_trials, "lab trials to time (0: none)")
      ->check(CLI::Range(0, 100000));
  cmd->add_option("--greenhouse-trials", args->greenhouse_trials,
                  "greenhouse trials to time (0: none)")
      ->check(CLI::Range(0, 100000));
  cmd->add_option("--steps", args->steps, "physics steps per step-time figure")
      ->check(CLI::Range(100, 10000000));
  cmd->callback([args] { Run(*args); });
}

}  // namespace cropsim::cli
