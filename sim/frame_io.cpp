#include "sim/frame_io.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/render_geometry.h"

namespace cropsim::sim {
namespace {

void Write(const std::string& file, const cv::Mat& img) {
  if (!cv::imwrite(file, img)) throw InputError(file + ": cannot write the image");
}

cv::Mat RgbToBgr(const DepthFrame& f) {
  cv::Mat rgb(f.height(), f.width(), CV_8UC3, const_cast<uint8_t*>(f.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

/// A colour per instance: the kind sets the hue family, plant and index vary it.
cv::Vec3b LabelColour(uint32_t code) {
  if (code == 0) return {0, 0, 0};
  const InstanceLabel l = InstanceLabel::FromCode(code);
  static const cv::Vec3b kBase[kPartKindCount] = {
      {0, 0, 0},     {60, 80, 100},  {200, 200, 200}, {40, 160, 40},   {120, 220, 120},
      {60, 120, 30}, {30, 200, 200}, {40, 40, 220},   {160, 160, 160}, {200, 120, 60}};
  const cv::Vec3b base = kBase[static_cast<int>(l.kind) % kPartKindCount];
  const uint32_t h = (static_cast<uint32_t>(l.plant + 1) * 73856093u) ^
                     (static_cast<uint32_t>(l.index + 1) * 19349663u);
  cv::Vec3b c;
  for (int i = 0; i < 3; ++i)
    c[i] = static_cast<uint8_t>(
        std::clamp(base[i] + static_cast<int>((h >> (8 * i)) & 63) - 32, 0, 255));
  return c;
}

}  // namespace

void WriteRgbPng(const DepthFrame& f, const std::string& file) { Write(file, RgbToBgr(f)); }

void WritePcd(const OrganisedCloud& cloud, const Eigen::Isometry3d& X, const std::string& file) {
  std::ofstream out(file, std::ios::binary);
  if (!out) throw InputError(file + ": cannot open for writing");
  const Eigen::Quaterniond q(X.linear());
  const Eigen::Vector3d t = X.translation();
  out << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb label\n"
      << "SIZE 4 4 4 4 4\nTYPE F F F F U\nCOUNT 1 1 1 1 1\nWIDTH " << cloud.width << "\nHEIGHT "
      << cloud.height << "\nVIEWPOINT " << t.x() << " " << t.y() << " " << t.z() << " " << q.w()
      << " " << q.x() << " " << q.y() << " " << q.z() << "\nPOINTS " << cloud.points.size()
      << "\nDATA binary\n";
  std::vector<char> buf(cloud.points.size() * 20);
  char* p = buf.data();
  for (const CloudPoint& pt : cloud.points) {
    const uint32_t rgb =
        (static_cast<uint32_t>(pt.r) << 16) | (static_cast<uint32_t>(pt.g) << 8) | pt.b;
    std::memcpy(p, pt.p.data(), 12);
    std::memcpy(p + 12, &rgb, 4);
    std::memcpy(p + 16, &pt.label, 4);
    p += 20;
  }
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (!out) throw InputError(file + ": write failed");
}

void WriteFrame(const DepthFrame& f, const std::string& dir, const std::string& extra) {
  std::filesystem::create_directories(dir);
  const int W = f.width(), H = f.height();
  cv::Mat depth_mm(H, W, CV_16UC1), colour(H, W, CV_8UC3), labels(H, W, CV_8UC3);
  float lo = INFINITY, hi = -INFINITY;
  for (float z : f.depth_m)
    if (std::isfinite(z)) lo = std::min(lo, z), hi = std::max(hi, z);
  cv::Mat grey(H, W, CV_8UC1);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const size_t k = static_cast<size_t>(v) * W + u;
      const float z = f.depth_m[k];
      const bool ok = std::isfinite(z);
      depth_mm.at<uint16_t>(v, u) =
          ok ? static_cast<uint16_t>(std::clamp(std::lround(z * 1000.0), 1L, 65535L)) : 0;
      grey.at<uint8_t>(v, u) =
          ok ? static_cast<uint8_t>(std::lround(255.0 * (z - lo) / std::max(1e-6f, hi - lo))) : 0;
      labels.at<cv::Vec3b>(v, u) = f.labels.empty() ? cv::Vec3b(0, 0, 0) : LabelColour(f.labels[k]);
    }
  }
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      if (!std::isfinite(f.depth_m[static_cast<size_t>(v) * W + u]))
        colour.at<cv::Vec3b>(v, u) = cv::Vec3b(0, 0, 0);
  Write(dir + "/depth.png", depth_mm);
  Write(dir + "/depth_color.png", colour);
  if (!f.rgb.empty()) Write(dir + "/rgb.png", RgbToBgr(f));
  Write(dir + "/labels.png", labels);
  WritePcd(FrameToCloud(f, true), f.X_WC, dir + "/cloud.pcd");

  nlohmann::json j = nlohmann::json::parse(extra);
  const CameraIntrinsics& K = f.intrinsics;
  j["intrinsics"] = {{"width", K.width},   {"height", K.height}, {"fx", K.fx},
                     {"fy", K.fy},         {"cx", K.cx},         {"cy", K.cy},
                     {"near_m", K.near_m}, {"far_m", K.far_m}};
  j["frame"] = "REP 103 optical: z forward, x right, y down; pixel centres at integers";
  nlohmann::json X = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) X.push_back(f.X_WC.matrix()(r, c));
  j["X_WC_row_major"] = X;
  const Eigen::Quaterniond q(f.X_WC.linear());
  j["p_WC_m"] = {f.X_WC.translation().x(), f.X_WC.translation().y(), f.X_WC.translation().z()};
  j["q_WC_wxyz"] = {q.w(), q.x(), q.y(), q.z()};
  j["time_s"] = f.time_s;
  j["depth_png"] = "uint16 millimetres along the optical axis, 0 = no return";
  j["depth_range_m"] = {std::isfinite(lo) ? lo : 0.0f, std::isfinite(hi) ? hi : 0.0f};
  std::ofstream out(dir + "/camera.json");
  out << j.dump(2) << "\n";
  if (!out) throw InputError(dir + "/camera.json: write failed");
}

}  // namespace cropsim::sim
