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

namespace cropsim::sim {

struct TrialVideo::Impl {
  std::string file;
  bool png_folder = false;
  CameraConfig camera;
  double period_s = 0.05;
  double next_s = -1;
  int frames = 0;
  cv::VideoWriter writer;
  std::unique_ptr<DepthCamera> renderer;
  FruitRef target;
  std::optional<Eigen::Vector3d> stem_estimate;
  std::string title;
  std::vector<Eigen::Vector3d> path;
};

TrialVideo::TrialVideo(const std::string& file, const CameraConfig& camera, double fps)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.file = file;
  m.camera = camera;
  m.camera.intrinsics.far_m = std::max(m.camera.intrinsics.far_m, 20.0);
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
  impl_->stem_estimate = stem;
  impl_->title = title;
}

void TrialVideo::OnStep(const World& world) {
  Impl& m = *impl_;
  m.path.push_back(world.TcpPose().translation());
  if (m.next_s < 0) m.next_s = world.time_s();
  if (world.time_s() + 1e-9 < m.next_s) return;
  m.next_s += m.period_s;
  Frame(world, "");
}

void TrialVideo::Frame(const World& world, const std::string& caption) {
  Impl& m = *impl_;
  const CameraIntrinsics& K = m.camera.intrinsics;
  const Eigen::Isometry3d X_WC = CameraPose(m.camera, world);
  const DepthFrame f = m.renderer->Render(world.ExportRenderGeometry(), X_WC, nullptr);
  cv::Mat rgb(K.height, K.width, CV_8UC3, const_cast<uint8_t*>(f.rgb.data()));
  cv::Mat img;
  cv::cvtColor(rgb, img, cv::COLOR_RGB2BGR);
  const Eigen::Isometry3d X_CW = X_WC.inverse();
  auto px = [&](const Eigen::Vector3d& p_W, cv::Point* out) {
    const Eigen::Vector3d p = X_CW * p_W;
    if (p.z() <= 0.01) return false;
    *out = cv::Point(static_cast<int>(std::lround(K.fx * p.x() / p.z() + K.cx)),
                     static_cast<int>(std::lround(K.fy * p.y() / p.z() + K.cy)));
    return true;
  };
  cv::Point a, b;
  for (size_t i = 1; i < m.path.size(); ++i)
    if (px(m.path[i - 1], &a) && px(m.path[i], &b))
      cv::line(img, a, b, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
  if (m.stem_estimate && px(*m.stem_estimate, &a))
    cv::drawMarker(img, a, cv::Scalar(200, 60, 0), cv::MARKER_CROSS, 16, 2);
  if (m.target.valid() && px(world.FruitPose(m.target).translation(), &a))
    cv::drawMarker(img, a, cv::Scalar(20, 20, 20), cv::MARKER_DIAMOND, 12, 2);
  char text[64];
  std::snprintf(text, sizeof text, "t = %.2f s", world.time_s());
  cv::putText(img, m.title, cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
  cv::putText(img, std::string(text) + (caption.empty() ? "" : "   " + caption), cv::Point(8, 38),
              cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
  cv::putText(img, "red: TCP path   blue +: stem estimate   diamond: target fruit",
              cv::Point(8, K.height - 10), cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(20, 20, 20),
              1, cv::LINE_AA);
  if (m.png_folder) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", m.frames);
    if (!cv::imwrite(m.file + name, img)) throw InputError(m.file + name + ": cannot write");
  } else {
    m.writer.write(img);
  }
  ++m.frames;
}

int TrialVideo::Finish(const World& world, const std::string& caption) {
  Frame(world, caption);
  if (impl_->writer.isOpened()) impl_->writer.release();
  return impl_->frames;
}

}  // namespace cropsim::sim
