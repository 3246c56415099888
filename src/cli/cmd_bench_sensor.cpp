// `cropsim bench sensor`: the stereo sensors' own figures beside the published ones, one run
// (docs/sensors.md): depth RMS on a fronto-parallel plane against Intel's formula, fill rate
// and width of thin rods (edge fattening, break-up), fill on the plants' stems, ms per frame.
#include <algorithm>
#include <cmath>
#include <ctime>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/random.h"
#include "core/scenario.h"
#include "sim/camera_rig.h"
#include "sim/depth_camera.h"
#include "sim/execution.h"
#include "sim/greenhouse.h"
#include "sim/sgbm_matcher.h"
#include "sim/stereo_camera.h"
#include "sim/world.h"
#include "trial/trial.h"

namespace cropsim::cli {
namespace {

struct BenchSensorArgs {
  int frames = 3;  // per distance and rod
  uint64_t seed = 1;
  int timing_frames = 20;
  // The timing's sensors, and whether to skip the plane and rod tables (for profiling one
  // sensor's frames alone).
  std::vector<std::string> sensors = {"none", "gaussian_d435", "d435", "d415", "crops_stereo"};
  bool timing_only = false;
  bool hash = false;  // print a hash of every frame's images, per table and sensor
};

/// FNV-1a over the bytes of every frame a table renders (registered depth, RGB, labels and, for
/// a stereo sensor, both matched images, the matcher's disparities, the refined disparities,
/// the left depth and the gain): two builds that print the same hashes made the same frames.
std::map<std::string, uint64_t>& FrameHashes() {
  static std::map<std::string, uint64_t> hashes;
  return hashes;
}

void HashFrame(const BenchSensorArgs& a, const std::string& table, const sim::DepthCamera& cam,
               const DepthFrame& f) {
  if (!a.hash) return;
  uint64_t h = FrameHashes().try_emplace(table, 0xcbf29ce484222325ull).first->second;
  auto bytes = [&h](const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  };
  auto vec = [&bytes](const auto& v) { bytes(v.data(), v.size() * sizeof(v[0])); };
  vec(f.depth_m), vec(f.rgb), vec(f.labels);
  if (const sim::StereoCamera* st = cam.stereo()) {
    const sim::StereoImages& im = st->images();
    vec(im.left), vec(im.right), vec(im.disparity16), vec(im.disparity_px), vec(im.depth_left_m);
    bytes(&im.gain_dn, sizeof(im.gain_dn));
  }
  FrameHashes()[table] = h;
}

/// CPU time of this thread [ms] (the machine may be shared: wall time would count others).
double ThreadCpuMs() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * t.tv_sec + 1e-6 * t.tv_nsec;
}

RenderPrimitive Wall(double z_m) {
  RenderPrimitive p;
  p.shape = PrimitiveShape::kBox;
  p.half_extents_m = {5, 5, 0.01};
  p.X_WP.translation() = Eigen::Vector3d(0, 0, z_m + 0.01);
  p.material.ir_albedo = 0.5f;
  p.label = {-1, PartKind::kGround, -1};
  return p;
}

RenderPrimitive Rod(double d_m, double z_m) {
  RenderPrimitive p;
  p.shape = PrimitiveShape::kCylinder;
  p.radius_m = 0.5 * d_m;
  p.length_m = 2;
  p.X_WP.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  p.X_WP.translation() = Eigen::Vector3d(0, 0, z_m);
  p.material.ir_albedo = 0.42f;  // a stem's
  p.label = {0, PartKind::kStem, 0};
  return p;
}

RenderGeometry Scene(std::vector<RenderPrimitive> prims) {
  RenderGeometry g;
  g.has_ground = false;
  g.primitives = std::move(prims);
  return g;
}

/// RMS about the least-squares plane and mean depth over the central 200 × 200 px.
void PlaneFigures(const DepthFrame& f, double* rms_m, double* mean_m, double* fill) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> pts;
  for (int v = f.height() / 2 - 100; v < f.height() / 2 + 100; ++v)
    for (int u = f.width() / 2 - 100; u < f.width() / 2 + 100; ++u) {
      const float z = f.depth(u, v);
      if (!std::isfinite(z)) continue;
      const Eigen::Vector3d x(1, u, v);
      A += x * x.transpose();
      b += z * x;
      pts.emplace_back(u, v, z);
    }
  *fill = pts.size() / 40000.0;
  if (pts.size() < 10) return;
  const Eigen::Vector3d c = A.ldlt().solve(b);
  double r2 = 0, sum = 0;
  for (const auto& p : pts) {
    r2 += std::pow(p.z() - c.dot(Eigen::Vector3d(1, p.x(), p.y())), 2);
    sum += p.z();
  }
  *rms_m = std::sqrt(r2 / pts.size());
  *mean_m = sum / pts.size();
}

