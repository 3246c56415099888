// `cropsim bench perception`: seeded rendered frames of settled lab and greenhouse worlds
// (every sensor of --sensors: none, the per-pixel gaussian_d435 and the stereo d435, d415 and
// crops_stereo; camera 0.35–0.7 m from the target's stem, from the aisle side), our pipeline,
// perception.method pcl (from the frame, as ours) and two peers (PCL's recipe, CGAL's Efficient
// RANSAC) on our points, scored against the render geometry's truth: stem detection and axis error
// at the fruit's height, radius error, fruit detection and centre error, association, CPU time per
// frame.
#include <algorithm>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>

#include "cli/commands.h"
#include "core/error.h"
#include "core/random.h"
#include "core/scenario.h"
#include "perception/io.h"
#include "perception/peers/peers.h"
#include "perception/pipeline.h"
#include "sim/camera_rig.h"
#include "sim/depth_camera.h"
#include "sim/execution.h"
#include "sim/greenhouse.h"
#include "sim/stereo_camera.h"
#include "sim/world.h"
#include "trial/trial.h"

namespace cropsim::cli {
namespace {

/// This thread's CPU time [s] (the machine may be shared).
double CpuNow() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

struct BenchPerceptionArgs {
  int worlds = 4;  // settled worlds per preset
  int views = 15;  // target views per world (each rendered with both noise models)
  uint64_t seed = 1;
  bool peers = true;
  // The methods run on every frame: ours, pcl (perception.method pcl), pcl_recipe, cgal_ransac.
  std::vector<std::string> methods{"ours", "pcl", "pcl_recipe", "cgal_ransac"};
  std::vector<std::string> pcl_set;  // KEY=VALUE of PclMethodOptions, for tuning
  std::string misses;  // folder for overlays of frames where ours missed the target's stem
  // The sensors each view is rendered with: per-pixel and stereo models (docs/sensors.md).
  std::vector<std::string> sensors{"none", "gaussian_d435", "d435", "d415", "crops_stereo"};
};

/// The truth around one target fruit, from the render geometry.
struct Truth {
  int plant = -1;
  Eigen::Vector3d p_W_fruit = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_W_axis = Eigen::Vector3d::Zero();  // stem axis at the fruit's height
  double stem_radius_m = 0;
  Eigen::Vector3d p_W_camera = Eigen::Vector3d::Zero();
};

bool StemAxisAt(const RenderGeometry& g, int plant, double z, Eigen::Vector3d* p, double* r) {
  double best = 1e300;
  for (const RenderPrimitive& q : g.primitives) {
    if (q.label.kind != PartKind::kStem || q.label.plant != plant) continue;
    const Eigen::Vector3d d = q.X_WP.linear().col(2), c = q.X_WP.translation();
    if (std::abs(d.z()) < 1e-6) continue;
    const double t = (z - c.z()) / d.z();
    const double out = std::max(0.0, std::abs(t) - q.length_m / 2);
    if (out < best) {
      best = out;
      *p = c + t * d;
      *r = q.radius_m;
    }
  }
  return best < 0.05;
}

struct Score {
  int frames = 0, frames_visible = 0;
  int stems = 0, stems_visible = 0;
  std::vector<double> axis_mm, radius_mm, fruit_mm, cpu_ms;
  // The axis error's component along the horizontal view direction (+: behind the true axis).
  std::vector<double> along_mm;
  int fruits = 0, assoc_eval = 0, assoc_ok = 0;
};

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double i = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(i)), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (i - lo) * (v[hi] - v[lo]);
}

/// One frame's stage times [ms], appended per stage name.
void AddStageTimes(const perception::StageTimings& t,
                   std::map<std::string, std::vector<double>>* stage_ms) {
  (*stage_ms)["cloud"].push_back(t.cloud_ms);
  (*stage_ms)["normals"].push_back(t.normals_ms);
  (*stage_ms)["segmentation"].push_back(t.segmentation_ms);
  (*stage_ms)["stems"].push_back(t.stems_ms);
  (*stage_ms)["fruits"].push_back(t.fruits_ms);
  (*stage_ms)["association"].push_back(t.association_ms);
}

/// What Tally found of the target.
struct Outcome {
  bool stem_found = false;
  bool association_wrong = false;  // fruit and stem found, the fruit tied to another stem
};

