#include "sim/video.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "sim/camera_rig.h"
#include "sim/depth_camera.h"
#include "sim/video_overlay.h"

namespace cropsim::sim {
namespace {

/// `aimed` moved along its line of sight to look at the middle of `points`, back until all
/// of them project into the middle 80 % of the image.
CameraConfig FramePoints(const CameraConfig& aimed, const std::vector<Eigen::Vector3d>& points) {
  const Eigen::Vector3d eye0(aimed.position_m[0], aimed.position_m[1], aimed.position_m[2]);
  const Eigen::Vector3d look0(aimed.look_at_m[0], aimed.look_at_m[1], aimed.look_at_m[2]);
  const Eigen::Vector3d back = (eye0 - look0).normalized();  // AimObserver's line of sight
  Eigen::Vector3d lo = points.front(), hi = points.front();
  for (const auto& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const Eigen::Matrix3d R_WC = LookAtPose(centre + back, centre).linear();
  const CameraIntrinsics& K = aimed.intrinsics;
  double distance = 1.6;  // the whole arm and the plant, not only the points
  for (const auto& p : points) {
    const Eigen::Vector3d q = R_WC.transpose() * (p - centre);  // camera axes, at the centre
    distance = std::max({distance, std::abs(q.x()) * K.fx / (0.4 * K.width) - q.z(),
                         std::abs(q.y()) * K.fy / (0.4 * K.height) - q.z()});
  }
  CameraConfig c = aimed;
  Eigen::Vector3d eye = centre + distance * back;
  eye.z() = std::max(eye.z(), 0.3);
  for (int i = 0; i < 3; ++i) c.position_m[i] = eye[i], c.look_at_m[i] = centre[i];
  return c;
}

}  // namespace

struct TrialVideo::Impl {
  std::string file;
  bool png_folder = false;
  CameraConfig observer;  // as given (aiming starts from it)
  CameraConfig camera;    // as aimed
  double fps = 20;
  double period_s = 0.05;
  double next_s = -1;
  double start_s = 0;
  int frames = 0;
  bool finished = false;
  cv::VideoWriter writer;
  std::ofstream stages;
  std::unique_ptr<DepthCamera> renderer;
  DepthFrame scratch;
  cv::Mat img;
  FruitRef target;
  bool harvest = false, harvest_started = false;
  std::string title, stage;
  std::vector<Eigen::Vector3d> keep_in_view;  // while looking
  std::optional<DepthFrame> last_view;
  std::string last_view_label;
  TrialOverlay overlay;