/// Plane RMS figures from published sources, printed beside ours: {model, z [m], RMS range
/// [mm], source}; a row only with the place it was read (docs/sensors.md "Published
/// figures"). The papers' own tables (Carfagni et al. 2019, Ahn et al. 2019,
/// Halmetschlager-Funek et al. 2019) could not be read; Intel's statements could.
struct PublishedRms {
  NoiseModel model;
  double z_m, lo_mm, hi_mm;
  const char* source;
};
const std::vector<PublishedRms>& PublishedPlaneRms() {
  // Intel support on the 400 Series' depth error: "at 1 meter distance an accuracy of 2.5 mm
  // to 5 mm is expected" (github.com/realsenseai/librealsense/issues/7806, 2020-11-18).
  static const std::vector<PublishedRms> rows = {
      {NoiseModel::kD435, 1.0, 2.5, 5.0, "Intel, librealsense #7806"},
      {NoiseModel::kD415, 1.0, 2.5, 5.0, "Intel, librealsense #7806"},
  };
  return rows;
}

void PlaneTable(const BenchSensorArgs& a) {
  std::cout << "\nPlane (fronto-parallel, central 200x200 px; RMS about the fitted plane, "
               "mean of "
            << a.frames << " frames)\n"
            << "  sensor  z [m]  RMS [mm]  formula [mm]  ratio  bias [mm]  fill   formula at "
               "native res [mm]  published [mm]\n";
  const CameraIntrinsics K;
  for (NoiseModel model : {NoiseModel::kD435, NoiseModel::kD415}) {
    sim::DepthCamera cam(K, sim::NoiseParams::ForModel(model));
    const sim::StereoParams& p = cam.stereo()->params();
    // The published characterisations ran at the native resolution: D435 848 px (f 447 px),
    // D415 1280 px (f 1005 px); the formula there is what they compare with.
    const double f_native = model == NoiseModel::kD435 ? 447.0 : 1005.0;
    for (double z : {0.3, 0.5, 0.7, 1.0}) {
      double rms = 0, mean = 0, fill = 0;
      for (int i = 0; i < a.frames; ++i) {
        Rng rng(DeriveSeed(a.seed, "bench_sensor/plane", 100 * i + static_cast<int>(z * 10)));
        double r = 0, m = 0, fl = 0;
        const DepthFrame f = cam.Render(Scene({Wall(z)}), Eigen::Isometry3d::Identity(), &rng);
        HashFrame(a, std::string("plane ") + sim::NoiseModelName(model), cam, f);
        PlaneFigures(f, &r, &m, &fl);
        rms += r / a.frames, mean += m / a.frames, fill += fl / a.frames;
      }
      const double formula = z * z * p.subpixel_px / (p.focal_px * p.baseline_m);
      std::string published = "  -";
      for (const PublishedRms& r : PublishedPlaneRms())
        if (r.model == model && std::abs(r.z_m - z) < 1e-9) {
          std::ostringstream text;
          text << std::setprecision(2) << "  " << r.lo_mm << "-" << r.hi_mm << " (" << r.source
               << ")";
          published = text.str();
        }
      std::cout << "  " << std::left << std::setw(7) << sim::NoiseModelName(model) << std::right
                << std::fixed << std::setprecision(1) << std::setw(6) << z << std::setprecision(2)
                << std::setw(10) << 1e3 * rms << std::setw(14) << 1e3 * formula << std::setw(7)
                << rms / formula << std::setw(11) << 1e3 * (mean - z) << std::setw(7) << fill
                << std::setw(14) << 1e3 * z * z * p.subpixel_px / (f_native * p.baseline_m)
                << published << "\n";
    }
  }
  std::cout << "  formula: z^2 0.08 / (f B), the subpixel 0.08 Intel's advice (\"best to use about "
               "0.08\": librealsense #3904); published: Intel's statements (docs/sensors.md); "
               "Carfagni et al. 2019 (D415), Ahn et al. 2019 and Halmetschlager-Funek et al. "
               "2019 (D435): their tables not read\n";
}