Outcome Tally(const perception::PerceivedScene& s, const Truth& t, bool visible, double cpu_ms,
              Score* sc) {
  Outcome out;
  ++sc->frames;
  sc->frames_visible += visible;
  sc->cpu_ms.push_back(cpu_ms);
  int stem = -1;
  double best = 0.02;
  for (size_t i = 0; i < s.stems.size(); ++i) {
    const double d = (s.stems[i].AxisPointAtHeight(t.p_W_fruit.z()) - t.p_W_axis).head<2>().norm();
    if (d < best) {
      best = d;
      stem = static_cast<int>(i);
    }
  }
  if (stem >= 0) {
    ++sc->stems;
    sc->stems_visible += visible;
    sc->axis_mm.push_back(1000 * best);
    const Eigen::Vector2d view = (t.p_W_axis - t.p_W_camera).head<2>().normalized();
    sc->along_mm.push_back(
        1000 * (s.stems[stem].AxisPointAtHeight(t.p_W_fruit.z()) - t.p_W_axis).head<2>().dot(view));
    sc->radius_mm.push_back(
        1000 * std::abs(s.stems[stem].PieceAtHeight(t.p_W_fruit.z()).radius_m - t.stem_radius_m));
  }
  int fruit = -1;
  double fbest = 0.025;
  for (size_t i = 0; i < s.fruits.size(); ++i) {
    const double d = (s.fruits[i].p_W_center - t.p_W_fruit).norm();
    if (d < fbest) {
      fbest = d;
      fruit = static_cast<int>(i);
    }
  }
  if (fruit >= 0) {
    ++sc->fruits;
    sc->fruit_mm.push_back(1000 * fbest);
    if (stem >= 0) {
      ++sc->assoc_eval;
      sc->assoc_ok += s.fruits[fruit].stem == stem;
      out.association_wrong = s.fruits[fruit].stem != stem;
    }
  }
  out.stem_found = stem >= 0;
  return out;
}

/// What the bench gathers over all frames.
struct Tallies {
  std::map<std::string, std::map<std::string, Score>> scores;  // method → preset/noise → score
  std::map<std::string, std::vector<double>> stage_ms;         // ours, CPU time per stage
  std::map<std::string, std::vector<double>> pcl_stage_ms;     // perception.method pcl
  std::vector<perception::PieceFigures> pieces;                // ours vs PCL's pieces, per frame
  int frames = 0;
};

/// A world of the bench, settled as a trial's is before it looks. The world refers to the
/// scene and the robot: filled in place, never moved.
struct BenchWorld {
  Scenario s;
  RobotModel robot;
  SceneSpec scene;
  std::unique_ptr<sim::World> world;
};

/// World wi of the preset, settled; false (with a note) where it diverged.
bool SettleBenchWorld(const std::string& preset, int wi, uint64_t seed, BenchWorld* out) {
  Scenario& s = out->s;
  s = DefaultScenario();
  s.crop = CropPreset(preset);
  s.seed = DeriveSeed(seed, "bench_perception/" + preset, wi) % 1000000;
  out->robot = trial::LoadTrialRobot(s);
  const Eigen::VectorXd q0 = trial::TrialStartConfiguration(s, out->robot);
  out->scene = sim::GenerateGreenhouse(s.crop, sim::RobotBasePose(s.robot), s.seed);
  out->world =
      std::make_unique<sim::World>(out->scene, out->robot, q0, sim::WorldOptionsFrom(s.physics));
  sim::SettleToRestOptions so;
  so.min_s = s.physics.settle_s;
  so.max_s = std::max(so.max_s, s.physics.settle_s);
  if (!sim::SettleToRest(*out->world, q0, so).ok) {
    std::cerr << "bench perception: " << preset << " world " << wi << " diverged; skipped\n";
    return false;
  }
  return true;
}

/// One view: a target fruit drawn from fruits and the camera drawn around its stem, with rng.
/// False (after the fruit's draw only) where its stem's axis is not found at its height.
bool DrawView(const RenderGeometry& g, const std::vector<const RenderPrimitive*>& fruits,
              const Eigen::Vector3d& base, Rng* rng, Truth* t, Eigen::Isometry3d* X_WC) {
  const RenderPrimitive& fp = *fruits[rng->UniformInt(fruits.size())];
  t->plant = fp.label.plant;
  t->p_W_fruit = fp.X_WP.translation();
  if (!StemAxisAt(g, t->plant, t->p_W_fruit.z(), &t->p_W_axis, &t->stem_radius_m)) return false;
  // Camera: from the aisle side (towards the robot base), ±40° in azimuth, −10°..+35°
  // in elevation, 0.35–0.7 m from the stem axis at the fruit's height.
  Eigen::Vector2d toward = (base - t->p_W_axis).head<2>();
  const double az = std::atan2(toward.y(), toward.x()) + rng->Uniform(-0.7, 0.7);
  const double el = rng->Uniform(-0.17, 0.6), dist = rng->Uniform(0.35, 0.7);
  const Eigen::Vector3d look = 0.5 * (t->p_W_axis + t->p_W_fruit);
  const Eigen::Vector3d cam =
      t->p_W_axis + dist * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                           -std::sin(el));
  *X_WC = sim::LookAtPose(cam, look);
  t->p_W_camera = cam;
  return true;
}

