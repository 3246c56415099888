#include "sim/video.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "sim/camera_rig.h"
#include "sim/depth_camera.h"
#include "sim/video_overlay.h"

namespace cropsim::sim {

struct TrialVideo::Impl {
  std::string file;
  bool png_folder = false;
  CameraConfig camera;
  double fps = 20;
  double period_s = 0.05;
  double next_s = -1;
  double start_s = 0;
  int frames = 0;
  cv::VideoWriter writer;
  std::unique_ptr<DepthCamera> renderer;
  DepthFrame scratch;
  cv::Mat img;
  FruitRef target;
  std::string title;
  TrialOverlay overlay;
};

TrialVideo::TrialVideo(const std::string& file, const CameraConfig& camera, double fps)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.file = file;
  m.camera = camera;
  m.camera.intrinsics.far_m = std::max(m.camera.intrinsics.far_m, 20.0);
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
}

TrialVideo::~TrialVideo() = default;

void TrialVideo::SetOverlay(const FruitRef& target, const std::optional<Eigen::Vector3d>& stem,
                            const std::string& title) {
  impl_->target = target;
  impl_->overlay.p_W_stem_estimate = stem;
  impl_->title = title;
}

void TrialVideo::OnStep(const World& world) {
  Impl& m = *impl_;
  if (m.next_s < 0) {  // the first step: aim at the motion, note where the stem is
    m.next_s = m.start_s = world.time_s();
    if (m.target.valid()) {
      const Eigen::Vector3d p_WF = world.FruitPose(m.target).translation();
      if (m.camera.name == "observer")
        m.camera = AimObserver(m.camera, world.TcpPose().translation(), p_WF);
      m.overlay.p_W_stem_true = world.StemAxisAt(m.target.plant, p_WF.z());
    }
  }
  m.overlay.p_W_tcp_path.push_back(world.TcpPose().translation());
  if (world.time_s() + 1e-9 < m.next_s) return;
  m.next_s += m.period_s;
  Frame(world, "", 0);
}

void TrialVideo::Frame(const World& world, const std::string& outcome, int alert) {
  Impl& m = *impl_;
  if (m.target.valid()) m.overlay.p_W_target = world.FruitPose(m.target).translation();
  DrawTrialView(world, CameraPose(m.camera, world), m.renderer.get(), &m.scratch, m.overlay,
                &m.img);
  char text[160];
  int n = std::snprintf(text, sizeof text, "t = %.2f s (motion %.2f s)", world.time_s(),
                        world.time_s() - m.start_s);
  if (m.overlay.p_W_stem_estimate && m.overlay.p_W_stem_true)
    n += std::snprintf(text + n, sizeof text - n, "  |  stem estimate %.0f mm from the true stem",
                       1e3 * (*m.overlay.p_W_stem_estimate - *m.overlay.p_W_stem_true).norm());
  if (m.overlay.p_W_target)
    std::snprintf(text + n, sizeof text - n, "  |  TCP to fruit centre %.1f mm",
                  1e3 * (world.TcpPose().translation() - *m.overlay.p_W_target).norm());
  std::vector<std::string> lines = {m.title, text};
  if (!outcome.empty()) lines.push_back(outcome);
  DrawCaption(&m.img, lines, alert);
  DrawLegend(&m.img);
  // The last frame is held for a second so that a player shows the outcome.
  for (int i = 0; i < (alert == 0 ? 1 : static_cast<int>(std::lround(m.fps))); ++i) {
    if (m.png_folder) {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05d.png", m.frames);
      if (!cv::imwrite(m.file + name, m.img)) throw InputError(m.file + name + ": cannot write");
    } else {
      m.writer.write(m.img);
    }
    ++m.frames;
  }
}

int TrialVideo::Finish(const World& world, const std::string& outcome, const std::string& reason) {
  Frame(world, "outcome " + outcome + (reason.empty() ? "" : ": " + reason),
        outcome == "harvested" ? 1 : -1);
  if (impl_->writer.isOpened()) impl_->writer.release();
  return impl_->frames;
}

}  // namespace cropsim::sim