/// Rod figures on the registered depth: fill (rod-labelled pixels with a depth within 2 cm
/// of the axis) and the apparent width (pixels per row within 2 cm of the axis, × z / f).
void RodTable(const BenchSensorArgs& a) {
  std::cout << "\nRods (vertical, 0.4 m in front of a wall; D435; mean of " << a.frames
            << " frames)\n"
            << "  d [mm]  z [m]  fill   width [mm]  width / d\n";
  const CameraIntrinsics K;
  sim::DepthCamera cam(K, sim::NoiseParams::ForModel(NoiseModel::kD435));
  const uint32_t rod_code = InstanceLabel{0, PartKind::kStem, 0}.Code();
  for (double d : {0.005, 0.010, 0.015}) {
    for (double z : {0.3, 0.5, 0.8}) {
      double fill = 0, width = 0;
      for (int i = 0; i < a.frames; ++i) {
        Rng rng(DeriveSeed(a.seed, "bench_sensor/rod", 1000 * i + static_cast<int>(1e4 * d + z)));
        const DepthFrame f =
            cam.Render(Scene({Wall(z + 0.4), Rod(d, z)}), Eigen::Isometry3d::Identity(), &rng);
        HashFrame(a, "rods d435", cam, f);
        int rod_px = 0, rod_ok = 0, rows = 0, near_px = 0;
        for (int v = 0; v < f.height(); ++v) {
          int n = 0;
          for (int u = 0; u < f.width(); ++u) {
            const size_t k = static_cast<size_t>(v) * f.width() + u;
            const bool near = std::abs(f.depth_m[k] - z) < 0.02;
            n += near;
            if (f.labels[k] == rod_code) ++rod_px, rod_ok += near;
          }
          if (n > 0) ++rows, near_px += n;
        }
        fill += (rod_px ? static_cast<double>(rod_ok) / rod_px : 0) / a.frames;
        width += (rows ? static_cast<double>(near_px) / rows * z / K.fx : 0) / a.frames;
      }
      std::cout << std::fixed << std::setprecision(0) << std::setw(8) << 1e3 * d
                << std::setprecision(1) << std::setw(7) << z << std::setprecision(2) << std::setw(7)
                << fill << std::setprecision(1) << std::setw(12) << 1e3 * width
                << std::setprecision(2) << std::setw(11) << width / d << "\n";
    }
  }
}