/// Visibility of the stem near the fruit (±5 cm): of the pixels of the stem rendered alone
/// (fa), at least a third show it in the frame f.
bool StemVisible(const DepthFrame& fa, const DepthFrame& f, const Eigen::Isometry3d& X_WC,
                 const CameraIntrinsics& K, const Truth& t) {
  int seen = 0, all = 0;
  for (size_t k = 0; k < fa.labels.size(); ++k) {
    if (!std::isfinite(fa.depth_m[k])) continue;
    const int u = static_cast<int>(k % K.width), v = static_cast<int>(k / K.width);
    const Eigen::Vector3d p = X_WC * (K.Ray(u, v) * static_cast<double>(fa.depth_m[k]));
    if (std::abs(p.z() - t.p_W_fruit.z()) > 0.05) continue;
    ++all;
    const InstanceLabel l = InstanceLabel::FromCode(f.labels[k]);
    seen += l.kind == PartKind::kStem && l.plant == t.plant;
  }
  return all > 0 && 3 * seen >= all;
}

/// Where one frame comes from, for the tallies' cell and the misses' file names.
struct FrameId {
  std::string preset, noise;
  int wi = 0, vi = 0;
  uint64_t seed = 0;  // the world's scenario seed (the peers' seed is seed + vi)
};

/// What one frame holds of the target's stem within ±5 cm of the fruit's height, stage by
/// stage: the pixels that show it (labels), their depth against the truth, their colour class,
/// the surface points that come out of the frame near its axis and their normals. Written for
/// each miss into MISSES/misses.txt: it says which stage lost the stem.
struct StemTrace {
  int px = 0;                 // pixels labelled the target's stem
  int px_valid = 0;           // ... with a depth
  int px_near = 0;            // ... within 5 mm of the true depth
  int px_green = 0;           // ... of the green colour class
  double depth_err_mm = NAN;  // median (depth − true depth) of the valid ones
  int pts = 0;                // surface points within r + 8 mm of the true axis
  int pts_green = 0;          // ... green
  int pts_candidates = 0;     // ... green with a near-horizontal normal (stem candidates)
  double radial_mm = NAN;     // median (distance to the true axis − r)
  double radial_iqr_mm = NAN;
  double normal_deg = NAN;  // median angle of the candidates' normals from the true radial
  double nearest_mm = NAN;  // nearest found stem's axis at the fruit's height
};

StemTrace TraceStem(const DepthFrame& f, const DepthFrame& truth,
                    const std::vector<perception::SurfacePoint>& pts,
                    const perception::PerceivedScene& scene, const perception::PipelineOptions& o,
                    const Truth& t) {
  StemTrace tr;
  const CameraIntrinsics& K = f.intrinsics;
  std::vector<double> err;
  const std::vector<uint8_t> cls =
      f.rgb.empty()
          ? std::vector<uint8_t>(f.depth_m.size(), perception::SurfacePoint::kUnknown)
          : perception::ColourClasses(f.rgb.data(), static_cast<int>(f.depth_m.size()), o);
  for (size_t k = 0; k < truth.labels.size(); ++k) {
    const InstanceLabel l = InstanceLabel::FromCode(truth.labels[k]);
    if (l.kind != PartKind::kStem || l.plant != t.plant) continue;
    const int u = static_cast<int>(k % K.width), v = static_cast<int>(k / K.width);
    const double zt = truth.depth_m[k];
    const Eigen::Vector3d p = f.X_WC * (K.Ray(u, v) * zt);
    if (std::abs(p.z() - t.p_W_fruit.z()) > 0.05) continue;
    ++tr.px;
    tr.px_green += cls[k] == perception::SurfacePoint::kGreen;
    if (!std::isfinite(f.depth_m[k])) continue;
    ++tr.px_valid;
    err.push_back(1000 * (f.depth_m[k] - zt));
    tr.px_near += std::abs(f.depth_m[k] - zt) < 0.005;
  }
  tr.depth_err_mm = Quantile(err, 0.5);
  const double max_nz = std::sin(std::min(1.2, o.stem_max_tilt_rad + 0.35));
  std::vector<double> radial, angle;
  for (const perception::SurfacePoint& sp : pts) {
    if (std::abs(sp.p_W.z() - t.p_W_fruit.z()) > 0.05) continue;
    const Eigen::Vector2d off = (sp.p_W - t.p_W_axis).head<2>();
    if (off.norm() > t.stem_radius_m + 0.008) continue;
    ++tr.pts;
    radial.push_back(1000 * (off.norm() - t.stem_radius_m));
    if (sp.cls != perception::SurfacePoint::kGreen) continue;
    ++tr.pts_green;
    if (sp.n_W.squaredNorm() < 0.5 || std::abs(sp.n_W.z()) >= max_nz) continue;
    ++tr.pts_candidates;
    const Eigen::Vector2d nh = sp.n_W.head<2>();
    if (nh.norm() > 1e-6 && off.norm() > 1e-6)
      angle.push_back(180 / M_PI *
                      std::acos(std::clamp(nh.normalized().dot(off.normalized()), -1.0, 1.0)));
  }
  tr.radial_mm = Quantile(radial, 0.5);
  tr.radial_iqr_mm = Quantile(radial, 0.75) - Quantile(radial, 0.25);
  tr.normal_deg = Quantile(angle, 0.5);
  for (const perception::PerceivedStem& s : scene.stems) {
    const double d = 1000 * (s.AxisPointAtHeight(t.p_W_fruit.z()) - t.p_W_axis).head<2>().norm();
    if (!(d >= tr.nearest_mm)) tr.nearest_mm = d;
  }
  return tr;
}