  /// Aims the observer at the motion from the TCP now to the target fruit, or to the look
  /// target while no fruit is known.
  void Aim(const World& world) {
    std::optional<Eigen::Vector3d> to;
    if (target.valid())
      to = world.FruitPose(target).translation();
    else
      to = overlay.p_W_looked_at;
    if (!to || observer.name != "observer") return;
    const Eigen::Vector3d p_WT = world.TcpPose().translation();
    if (target.valid()) {
      camera = AimObserver(observer, p_WT, *to);
    } else {  // looking: from behind the robot, the TCP, look target and viewing poses in view
      std::vector<Eigen::Vector3d> points = keep_in_view;
      points.push_back(p_WT), points.push_back(*to);
      camera = FramePoints(observer, points);
    }
  }
  /// The harvest's first step: note where the stem is; aim at the harvest's motion (after a
  /// look, a cut to the closer view).
  void StartHarvest(const World& world) {
    harvest_started = true;
    if (!target.valid()) return;
    const Eigen::Vector3d p_WF = world.FruitPose(target).translation();
    Aim(world);
    overlay.p_W_stem_true = world.StemAxisAt(target.plant, p_WF.z());
  }
};

std::string TrialVideo::StagesFile(const std::string& file) {
  if (!file.empty() && file.back() == '/') return file + "stages.csv";
  return std::filesystem::path(file).replace_extension(".stages.csv").string();
}

TrialVideo::TrialVideo(const std::string& file, const CameraConfig& camera, double fps)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.file = file;
  m.observer = camera;
  m.observer.intrinsics.far_m = std::max(m.observer.intrinsics.far_m, 20.0);
  m.camera = m.observer;
  m.fps = fps;
  m.period_s = 1.0 / fps;
  m.renderer = std::make_unique<DepthCamera>(m.camera.intrinsics);
  const std::string ext = std::filesystem::path(file).extension().string();
  const cv::Size size(m.camera.intrinsics.width, m.camera.intrinsics.height);
  if (!file.empty() && file.back() == '/') {
    m.png_folder = true;
    std::filesystem::create_directories(file);
  } else if (ext == ".mp4" || ext == ".avi") {
    const int fourcc = ext == ".mp4" ? cv::VideoWriter::fourcc('m', 'p', '4', 'v')
                                     : cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
    m.writer.open(file, fourcc, fps, size);
    if (!m.writer.isOpened())
      throw InputError(file + ": cannot open a video writer (OpenCV has no encoder for '" + ext +
                       "' here); give a folder ending in / for PNG frames");
  } else {
    throw InputError(file + ": unknown video format '" + ext +
                     "'; expected .mp4, .avi or a folder ending in / (PNG frames)");
  }
  m.stages.open(StagesFile(file));
  if (!m.stages) throw InputError(StagesFile(file) + ": cannot write the video's stage list");
  m.stages << "frame,time_s,stage\n";
}

TrialVideo::~TrialVideo() = default;

bool TrialVideo::finished() const { return impl_->finished; }

void TrialVideo::SetTitle(const std::string& title) { impl_->title = title; }

void TrialVideo::SetStage(const std::string& stage) { impl_->stage = stage; }

void TrialVideo::SetLookTarget(const Eigen::Vector3d& p_W,
                               const std::vector<Eigen::Vector3d>& p_W_keep_in_view) {
  impl_->overlay.p_W_looked_at = p_W;
  impl_->keep_in_view = p_W_keep_in_view;
}

void TrialVideo::AddCameraFrame(const DepthFrame& frame, const std::string& label) {
  Impl& m = *impl_;
  std::vector<float> z;
  for (float d : frame.depth_m)
    if (std::isfinite(d)) z.push_back(d);
  double depth = 0.3;
  if (!z.empty()) {
    std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
    depth = std::clamp(static_cast<double>(z[z.size() / 2]), 0.05, 2.0);
  }
  m.overlay.views.push_back({frame.X_WC, frame.intrinsics, depth, label});
  m.last_view = frame;
  m.last_view_label = label;
}

void TrialVideo::SetOverlay(const FruitRef& target, const std::optional<Eigen::Vector3d>& stem,
                            const std::string& title) {
  Impl& m = *impl_;
  m.target = target;
  m.overlay.p_W_stem_estimate = stem;
  m.title = title;
  m.harvest = true;
  m.stage = "harvest";
  m.overlay.views_faded = true;
}

void TrialVideo::OnStep(const World& world) {
  Impl& m = *impl_;
  if (m.next_s < 0) {  // the first step: aim at the motion
    m.next_s = m.start_s = world.time_s();
    m.Aim(world);
  }
  if (m.harvest && !m.harvest_started) m.StartHarvest(world);
  (m.harvest ? m.overlay.p_W_tcp_path : m.overlay.p_W_look_path)
      .push_back(world.TcpPose().translation());
  if (world.time_s() + 1e-9 < m.next_s) return;
  int due = 0;
  while (world.time_s() + 1e-9 >= m.next_s) m.next_s += m.period_s, ++due;
  Frame(world, "", 0, due);
}

void TrialVideo::Frame(const World& world, const std::string& outcome, int alert, int repeats) {
  Impl& m = *impl_;
  if (m.target.valid()) m.overlay.p_W_target = world.FruitPose(m.target).translation();
  DrawTrialView(world, CameraPose(m.camera, world), m.renderer.get(), &m.scratch, m.overlay,
                &m.img);
  char text[200];
  int n = std::snprintf(text, sizeof text, "t = %.2f s (motion %.2f s)", world.time_s(),
                        world.time_s() - m.start_s);
  if (!m.stage.empty() && outcome.empty())
    n += std::snprintf(text + n, sizeof text - n, "  |  %s", m.stage.c_str());
  if (!m.harvest && !m.overlay.views.empty())
    n += std::snprintf(text + n, sizeof text - n, "  |  %zu frame%s taken", m.overlay.views.size(),
                       m.overlay.views.size() == 1 ? "" : "s");
  if (m.overlay.p_W_stem_estimate && m.overlay.p_W_stem_true)
    n += std::snprintf(text + n, sizeof text - n, "  |  stem estimate %.0f mm from the true stem",
                       1e3 * (*m.overlay.p_W_stem_estimate - *m.overlay.p_W_stem_true).norm());
  if (m.overlay.p_W_target)
    std::snprintf(text + n, sizeof text - n, "  |  TCP to fruit centre %.1f mm",
                  1e3 * (world.TcpPose().translation() - *m.overlay.p_W_target).norm());
  std::vector<std::string> lines = {m.title, text};
  if (!outcome.empty()) lines.push_back(outcome);
  DrawCaption(&m.img, lines, alert);
  const bool looked = !m.overlay.views.empty() || m.overlay.p_W_looked_at;
  if (!m.harvest && m.last_view) DrawViewInset(&m.img, *m.last_view, m.last_view_label);
  DrawLegend(&m.img, looked);
  for (int i = 0; i < repeats; ++i) {
    if (m.png_folder) {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05d.png", m.frames);
      if (!cv::imwrite(m.file + name, m.img)) throw InputError(m.file + name + ": cannot write");
    } else {
      m.writer.write(m.img);
    }
    m.stages << m.frames << "," << world.time_s() << ","
             << (outcome.empty() ? m.stage : std::string("outcome")) << "\n";
    ++m.frames;
  }
}

int TrialVideo::Finish(const World& world, const std::string& outcome, const std::string& reason) {
  Impl& m = *impl_;
  if (m.finished) return m.frames;
  if (m.next_s < 0) m.start_s = world.time_s(), m.Aim(world);  // nothing was watched
  if (m.harvest && !m.harvest_started) m.StartHarvest(world);
  // The last frame is held for a second so that a player shows the outcome.
  Frame(world, "outcome " + outcome + (reason.empty() ? "" : ": " + reason),
        outcome == "harvested" ? 1 : -1, static_cast<int>(std::lround(m.fps)));
  if (m.writer.isOpened()) m.writer.release();
  m.stages.close();
  m.finished = true;
  return m.frames;
}

}  // namespace cropsim::sim
