#include "sim/video_overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "sim/depth_camera.h"
#include "sim/world.h"

namespace cropsim::sim {
namespace {

const cv::Scalar kPath(0, 0, 255), kEstimate(220, 70, 0), kTrue(0, 150, 0), kText(20, 20, 20);
const cv::Scalar kLookPath(0, 140, 255), kView(200, 0, 200), kOldView(210, 150, 210);
constexpr double kFont = 0.45;
constexpr int kLine = 18;  // [px] between caption lines

/// Text on a white halo, readable over any background.
void Label(cv::Mat& img, const std::string& text, cv::Point at, const cv::Scalar& colour) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, kFont, cv::Scalar(255, 255, 255), 3,
              cv::LINE_AA);
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, kFont, colour, 1, cv::LINE_AA);
}

/// `text` split at spaces into lines no wider than `width` pixels.
std::vector<std::string> Wrap(const std::string& text, int width) {
  std::vector<std::string> out;
  std::string line, word;
  auto fits = [&](const std::string& s) {
    int base = 0;
    return cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, kFont, 1, &base).width <= width;
  };
  for (size_t i = 0; i <= text.size(); ++i) {
    if (i < text.size() && text[i] != ' ') {
      word += text[i];
      continue;
    }
    if (word.empty()) continue;
    const std::string candidate = line.empty() ? word : line + " " + word;
    if (!line.empty() && !fits(candidate)) {
      out.push_back(line);
      line = word;
    } else {
      line = candidate;
    }
    word.clear();
  }
  if (!line.empty()) out.push_back(line);
  return out;
}

/// A translucent band over rows [y0, y1) of img.
void Band(cv::Mat& img, int y0, int y1, const cv::Scalar& colour) {
  y0 = std::clamp(y0, 0, img.rows), y1 = std::clamp(y1, 0, img.rows);
  if (y1 <= y0) return;
  cv::Mat roi = img(cv::Rect(0, y0, img.cols, y1 - y0));
  cv::Mat fill(roi.size(), roi.type(), colour);
  cv::addWeighted(roi, 0.3, fill, 0.7, 0, roi);
}

}  // namespace