std::ostream& operator<<(std::ostream& out, const StemTrace& tr) {
  return out << std::setprecision(1) << std::fixed << "px " << tr.px << " valid " << tr.px_valid
             << " near5mm " << tr.px_near << " green " << tr.px_green << " depth_err_med "
             << tr.depth_err_mm << " mm | pts " << tr.pts << " green " << tr.pts_green
             << " candidates " << tr.pts_candidates << " radial_med " << tr.radial_mm << " iqr "
             << tr.radial_iqr_mm << " mm normal_med " << tr.normal_deg << " deg | nearest stem "
             << tr.nearest_mm << " mm";
}

/// Whether a.methods lists m.
bool Runs(const BenchPerceptionArgs& a, const char* m) {
  return std::find(a.methods.begin(), a.methods.end(), m) != a.methods.end();
}

/// Every method of a.methods on frame f, timed and tallied into tallies; an overlay of ours
/// (of pcl: pcl_*.png) into a.misses where it missed a visible stem or tied the fruit to
/// another one, with the depth overlay and the trace of a miss (truth_frame: the noise-free
/// render; null without a.misses). True where ours or pcl missed a visible stem.
bool RunMethods(const BenchPerceptionArgs& a, const perception::Pipeline& pipeline,
                const perception::Pipeline& pcl_pipeline, const std::vector<DepthFrame>& frame_list,
                const Truth& t, bool visible, const FrameId& id, const DepthFrame* truth_frame,
                Tallies* tallies) {
  const perception::PipelineOptions& po = pipeline.options();
  const DepthFrame& f = frame_list[0];
  const std::string cell = id.preset + "/" + id.noise;
  double c0 = CpuNow();
  const perception::PerceivedScene ours = pipeline.Run(frame_list);
  const double ours_ms = 1e3 * (CpuNow() - c0);
  const Outcome oc = Tally(ours, t, visible, ours_ms, &tallies->scores["ours"][cell]);
  bool missed = !oc.stem_found && visible;
  const std::string frame_name =
      id.preset + "_" + id.noise + "_" + std::to_string(id.wi) + "_" + std::to_string(id.vi);
  if (((!oc.stem_found && visible) || oc.association_wrong) && !a.misses.empty()) {
    std::filesystem::create_directories(a.misses);
    const std::vector<perception::SurfacePoint> pts = pipeline.FramePoints(f, nullptr);
    perception::WriteOverlayPng(
        a.misses + "/" + (oc.association_wrong ? "assoc_" : "") + frame_name + ".png", &f, pts,
        ours);
    if (!oc.stem_found && truth_frame) {
      // The depth in grey (the overlay draws depth where there is no colour) and the trace.
      DepthFrame depth_only = f;
      depth_only.rgb.clear();
      perception::WriteOverlayPng(a.misses + "/" + frame_name + "_depth.png", &depth_only, pts,
                                  ours);
      std::ofstream(a.misses + "/misses.txt", std::ios::app)
          << frame_name << " ours: " << TraceStem(f, *truth_frame, pts, ours, po, t) << "\n";
    }
  }
  AddStageTimes(ours.timings, &tallies->stage_ms);
  ++tallies->frames;
  if (Runs(a, "pcl")) {
    tallies->pieces.push_back(perception::ComparePieces(f, po));
    c0 = CpuNow();
    const perception::PerceivedScene pm = pcl_pipeline.Run(frame_list);
    const Outcome po_out =
        Tally(pm, t, visible, 1e3 * (CpuNow() - c0), &tallies->scores["pcl"][cell]);
    AddStageTimes(pm.timings, &tallies->pcl_stage_ms);
    missed |= !po_out.stem_found && visible;
    if (!po_out.stem_found && visible && !a.misses.empty()) {
      std::filesystem::create_directories(a.misses);
      const std::vector<perception::SurfacePoint> pts = pipeline.FramePoints(f, nullptr);
      perception::WriteOverlayPng(a.misses + "/pcl_" + frame_name + ".png", &f, pts, pm);
      if (truth_frame)
        std::ofstream(a.misses + "/misses.txt", std::ios::app)
            << frame_name << " pcl: " << TraceStem(f, *truth_frame, pts, pm, po, t) << "\n";
    }
  }
  if (!Runs(a, "pcl_recipe") && !Runs(a, "cgal_ransac")) return missed;
  const std::vector<perception::SurfacePoint> pts = pipeline.FramePoints(f, nullptr);
  c0 = CpuNow();
  const perception::peers::PeerInput in = perception::peers::MakePeerInput(pts, po);
  const double prep_ms = 1e3 * (CpuNow() - c0);
  if (Runs(a, "pcl_recipe")) {
    c0 = CpuNow();
    const perception::PerceivedScene pcl = perception::peers::PclRecipe(in, po, id.seed + id.vi);
    Tally(pcl, t, visible, prep_ms + 1e3 * (CpuNow() - c0), &tallies->scores["pcl_recipe"][cell]);
  }
  if (Runs(a, "cgal_ransac")) {
    c0 = CpuNow();
    const perception::PerceivedScene cgal =
        perception::peers::CgalEfficientRansac(in, po, id.seed + id.vi);
    Tally(cgal, t, visible, prep_ms + 1e3 * (CpuNow() - c0), &tallies->scores["cgal_ransac"][cell]);
  }
  return missed;
}

