#include "sim/video_overlay.h"

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "sim/depth_camera.h"
#include "sim/world.h"

namespace cropsim::sim {
namespace {

const cv::Scalar kPath(0, 0, 255), kEstimate(220, 70, 0), kTrue(0, 150, 0), kText(20, 20, 20);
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

void DrawLegend(cv::Mat* bgr) {
  cv::Mat& img = *bgr;
  Band(img, img.rows - 24, img.rows, cv::Scalar(250, 250, 250));
  int x = 8;
  const int y = img.rows - 8;
  for (const auto& [text, colour] : {std::pair{"TCP path", kPath},
                                     {"+ stem estimate", kEstimate},
                                     {"o true stem", kTrue},
                                     {"<> target fruit", kText}}) {
    cv::putText(img, text, cv::Point(x, y), cv::FONT_HERSHEY_SIMPLEX, kFont, colour, 1,
                cv::LINE_AA);
    int base = 0;
    x += cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, kFont, 1, &base).width + 18;
  }
}

}  // namespace cropsim::sim