void DrawTrialView(const World& world, const Eigen::Isometry3d& X_WC, DepthCamera* renderer,
                   DepthFrame* f, const TrialOverlay& o, cv::Mat* bgr) {
  const CameraIntrinsics& K = renderer->intrinsics();
  renderer->Render(world.ExportRenderGeometry(), X_WC, nullptr, world.time_s(), f);
  cv::Mat rgb(K.height, K.width, CV_8UC3, f->rgb.data());
  cv::cvtColor(rgb, *bgr, cv::COLOR_RGB2BGR);
  cv::Mat& img = *bgr;
  const Eigen::Isometry3d X_CW = X_WC.inverse();
  auto px = [&](const Eigen::Vector3d& p_W, cv::Point* out) {
    const Eigen::Vector3d p = X_CW * p_W;
    if (p.z() <= 0.01) return false;
    *out = cv::Point(static_cast<int>(std::lround(K.fx * p.x() / p.z() + K.cx)),
                     static_cast<int>(std::lround(K.fy * p.y() / p.z() + K.cy)));
    return true;
  };
  cv::Point a, b;
  auto segment = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& q, const cv::Scalar& colour,
                     int width) {
    if (px(p, &a) && px(q, &b)) cv::line(img, a, b, colour, width, cv::LINE_AA);
  };
  // The look: the camera's pyramids (apex at the optical centre, base at the depth it saw),
  // the newest thick and labelled; the path of the viewing moves; where the look aims.
  for (size_t i = 0; i < o.views.size(); ++i) {
    const ViewFrustum& v = o.views[i];
    const bool newest = i + 1 == o.views.size() && !o.views_faded;
    const cv::Scalar colour = newest ? kView : kOldView;
    const int width = newest ? 2 : 1;
    const Eigen::Vector3d apex = v.X_WC.translation();
    Eigen::Vector3d corner[4];
    const double us[4] = {-0.5, v.K.width - 0.5, v.K.width - 0.5, -0.5};
    const double vs[4] = {-0.5, -0.5, v.K.height - 0.5, v.K.height - 0.5};
    for (int c = 0; c < 4; ++c) corner[c] = v.X_WC * (v.depth_m * v.K.Ray(us[c], vs[c]));
    for (int c = 0; c < 4; ++c) {
      segment(apex, corner[c], colour, width);
      segment(corner[c], corner[(c + 1) % 4], colour, width);
    }
    if (newest && px(apex, &a)) Label(img, v.label, a + cv::Point(6, -6), kView);
  }
  for (size_t i = 1; i < o.p_W_look_path.size(); ++i)  // thin once the harvest is on
    segment(o.p_W_look_path[i - 1], o.p_W_look_path[i],
            o.views_faded ? cv::Scalar(150, 200, 255) : kLookPath, o.views_faded ? 1 : 2);
  if (o.p_W_looked_at && px(*o.p_W_looked_at, &a))
    cv::drawMarker(img, a, kView, cv::MARKER_TILTED_CROSS, 14, 2, cv::LINE_AA);
  for (size_t i = 1; i < o.p_W_tcp_path.size(); ++i)
    if (px(o.p_W_tcp_path[i - 1], &a) && px(o.p_W_tcp_path[i], &b))
      cv::line(img, a, b, kPath, 2, cv::LINE_AA);
  if (!o.p_W_tcp_path.empty() && px(o.p_W_tcp_path.back(), &a))
    cv::circle(img, a, 4, kPath, cv::FILLED, cv::LINE_AA);  // the TCP now
  // The stems at the fruit's height: a short vertical stroke through each point (they read
  // as stems), the estimate's with a cross, joined by a line labelled with the distance.
  const Eigen::Vector3d up(0, 0, 0.06);
  auto stem = [&](const Eigen::Vector3d& p, const cv::Scalar& colour, bool cross) {
    if (px(p - up, &a) && px(p + up, &b)) cv::line(img, a, b, colour, 2, cv::LINE_AA);
    if (!px(p, &a)) return;
    if (cross)
      cv::drawMarker(img, a, colour, cv::MARKER_CROSS, 18, 2, cv::LINE_AA);
    else
      cv::circle(img, a, 5, colour, 2, cv::LINE_AA);
  };
  if (o.p_W_stem_true) stem(*o.p_W_stem_true, kTrue, false);
  if (o.p_W_stem_estimate) stem(*o.p_W_stem_estimate, kEstimate, true);
  if (o.p_W_stem_true && o.p_W_stem_estimate && px(*o.p_W_stem_true, &a) &&
      px(*o.p_W_stem_estimate, &b)) {
    cv::line(img, a, b, kEstimate, 1, cv::LINE_AA);
    char text[48];
    std::snprintf(text, sizeof text, "%.0f mm",
                  1e3 * (*o.p_W_stem_estimate - *o.p_W_stem_true).norm());
    Label(img, text, cv::Point(std::max(a.x, b.x) + 8, std::min(a.y, b.y) - 10), kEstimate);
  }
  if (o.p_W_target && px(*o.p_W_target, &a))
    cv::drawMarker(img, a, kText, cv::MARKER_DIAMOND, 14, 2, cv::LINE_AA);
}

void DrawCaption(cv::Mat* bgr, const std::vector<std::string>& lines, int alert) {
  cv::Mat& img = *bgr;
  std::vector<std::string> wrapped;
  for (const auto& l : lines)
    for (auto& w : Wrap(l, img.cols - 16)) wrapped.push_back(w);
  if (wrapped.empty()) return;
  const cv::Scalar colour = alert > 0   ? cv::Scalar(200, 245, 200)
                            : alert < 0 ? cv::Scalar(200, 200, 250)
                                        : cv::Scalar(250, 250, 250);
  Band(img, 0, 8 + kLine * static_cast<int>(wrapped.size()), colour);
  for (size_t i = 0; i < wrapped.size(); ++i)
    cv::putText(img, wrapped[i], cv::Point(8, 17 + kLine * static_cast<int>(i)),
                cv::FONT_HERSHEY_SIMPLEX, kFont, kText, 1, cv::LINE_AA);
}