/// A miss's stereo images as PGM: the matched left and right images side by side (_ir.pgm)
/// and the disparity (_disparity.pgm, 0 where the matching gave none, brighter = nearer); into
/// misses.txt the exposure's gain and what lies nearer than 0.3 m to each imager (from the
/// labels of a clean render at the imager's pose, with the colour camera's intrinsics).
void WriteStereoImages(const std::string& stem, const sim::StereoCamera& stereo,
                       const Eigen::Isometry3d& X_WC, const RenderGeometry& g,
                       sim::DepthCamera* clean) {
  const sim::StereoImages& im = stereo.images();
  const int W = im.width, H = im.height;
  std::ofstream ir(stem + "_ir.pgm", std::ios::binary);
  ir << "P5\n" << 2 * W << " " << H << "\n255\n";
  for (int v = 0; v < H; ++v) {
    ir.write(reinterpret_cast<const char*>(&im.left[static_cast<size_t>(v) * W]), W);
    ir.write(reinterpret_cast<const char*>(&im.right[static_cast<size_t>(v) * W]), W);
  }
  float dmax = 1;
  for (float d : im.disparity_px)
    if (std::isfinite(d)) dmax = std::max(dmax, d);
  std::ofstream disp(stem + "_disparity.pgm", std::ios::binary);
  disp << "P5\n" << W << " " << H << "\n255\n";
  for (float d : im.disparity_px)
    disp.put(static_cast<char>(
        std::isfinite(d) ? std::clamp(static_cast<int>(255 * d / dmax), 1, 255) : 0));
  std::ofstream txt(std::filesystem::path(stem).parent_path() / "misses.txt", std::ios::app);
  txt << std::filesystem::path(stem).filename().string() << " stereo: gain " << im.gain_dn
      << " DN;";
  for (int side = 0; side < 2; ++side) {
    Eigen::Isometry3d X_WI = stereo.LeftPose(X_WC);
    if (side) X_WI = X_WI * Eigen::Translation3d(stereo.params().baseline_m, 0, 0);
    const DepthFrame n = clean->Render(g, X_WI, nullptr);
    std::map<std::string, int> pixels;  // kind/plant → pixels nearer than 0.3 m
    double z_min = INFINITY;
    for (size_t k = 0; k < n.depth_m.size(); ++k) {
      if (!(n.depth_m[k] < 0.3)) continue;
      z_min = std::min<double>(z_min, n.depth_m[k]);
      const InstanceLabel l = InstanceLabel::FromCode(n.labels[k]);
      ++pixels[std::string(PartKindName(l.kind)) + "/" + std::to_string(l.plant)];
    }
    txt << (side ? " right" : " left") << " imager, nearer than 0.3 m (nearest " << z_min << " m):";
    for (const auto& [kind, count] : pixels) txt << " " << kind << " " << count << " px";
    txt << ";";
  }
  txt << "\n";
}

