#pragma once
/// What a person watching a trial needs drawn over a rendered view (the trial video's frames
/// and the snapshot's perspective panel share it): the TCP path so far, the planner's stem
/// estimate beside the simulated stem at the fruit's height with the distance between them,
/// the target fruit, the look's path and the eye-in-hand camera's frusta, a depth inset, a
/// caption band and a legend. Private to sim/ (video.cpp, snapshot.cpp);
/// OpenCV stays in the .cpp.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/depth_frame.h"
#include "core/scenario.h"

namespace cv {
class Mat;
}

namespace cropsim::sim {

class World;
class DepthCamera;

/// A frame the eye-in-hand camera took, drawn as its viewing pyramid.
struct ViewFrustum {
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  CameraIntrinsics K;
  double depth_m = 0.3;  // the pyramid's base: this far along the optical axis [m]
  std::string label;
};

struct TrialOverlay {
  std::vector<Eigen::Vector3d> p_W_look_path;        // the viewing moves (perceived)
  std::vector<ViewFrustum> views;                    // frames taken, the newest last
  bool views_faded = false;                          // all thin (the harvest is on)
  std::optional<Eigen::Vector3d> p_W_looked_at;      // where the look aims
  std::vector<Eigen::Vector3d> p_W_tcp_path;         // executed so far
  std::optional<Eigen::Vector3d> p_W_stem_estimate;  // stem centre the planner was given
  std::optional<Eigen::Vector3d> p_W_stem_true;      // the simulated stem at the same height
  std::optional<Eigen::Vector3d> p_W_target;         // the target fruit's centre now
};

/// `renderer`'s frame of `world` from X_WC (into `scratch`), as a BGR image, with the overlay
/// drawn over it: path red, estimate blue, true stem green, target a black diamond; look
/// path orange, camera frusta magenta (the newest thick, with its label), look target a
/// magenta cross.
void DrawTrialView(const World& world, const Eigen::Isometry3d& X_WC, DepthCamera* renderer,
                   DepthFrame* scratch, const TrialOverlay& overlay, cv::Mat* bgr);

/// Lines of text in a light band across the top of `img` (long lines wrapped to its width);
/// `alert` colours the band: 0 neutral, 1 success (green), −1 failure (red).
void DrawCaption(cv::Mat* img, const std::vector<std::string>& lines, int alert = 0);

/// The colour legend in a light band along the bottom (with the look's entries if `look`).
void DrawLegend(cv::Mat* img, bool look = false);

/// An eye-in-hand frame in two insets at the bottom right of `img`, above the legend: its RGB
/// and its depth colour-mapped (near red to far blue, no return dark grey), captioned `label`.
void DrawViewInset(cv::Mat* img, const DepthFrame& frame, const std::string& label);

}  // namespace cropsim::sim