/// The lab world: its stems' fill at 0.5 m and the frame time, both on one core.
void PlantAndTiming(const BenchSensorArgs& a) {
  Scenario s = DefaultScenario();
  s.crop = CropPreset("lab");
  s.seed = a.seed;
  const RobotModel robot = trial::LoadTrialRobot(s);
  const Eigen::VectorXd q0 = trial::TrialStartConfiguration(s, robot);
  const SceneSpec scene = sim::GenerateGreenhouse(s.crop, sim::RobotBasePose(s.robot), s.seed);
  sim::World world(scene, robot, q0, sim::WorldOptionsFrom(s.physics));
  const RenderGeometry g = world.ExportRenderGeometry();
  const CameraIntrinsics K;
  // The nearest plant's stem at 1.1 m height, seen from the aisle at 0.5 m.
  const Eigen::Vector3d base = scene.X_WB.translation();
  const auto& plant = *std::min_element(
      scene.plants.begin(), scene.plants.end(), [&](const auto& x, const auto& y) {
        return (x.p_W_base - base.head<2>()).norm() < (y.p_W_base - base.head<2>()).norm();
      });
  const Eigen::Vector3d target(plant.p_W_base.x(), plant.p_W_base.y(), 1.1);
  const Eigen::Vector3d toward = Eigen::Vector3d(base.x() - target.x(), base.y() - target.y(), 0);
  const Eigen::Isometry3d X_WC = sim::LookAtPose(target + 0.5 * toward.normalized(), target);
  std::cout
      << "\nLab world, the nearest stem at 0.5 m (640x480, one core: cv::setNumThreads(1))\n"
      << "  sensor         stem fill  CPU ms/frame (colour + both images + matching; median of "
      << a.timing_frames << " frames; stereo: its phases)\n";
  sim::SetOpenCvThreads(1);
  for (const std::string& name : a.sensors) {
    sim::DepthCamera cam(K, sim::NoiseFromName(name, "--sensors"));
    Rng rng(DeriveSeed(a.seed, "bench_sensor/plant"));
    DepthFrame f;
    cam.Render(g, X_WC, &rng, 0, &f);  // warm-up (allocations, the pattern's cache)
    // Stem fill over all timed frames (each its own noise): one frame's figure swings by
    // 0.1 with a 2 % change of exposure, whole stem segments matching or not.
    int stem = 0, ok = 0;
    // The frame's time and, for a stereo sensor, its phases (median of each over the frames).
    std::vector<std::vector<double>> ms(8);
    // cv::StereoSGBM on each frame's own pair beside the frame's matcher: its time, and the
    // pixels where the two disagree (the frame's matcher must be OpenCV's bit for bit).
    std::vector<double> opencv_ms;
    long differing = 0, compared = 0;
    std::unique_ptr<sim::SgbmMatcher> reference;
    if (cam.stereo())
      reference = std::make_unique<sim::SgbmMatcher>(cam.stereo()->params().Sgbm(),
                                                     sim::SgbmMatcher::Engine::kOpenCv);
    std::vector<int16_t> disp16;
    for (int i = 0; i < a.timing_frames; ++i) {
      const double t0 = ThreadCpuMs();
      cam.Render(g, X_WC, &rng, 0, &f);
      ms[0].push_back(ThreadCpuMs() - t0);
      HashFrame(a, "lab " + name, cam, f);
      for (size_t k = 0; k < f.labels.size(); ++k) {
        if (InstanceLabel::FromCode(f.labels[k]).kind != PartKind::kStem) continue;
        ++stem;
        ok += std::abs(f.depth_m[k] - cam.ideal_depth()[k]) < 0.02;
      }
      if (!cam.stereo()) continue;
      const sim::StereoImages& im = cam.stereo()->images();
      disp16.resize(im.disparity16.size());
      const double r0 = ThreadCpuMs();
      reference->Compute(im.left.data(), im.right.data(), im.width, im.height, disp16.data());
      opencv_ms.push_back(ThreadCpuMs() - r0);
      for (size_t k = 0; k < disp16.size(); ++k) differing += disp16[k] != im.disparity16[k];
      compared += static_cast<long>(disp16.size());
      const sim::StereoTiming& t = im.timing;
      int j = 1;
      for (double x :
           {t.trace_ms, t.light_ms, t.sensor_ms, t.sgbm_ms, t.subpixel_ms, t.register_ms})
        ms[j++].push_back(x);
      ms[7].push_back(t.Total());
    }
    auto median = [](std::vector<double> x) {
      std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
      return x[x.size() / 2];
    };
    std::cout << "  " << std::left << std::setw(15) << name << std::right << std::fixed
              << std::setprecision(2) << std::setw(9) << (stem ? double(ok) / stem : 0)
              << std::setprecision(1) << std::setw(11) << median(ms[0]);
    if (cam.stereo()) {
      std::cout << "   (";
      const char* phase[] = {"trace", "light", "sensor", "sgbm", "subpixel", "register"};
      for (int j = 1; j < 7; ++j)
        std::cout << (j > 1 ? ", " : "") << phase[j - 1] << " " << median(ms[j]);
      std::cout << "; stereo " << median(ms[7]) << ")";
      const bool avx2 = cam.stereo()->images().engine == sim::SgbmMatcher::Engine::kAvx2;
      std::cout << "\n  " << std::setw(15) << ""
                << "  matching: " << (avx2 ? "ours (AVX2) " : "") << median(ms[4])
                << " ms, cv::StereoSGBM " << median(opencv_ms) << " ms on the same pairs; "
                << differing << " of " << compared << " disparities differ";
    }
    std::cout << "\n";
  }
  sim::SetOpenCvThreads(-1);
}

void Run(const BenchSensorArgs& a) {
  std::cout << "cropsim bench sensor (docs/sensors.md): stereo depth by OpenCV's semi-global "
               "matching (on AVX2 ours, bit for bit cv::StereoSGBM's) on "
               "rendered pairs, 640x480 colour camera (f 615 px); imagers 640x480 (D435 f "
               "337 px, D415 f 502.5 px), rendered and matched on the colour camera's footprint\n";
  if (!a.timing_only) {
    PlaneTable(a);
    RodTable(a);
  }
  PlantAndTiming(a);
  for (const auto& [table, h] : FrameHashes())
    std::cout << "frame hash " << table << ": " << std::hex << std::setw(16) << std::setfill('0')
              << h << std::dec << std::setfill(' ') << "\n";
}

}  // namespace

void AddBenchSensorCommand(CLI::App& bench) {
  auto args = std::make_shared<BenchSensorArgs>();
  auto* cmd = bench.add_subcommand(
      "sensor", "the stereo sensors against Intel's formula: plane RMS, thin rods, ms per frame");
  cmd->add_option("--frames", args->frames, "frames per plane distance and rod")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--seed", args->seed, "seed of the frames' noise");
  cmd->add_option("--timing-frames", args->timing_frames, "frames timed per sensor")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--sensors", args->sensors, "the sensors timed on the lab world")->delimiter(',');
  cmd->add_flag("--timing-only", args->timing_only,
                "only the lab world's timing (no plane or rod table)");
  cmd->add_flag("--hash", args->hash,
                "print a hash of every table's frames (depth, images, disparities), to compare "
                "two builds");
  cmd->callback([args] { Run(*args); });
}

}  // namespace cropsim::cli