/// Every view of world wi of the preset, rendered by every sensor of a.sensors.
void RunWorld(const BenchPerceptionArgs& a, const perception::PclMethodOptions& pcl,
              const std::string& preset, int wi, sim::DepthCamera* clean,
              std::map<std::string, sim::DepthCamera>* cameras, Tallies* tallies) {
  const CameraIntrinsics& K = clean->intrinsics();
  BenchWorld bw;
  if (!SettleBenchWorld(preset, wi, a.seed, &bw)) return;
  const Scenario& s = bw.s;
  // The plants only: the bench's camera floats free, not on the robot, and the arm at its start
  // configuration stands where the views are drawn. With it, a camera could sit a few
  // centimetres from a link that its colour image does not show but its infrared imagers (15
  // and 65 mm to the side) do: the auto exposure then darkens the plant to no match at all.
  // A trial's look refuses views with its arm in view.
  RenderGeometry g = bw.world->ExportRenderGeometry();
  std::erase_if(g.primitives, [](const RenderPrimitive& p) {
    return p.label.kind == PartKind::kArm || p.label.kind == PartKind::kGripper;
  });
  std::vector<const RenderPrimitive*> fruits;
  for (const RenderPrimitive& p : g.primitives)
    if (p.label.kind == PartKind::kFruit) fruits.push_back(&p);
  if (fruits.empty()) return;
  Rng rng(DeriveSeed(s.seed, "bench_perception/views", wi));
  const Eigen::Vector3d base = bw.scene.X_WB.translation();
  // Both methods per sensor with a trial's options for this crop and camera (its stem radii,
  // the depth noise its checks assume), as a trial of this world would run them.
  std::map<std::string, std::pair<perception::Pipeline, perception::Pipeline>> pipelines;
  for (const std::string& noise : a.sensors) {
    perception::PipelineOptions pcl_options = trial::PerceptionOptions(s, noise);
    pcl_options.method = perception::Method::kPcl;
    pcl_options.pcl = pcl;
    pipelines.emplace(noise, std::pair(perception::Pipeline(trial::PerceptionOptions(s, noise)),
                                       perception::Pipeline(pcl_options)));
  }
  for (int vi = 0; vi < a.views; ++vi) {
    Truth t;
    Eigen::Isometry3d X_WC;
    if (!DrawView(g, fruits, base, &rng, &t, &X_WC)) continue;
    // The stem rendered alone: the pixels it would cover, for its visibility.
    RenderGeometry alone;
    alone.has_ground = false;
    for (const RenderPrimitive& p : g.primitives)
      if (p.label.kind == PartKind::kStem && p.label.plant == t.plant)
        alone.primitives.push_back(p);
    const DepthFrame fa = clean->Render(alone, X_WC, nullptr);
    // The whole scene without noise, for the trace of a miss.
    const DepthFrame truth_frame =
        a.misses.empty() ? DepthFrame{} : clean->Render(g, X_WC, nullptr);
    for (const std::string& noise : a.sensors) {
      const auto& [pipeline, pcl_pipeline] = pipelines.at(noise);
      Rng nrng(DeriveSeed(s.seed, "bench_perception/noise/" + noise, 100 * wi + vi));
      std::vector<DepthFrame> frame_list;  // built before the clock starts (no copy timed)
      frame_list.push_back(cameras->at(noise).Render(g, X_WC, &nrng));
      const bool visible = StemVisible(fa, frame_list[0], X_WC, K, t);
      const bool missed = RunMethods(a, pipeline, pcl_pipeline, frame_list, t, visible,
                                     {preset, noise, wi, vi, s.seed},
                                     a.misses.empty() ? nullptr : &truth_frame, tallies);
      const sim::StereoCamera* stereo = cameras->at(noise).stereo();
      if (missed && stereo && !a.misses.empty())
        WriteStereoImages(a.misses + "/" + preset + "_" + noise + "_" + std::to_string(wi) + "_" +
                              std::to_string(vi),
                          *stereo, X_WC, g, clean);
    }
  }
}

void PrintTable(const BenchPerceptionArgs& a, const Tallies& tallies) {
  std::cout
      << "bench perception: " << tallies.frames << " frames (" << 2 * a.worlds
      << " settled worlds, lab and greenhouse; " << a.views << " views each, sensors "
      << CLI::detail::join(a.sensors, ", ")
      << "; camera 0.35-0.7 m from the stem; 640x480, f 615 px)\n"
      << "stem found: a fit whose axis at the fruit's height is within 20 mm of the truth; "
         "fruit found: centre within 25 mm; association over frames with both found; behind: "
         "the axis error along the horizontal view direction (+: farther than the truth).\n"
      << "visible (vis n frames): at least a third of the stem within +-5 cm of the fruit's height "
         "is in view. "
         "Peers get our colour classes and thinned points (times include thinning, not "
         "back-projection); ours is timed end to end from the frame. CPU time of this thread.\n\n";
  std::cout << std::left << std::setw(25) << "preset/noise" << std::setw(13) << "method"
            << std::right << std::setw(7) << "frames" << std::setw(9) << "stem %" << std::setw(9)
            << "vis %" << std::setw(7) << "vis n" << std::setw(9) << "axis med" << std::setw(9)
            << "axis p95" << std::setw(11) << "behind med" << std::setw(8) << "r med"
            << std::setw(9) << "fruit %" << std::setw(9) << "ctr med" << std::setw(9) << "ctr p95"
            << std::setw(9) << "assoc %" << std::setw(9) << "ms med" << std::setw(9) << "ms p95"
            << "\n";
  std::cout << std::fixed;
  const std::vector<std::string>& methods = a.methods;
  std::vector<std::string> cells;
  for (const char* preset : {"lab", "greenhouse"})
    for (const std::string& sensor : a.sensors) cells.push_back(preset + ("/" + sensor));
  for (const std::string& cell : cells) {
    for (const std::string& m : methods) {
      const auto by_method = tallies.scores.find(m);
      if (by_method == tallies.scores.end()) continue;
      const auto by_cell = by_method->second.find(cell);
      if (by_cell == by_method->second.end()) continue;
      const Score& sc = by_cell->second;
      if (sc.frames == 0) continue;
      auto pct = [](int a, int b) { return b > 0 ? 100.0 * a / b : NAN; };
      std::cout << std::left << std::setw(25) << cell << std::setw(13) << m << std::right
                << std::setw(7) << sc.frames << std::setprecision(1) << std::setw(9)
                << pct(sc.stems, sc.frames) << std::setw(9)
                << pct(sc.stems_visible, sc.frames_visible) << std::setw(7) << sc.frames_visible
                << std::setw(9) << Quantile(sc.axis_mm, 0.5) << std::setw(9)
                << Quantile(sc.axis_mm, 0.95) << std::setw(11) << Quantile(sc.along_mm, 0.5)
                << std::setw(8) << Quantile(sc.radius_mm, 0.5) << std::setw(9)
                << pct(sc.fruits, sc.frames) << std::setw(9) << Quantile(sc.fruit_mm, 0.5)
                << std::setw(9) << Quantile(sc.fruit_mm, 0.95) << std::setw(9)
                << pct(sc.assoc_ok, sc.assoc_eval) << std::setw(9) << Quantile(sc.cpu_ms, 0.5)
                << std::setw(9) << Quantile(sc.cpu_ms, 0.95) << "\n";
    }
  }
}