void DrawLegend(cv::Mat* bgr, bool look) {
  cv::Mat& img = *bgr;
  Band(img, img.rows - 24, img.rows, cv::Scalar(250, 250, 250));
  int x = 8;
  const int y = img.rows - 8;
  std::vector<std::pair<const char*, cv::Scalar>> entries;
  if (look) entries = {{"look path", kLookPath}, {"camera views, x look target", kView}};
  for (const auto& e : {std::pair{"TCP path", kPath},
                        {"+ stem estimate", kEstimate},
                        {"o true stem", kTrue},
                        {"<> target fruit", kText}})
    entries.emplace_back(e.first, e.second);
  for (const auto& [text, colour] : entries) {
    cv::putText(img, text, cv::Point(x, y), cv::FONT_HERSHEY_SIMPLEX, kFont, colour, 1,
                cv::LINE_AA);
    int base = 0;
    x += cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, kFont, 1, &base).width + 18;
  }
}

void DrawViewInset(cv::Mat* bgr, const DepthFrame& f, const std::string& label) {
  cv::Mat& img = *bgr;
  const int w = img.cols / 5, h = w * f.height() / std::max(1, f.width());
  if (w < 8 || h < 8 || f.depth_m.empty()) return;
  // Depth near to far over the frame's own valid range (TURBO: red near, blue far).
  float lo = INFINITY, hi = 0;
  for (float z : f.depth_m)
    if (std::isfinite(z)) lo = std::min(lo, z), hi = std::max(hi, z);
  cv::Mat grey(f.height(), f.width(), CV_8UC1), mask(f.height(), f.width(), CV_8UC1);
  const float scale = hi > lo ? 255.0f / (hi - lo) : 0.0f;
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u) {
      const float z = f.depth(u, v);
      const bool ok = std::isfinite(z);
      grey.at<uint8_t>(v, u) = ok ? static_cast<uint8_t>(255 - (z - lo) * scale) : 0;
      mask.at<uint8_t>(v, u) = ok ? 0 : 255;
    }
  cv::Mat depth;
  cv::applyColorMap(grey, depth, cv::COLORMAP_TURBO);
  depth.setTo(cv::Scalar(60, 60, 60), mask);
  const cv::Rect at_depth(img.cols - w - 8, img.rows - 24 - h - 8, w, h);
  const cv::Rect at_rgb(at_depth.x - w - 4, at_depth.y, w, h);
  if (at_rgb.x < 0 || at_rgb.y < 0) return;
  cv::resize(depth, img(at_depth), at_depth.size(), 0, 0, cv::INTER_AREA);
  if (f.rgb.size() == 3 * f.depth_m.size()) {
    cv::Mat rgb(f.height(), f.width(), CV_8UC3, const_cast<uint8_t*>(f.rgb.data())), colour;
    cv::cvtColor(rgb, colour, cv::COLOR_RGB2BGR);
    cv::resize(colour, img(at_rgb), at_rgb.size(), 0, 0, cv::INTER_AREA);
    cv::rectangle(img, at_rgb, kView, 2);
  }
  cv::rectangle(img, at_depth, kView, 2);
  char text[96];
  std::snprintf(text, sizeof text, "%s: RGB, depth %.2f-%.2f m (grey: none)", label.c_str(),
                hi > 0 ? lo : 0.0f, hi);
  int base = 0;
  const int text_w = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, kFont, 1, &base).width;
  Label(img, text, cv::Point(std::min(at_rgb.x, img.cols - text_w - 6), at_rgb.y - 6), kView);
}

}  // namespace cropsim::sim