/// All frames' CPU times of one method (none where it never ran).
std::vector<double> AllCpuMs(const Tallies& tallies, const std::string& method) {
  std::vector<double> ms;
  const auto it = tallies.scores.find(method);
  if (it == tallies.scores.end()) return ms;
  for (const auto& [cell, sc] : it->second) ms.insert(ms.end(), sc.cpu_ms.begin(), sc.cpu_ms.end());
  return ms;
}

void PrintTimes(const BenchPerceptionArgs& a, const Tallies& tallies) {
  for (const auto& [name, stages] :
       {std::pair{"ours", &tallies.stage_ms}, {"pcl", &tallies.pcl_stage_ms}}) {
    if (stages->empty()) continue;
    std::cout << std::setprecision(2) << "\n" << name << ", median CPU ms per stage:";
    for (const char* st : {"cloud", "normals", "segmentation", "stems", "fruits", "association"}) {
      const auto it = stages->find(st);
      std::cout << " " << st << " "
                << Quantile(it == stages->end() ? std::vector<double>{} : it->second, 0.5);
    }
  }
  std::cout << "\n";
  const std::vector<double> ours = AllCpuMs(tallies, "ours");
  std::cout << std::setprecision(1) << "\nmedian CPU ms per frame: ours " << Quantile(ours, 0.5)
            << " (end to end)";
  for (const auto& [m, label] : {std::pair{"pcl", "perception.method pcl (end to end)"},
                                 {"pcl_recipe", "PCL recipe"},
                                 {"cgal_ransac", "CGAL"}}) {
    if (!Runs(a, m)) continue;
    const double q = Quantile(AllCpuMs(tallies, m), 0.5);
    std::cout << ", " << label << " " << q << " (" << q / Quantile(ours, 0.5) << "x ours)";
  }
  std::cout << "\n";
}

/// PclMethodOptions with the --pcl KEY=VALUE settings; throws InputError naming a bad one.
perception::PclMethodOptions PclOptions(const std::vector<std::string>& sets) {
  perception::PclMethodOptions p;
  const std::map<std::string, double*> reals = {
      {"normal_smoothing_px", &p.normal_smoothing_px},
      {"normal_max_depth_change", &p.normal_max_depth_change},
      {"cluster_distance_m", &p.cluster_distance_m},
      {"stem_normal_weight", &p.stem_normal_weight},
      {"stem_threshold_m", &p.stem_threshold_m},
      {"stem_min_height_m", &p.stem_min_height_m},
      {"fruit_normal_weight", &p.fruit_normal_weight},
      {"fruit_threshold_m", &p.fruit_threshold_m},
      {"merge_distance_m", &p.merge_distance_m}};
  const std::map<std::string, int*> ints = {{"cluster_min_points", &p.cluster_min_points},
                                            {"stem_max_iterations", &p.stem_max_iterations},
                                            {"stem_max_per_cluster", &p.stem_max_per_cluster},
                                            {"fruit_max_iterations", &p.fruit_max_iterations},
                                            {"fruit_max_per_cluster", &p.fruit_max_per_cluster}};
  for (const std::string& kv : sets) {
    const size_t eq = kv.find('=');
    const std::string key = kv.substr(0, eq);
    if (key == "sac_method" && eq != std::string::npos) {
      p.sac_method = kv.substr(eq + 1);
      continue;
    }
    std::string names = " sac_method";
    for (const auto& [k, v] : reals) names += " " + k;
    for (const auto& [k, v] : ints) names += " " + k;
    if (eq == std::string::npos || (!reals.count(key) && !ints.count(key)))
      throw InputError("--pcl '" + kv + "': expected KEY=VALUE with KEY one of" + names);
    try {
      size_t used = 0;
      const std::string value = kv.substr(eq + 1);
      if (reals.count(key))
        *reals.at(key) = std::stod(value, &used);
      else
        *ints.at(key) = std::stoi(value, &used);
      if (used != value.size()) throw std::invalid_argument(value);
    } catch (const std::logic_error&) {
      throw InputError("--pcl '" + kv + "': the value is not a number");
    }
  }
  std::string why;
  if (!p.IsValid(&why)) throw InputError("--pcl: " + why);
  return p;
}

/// Ours against PCL's pieces doing the same job, medians over all frames.
void PrintPieces(const Tallies& tallies) {
  if (tallies.pieces.empty()) return;
  auto med = [&](auto field) {
    std::vector<double> v;
    for (const perception::PieceFigures& p : tallies.pieces) v.push_back(field(p));
    return Quantile(v, 0.5);
  };
  using P = perception::PieceFigures;
  std::cout << std::setprecision(2)
            << "\nours vs PCL's pieces, median CPU ms per frame (ratio PCL/ours):\n"
            << "  normals: ours " << med([](const P& p) { return p.ours_normals_ms; })
            << ", IntegralImageNormalEstimation "
            << med([](const P& p) { return p.pcl_normals_ms; }) << " ("
            << med([](const P& p) { return p.pcl_normals_ms / p.ours_normals_ms; })
            << "x); normals given " << med([](const P& p) { return double(p.ours_normals); })
            << " vs " << med([](const P& p) { return double(p.pcl_normals); })
            << ", median angle between them "
            << med([](const P& p) { return p.normals_median_deg; }) << " deg\n"
            << "  voxel thinning (stem voxel): ours "
            << med([](const P& p) { return p.ours_voxel_ms; }) << ", VoxelGrid "
            << med([](const P& p) { return p.pcl_voxel_ms; }) << " ("
            << med([](const P& p) { return p.pcl_voxel_ms / std::max(1e-6, p.ours_voxel_ms); })
            << "x); voxels " << med([](const P& p) { return double(p.ours_voxels); }) << " vs "
            << med([](const P& p) { return double(p.pcl_voxels); }) << "\n"
            << "  fruit clustering: ours " << med([](const P& p) { return p.ours_cluster_ms; })
            << ", EuclideanClusterExtraction (k-d tree) "
            << med([](const P& p) { return p.pcl_cluster_ms; }) << " ("
            << med([](const P& p) { return p.pcl_cluster_ms / std::max(1e-6, p.ours_cluster_ms); })
            << "x); clusters " << med([](const P& p) { return double(p.ours_clusters); }) << " vs "
            << med([](const P& p) { return double(p.pcl_clusters); }) << "\n";
}

void Run(const BenchPerceptionArgs& a) {
  const perception::PclMethodOptions pcl = PclOptions(a.pcl_set);
  const CameraIntrinsics K;  // 640 × 480, f 615 px
  sim::DepthCamera clean(K);
  std::map<std::string, sim::DepthCamera> cameras;
  for (const std::string& name : a.sensors)
    cameras.emplace(name, sim::DepthCamera(K, sim::NoiseFromName(name, "--sensors")));
  Tallies tallies;
  for (const std::string preset : {"lab", "greenhouse"})
    for (int wi = 0; wi < a.worlds; ++wi) RunWorld(a, pcl, preset, wi, &clean, &cameras, &tallies);
  PrintTable(a, tallies);
  PrintTimes(a, tallies);
  PrintPieces(tallies);
}

}  // namespace

void AddBenchPerceptionCommand(CLI::App& bench) {
  auto a = std::make_shared<BenchPerceptionArgs>();
  auto* cmd = bench.add_subcommand(
      "perception",
      "Stem and fruit fits on rendered frames: ours vs perception.method pcl vs PCL's recipe vs "
      "CGAL RANSAC");
  cmd->add_option("--worlds", a->worlds, "settled worlds per preset")->check(CLI::Range(1, 100));
  cmd->add_option("--views", a->views, "views per world (each rendered by every sensor)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--seed", a->seed, "bench seed");
  cmd->add_flag("!--no-peers", a->peers, "ours and pcl only (no PCL recipe, no CGAL)");
  cmd->add_option("--methods", a->methods, "methods: ours, pcl, pcl_recipe, cgal_ransac")
      ->delimiter(',')
      ->check(CLI::IsMember({"ours", "pcl", "pcl_recipe", "cgal_ransac"}));
  cmd->add_option("--pcl", a->pcl_set,
                  "KEY=VALUE: a perception.method pcl parameter (PclMethodOptions), for tuning");
  cmd->add_option("--sensors", a->sensors, "camera models (scenario noise names)")->delimiter(',');
  cmd->add_option(
      "--misses", a->misses,
      "write overlays of frames where ours missed a visible stem (or tied the target fruit to "
      "the wrong stem: assoc_*.png; pcl's misses: pcl_*.png) into this folder, with each miss's "
      "depth overlay (*_depth.png), a stereo sensor's infrared pair and disparity (*_ir.pgm, "
      "*_disparity.pgm) and a trace of the stem through the stages (misses.txt)");
  cmd->callback([a] {
    if (!a->peers)
      std::erase_if(a->methods, [](const std::string& m) { return m != "ours" && m != "pcl"; });
    if (std::find(a->methods.begin(), a->methods.end(), "ours") == a->methods.end())
      a->methods.insert(a->methods.begin(), "ours");  // the reference every ratio is to
    Run(*a);
  });
}

}  // namespace cropsim::cli
