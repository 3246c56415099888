#include "sim/snapshot.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/render_geometry.h"
#include "sim/camera_rig.h"
#include "sim/depth_camera.h"
#include "sim/video_overlay.h"
#include "sim/world.h"

namespace cropsim::sim {
namespace {

constexpr int kPanel = 620;  // panel size [px]
constexpr int kHeader = 40;

/// Orthographic view: world axes (u, v) of the panel, with bounds.
struct View {
  int u_axis = 0, v_axis = 1;          // world coordinate shown right / up
  double u0 = 0, v0 = 0, scale = 400;  // panel centre in world, [px/m]
  int x_offset = 0;
  cv::Point Px(const Eigen::Vector3d& p) const {
    return {static_cast<int>(std::lround(kPanel / 2 + (p[u_axis] - u0) * scale)),
            static_cast<int>(std::lround(kPanel / 2 - (p[v_axis] - v0) * scale))};
  }
  int Len(double m) const { return std::max(1, static_cast<int>(std::lround(m * scale))); }
};

const cv::Scalar kStem(40, 110, 30), kLeaf(90, 190, 120), kFruit(40, 40, 210), kTarget(0, 140, 255),
    kPath(0, 0, 255), kEstimate(200, 60, 0), kText(20, 20, 20);

void DrawScene(cv::Mat& img, const View& v, const SnapshotInput& in) {
  const SceneSpec& scene = *in.scene;
  for (int p = 0; p < static_cast<int>(scene.plants.size()); ++p) {
    const PlantSpec& plant = scene.plants[p];
    for (const auto& leaf : plant.leaves) {
      const Eigen::Vector3d u(std::cos(leaf.azimuth_rad), std::sin(leaf.azimuth_rad), 0);
      const Eigen::Vector3d x = std::cos(leaf.pitch_down_rad) * u -
                                std::sin(leaf.pitch_down_rad) * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d y(-u.y(), u.x(), 0);
      const Eigen::Vector3d a = leaf.p_W_attach, b = a + leaf.petiole_length_m * x;
      const Eigen::Vector3d c = b + leaf.blade_length_m * x;
      cv::line(img, v.Px(a), v.Px(b), kLeaf, 1, cv::LINE_AA);
      const double hw = 0.5 * leaf.blade_width_m;
      std::vector<cv::Point> poly = {v.Px(b), v.Px(0.5 * (b + c) + hw * y), v.Px(c),
                                     v.Px(0.5 * (b + c) - hw * y)};
      cv::fillConvexPoly(img, poly, kLeaf, cv::LINE_AA);
    }
    for (const auto& s : plant.stem)
      cv::line(img, v.Px(s.p_W_bottom), v.Px(s.p_W_top), kStem, v.Len(2 * s.radius_m) + 1,
               cv::LINE_AA);
    for (double z : plant.wire_pin_z_m)
      cv::drawMarker(img, v.Px(scene.StemAxisAt(p, z)), kStem, cv::MARKER_TILTED_CROSS, 8, 1);
    for (int f = 0; f < static_cast<int>(plant.fruits.size()); ++f) {
      const FruitSpec& fruit = plant.fruits[f];
      const bool target = in.target.plant == p && in.target.fruit == f;
      const Eigen::Vector3d top = fruit.p_W_center + Eigen::Vector3d(0, 0, 0.5 * fruit.length_m);
      cv::line(img, v.Px(top), v.Px(fruit.p_W_attach), kStem, 2, cv::LINE_AA);
      const double ru = 0.5 * (v.v_axis == 2 ? fruit.diameter_m : fruit.diameter_m);
      const double rv = 0.5 * (v.v_axis == 2 ? fruit.length_m : fruit.diameter_m);
      cv::ellipse(img, v.Px(fruit.p_W_center), cv::Size(v.Len(ru), v.Len(rv)), 0, 0, 360,
                  target ? kTarget : kFruit, cv::FILLED, cv::LINE_AA);
      if (target) cv::drawMarker(img, v.Px(fruit.p_W_center), kText, cv::MARKER_DIAMOND, 10, 2);
    }
  }
}

/// The plants of a render geometry (the simulated state), projected: stems, petioles,
/// peduncles and wires as thick lines, leaf blades as their outlines, fruits as the hull of
/// their ellipsoid.
void DrawGeometry(cv::Mat& img, const View& v, const RenderGeometry& g, const FruitRef& target) {
  auto kind_order = {PartKind::kWire, PartKind::kLeaf,     PartKind::kPetiole,
                     PartKind::kStem, PartKind::kPeduncle, PartKind::kFruit};
  for (PartKind kind : kind_order) {
    for (const RenderPrimitive& p : g.primitives) {
      if (p.label.kind != kind) continue;
      if (p.shape == PrimitiveShape::kCylinder || p.shape == PrimitiveShape::kCapsule) {
        const Eigen::Vector3d a = p.X_WP * Eigen::Vector3d(0, 0, -0.5 * p.length_m);
        const Eigen::Vector3d b = p.X_WP * Eigen::Vector3d(0, 0, 0.5 * p.length_m);
        const cv::Scalar c = kind == PartKind::kWire      ? cv::Scalar(170, 170, 170)
                             : kind == PartKind::kPetiole ? kLeaf
                                                          : kStem;
        cv::line(img, v.Px(a), v.Px(b), c, kind == PartKind::kStem ? v.Len(2 * p.radius_m) + 1 : 1,
                 cv::LINE_AA);
      } else if (p.shape == PrimitiveShape::kLeafBlade) {
        std::vector<cv::Point> poly;
        for (int i = 0; i <= 24; ++i) {
          const double x = p.length_m * i / 24;
          poly.push_back(v.Px(
              p.X_WP *
              Eigen::Vector3d(x, 0.5 * p.width_m * LeafBladeHalfWidthFraction(x / p.length_m), 0)));
        }
        for (int i = 23; i >= 1; --i) {
          const double x = p.length_m * i / 24;
          poly.push_back(v.Px(
              p.X_WP * Eigen::Vector3d(
                           x, -0.5 * p.width_m * LeafBladeHalfWidthFraction(x / p.length_m), 0)));
        }
        cv::fillConvexPoly(img, poly, kLeaf, cv::LINE_AA);
      } else if (p.shape == PrimitiveShape::kEllipsoid || p.shape == PrimitiveShape::kSphere) {
        const Eigen::Vector3d s = p.shape == PrimitiveShape::kSphere
                                      ? Eigen::Vector3d::Constant(p.radius_m)
                                      : p.semi_axes_m;
        std::vector<cv::Point> px, hull;
        for (int i = 0; i < 24; ++i) {
          const double c = std::cos(2 * std::numbers::pi * i / 24),
                       d = std::sin(2 * std::numbers::pi * i / 24);
          for (const Eigen::Vector3d& q :
               {Eigen::Vector3d(c, d, 0), Eigen::Vector3d(c, 0, d), Eigen::Vector3d(0, c, d)})
            px.push_back(v.Px(p.X_WP * q.cwiseProduct(s)));
        }
        cv::convexHull(px, hull);
        const bool is_target = p.label.plant == target.plant && p.label.index == target.fruit;
        cv::fillConvexPoly(img, hull, is_target ? kTarget : kFruit, cv::LINE_AA);
        if (is_target)
          cv::drawMarker(img, v.Px(p.X_WP.translation()), kText, cv::MARKER_DIAMOND, 10, 2);
      }
    }
  }
}

/// Fills the projected convex hull of a collision shape (box corners, cylinder rims, sphere).
void DrawShape(cv::Mat& img, const View& v, const Eigen::Isometry3d& X_WS,
               const LinkModel::Shape& s, const cv::Scalar& color) {
  std::vector<Eigen::Vector3d> pts;
  if (s.type == "box") {
    for (int i = 0; i < 8; ++i)
      pts.push_back(0.5 * Eigen::Vector3d((i & 1 ? 1 : -1) * s.size.x(),
                                          (i & 2 ? 1 : -1) * s.size.y(),
                                          (i & 4 ? 1 : -1) * s.size.z()));
  } else {
    // Cylinder: its two rims; capsule: rims pushed out by the radius (a close outline);
    // sphere: three great circles.
    const double r = s.size.x();
    const double half =
        s.type == "sphere" ? 0.0 : 0.5 * s.size.z() + (s.type == "capsule" ? r : 0.0);
    for (int i = 0; i < 16; ++i) {
      const double c = r * std::cos(2 * std::numbers::pi * i / 16),
                   d = r * std::sin(2 * std::numbers::pi * i / 16);
      pts.push_back({c, d, -half});
      pts.push_back({c, d, half});
      if (s.type == "sphere") {
        pts.push_back({c, 0, d});
        pts.push_back({0, c, d});
      }
    }
  }
  std::vector<cv::Point> px, hull;
  for (const auto& p : pts) px.push_back(v.Px(X_WS * p));
  cv::convexHull(px, hull);
  cv::fillConvexPoly(img, hull, color, cv::LINE_AA);
}

void DrawArm(cv::Mat& img, const View& v, const SnapshotInput& in) {
  const RobotModel& robot = *in.robot;
  RobotData data(robot);
  const int n = static_cast<int>(in.arm_configurations.size());
  for (int k = 0; k < n; ++k) {
    ForwardKinematics(robot, in.arm_configurations[k], &data);
    const double shade = n > 1 ? static_cast<double>(k) / (n - 1) : 1.0;
    const int g = static_cast<int>(215 - 135 * shade);
    for (const auto& l : robot.links) {
      if (l.frame == 0 && k > 0) continue;  // the base once
      const Eigen::Isometry3d X_WL = in.scene->X_WB * data.X_BF[l.frame] * l.X_FL;
      for (const auto& s : l.shapes)
        DrawShape(img, v, X_WL * s.X_LS, s,
                  l.frame == 0 ? cv::Scalar(225, 225, 225) : cv::Scalar(g, g, g));
    }
    const Eigen::Vector3d p_WT = in.scene->X_WB * data.X_BT.translation();
    cv::circle(img, v.Px(p_WT), 3, kText, cv::FILLED, cv::LINE_AA);
  }
}

void DrawPanel(cv::Mat& full, const View& v, const SnapshotInput& in, const std::string& label) {
  // Draw into the panel's own region so that nothing spills into the other one.
  cv::Mat img = full(cv::Rect(v.x_offset, kHeader, kPanel, kPanel));
  img.setTo(cv::Scalar(250, 250, 250));
  // A 10 cm grid.
  for (double g = -5; g <= 5; g += 0.1) {
    Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();
    a[v.u_axis] = b[v.u_axis] = g;
    a[v.v_axis] = -5;
    b[v.v_axis] = 5;
    cv::line(img, v.Px(a), v.Px(b), cv::Scalar(232, 232, 232), 1);
    std::swap(a[v.u_axis], a[v.v_axis]);
    std::swap(b[v.u_axis], b[v.v_axis]);
    a[v.v_axis] = b[v.v_axis] = g;
    a[v.u_axis] = -5;
    b[v.u_axis] = 5;
    cv::line(img, v.Px(a), v.Px(b), cv::Scalar(232, 232, 232), 1);
  }
  if (in.world) {
    DrawGeometry(img, v, in.world->ExportRenderGeometry(), in.target);
  } else {
    DrawScene(img, v, in);
  }
  DrawArm(img, v, in);
  for (size_t i = 1; i < in.p_W_tcp_path.size(); ++i)
    cv::line(img, v.Px(in.p_W_tcp_path[i - 1]), v.Px(in.p_W_tcp_path[i]), kPath, 2, cv::LINE_AA);
  // Stems on top (in the top view they hide under the arm): the axis at the target's height.
  if (v.v_axis == 1 && in.scene) {
    const double z = in.target.valid() ? in.scene->fruit(in.target).p_W_center.z() : 1.0;
    for (int p = 0; p < static_cast<int>(in.scene->plants.size()); ++p)
      cv::circle(img, v.Px(in.world ? in.world->StemAxisAt(p, z) : in.scene->StemAxisAt(p, z)),
                 std::max(3, v.Len(in.scene->plants[p].stem.front().radius_m)), kStem, cv::FILLED,
                 cv::LINE_AA);
  }
  if (in.p_W_stem_estimate)
    cv::drawMarker(img, v.Px(*in.p_W_stem_estimate), kEstimate, cv::MARKER_CROSS, 14, 2);
  cv::putText(img, label, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, kText, 1, cv::LINE_AA);
}

/// The world rendered from a camera (the built-in observer aimed at the motion), with the
/// TCP path, the stem estimate beside the simulated stem, and the target.
void DrawPerspective(cv::Mat& full, int x_offset, const SnapshotInput& in) {
  cv::Mat panel = full(cv::Rect(x_offset, kHeader, kPanel, kPanel));
  CameraConfig camera = *in.perspective;
  CameraIntrinsics& K = camera.intrinsics;
  const double scale = static_cast<double>(kPanel) / K.width;
  K.fx *= scale, K.fy *= scale;
  K.width = K.height = kPanel;
  K.cx = K.cy = 0.5 * (kPanel - 1);
  K.far_m = std::max(K.far_m, 20.0);
  TrialOverlay overlay;
  overlay.p_W_tcp_path = in.p_W_tcp_path;
  overlay.p_W_stem_estimate = in.p_W_stem_estimate;
  if (in.target.valid()) {
    const Eigen::Vector3d p_WF0 = in.scene->fruit(in.target).p_W_center;  // as generated
    if (camera.name == "observer" && !in.p_W_tcp_path.empty())
      camera = AimObserver(camera, in.p_W_tcp_path.front(), p_WF0);
    overlay.p_W_stem_true = in.world->StemAxisAt(in.target.plant, p_WF0.z());
    overlay.p_W_target = in.world->FruitPose(in.target).translation();
  }
  DepthCamera renderer(K);
  DepthFrame frame;
  cv::Mat img;
  DrawTrialView(*in.world, CameraPose(camera, *in.world), &renderer, &frame, overlay, &img);
  DrawCaption(&img, {"perspective: camera '" + camera.name +
                     "' aimed at the motion, simulated state at the end"});
  DrawLegend(&img);
  img.copyTo(panel);
}

}  // namespace

void WriteSnapshot(const SnapshotInput& in, const std::string& png_file) {
  CROPSIM_CHECK(in.scene && in.robot, "snapshot needs a scene and a robot");
  const SceneSpec& scene = *in.scene;
  // Frame the target plant (or the first) and the robot base.
  const int p = in.target.valid() ? in.target.plant : 0;
  Eigen::Vector3d focus = scene.X_WB.translation();
  double top = 2.0;
  if (!scene.plants.empty()) {
    focus = 0.5 * (focus + scene.StemAxisAt(p, 0));
    top = std::max(1.0, scene.plants[p].height_m());
  }
  const double span_x =
      std::abs(scene.plants.empty() ? 1.0
                                    : scene.StemAxisAt(p, 0).x() - scene.X_WB.translation().x()) +
      0.8;
  View topv, side;
  topv.scale = side.scale = kPanel / std::max({span_x, 1.2, std::min(top, 2.2) + 0.2});
  topv.u_axis = 0;
  topv.v_axis = 1;
  topv.u0 = focus.x();
  topv.v0 = focus.y();
  side.u_axis = 0;
  side.v_axis = 2;
  side.u0 = focus.x();
  side.v0 = 0.5 * std::min(top, 2.2);
  side.x_offset = kPanel + 10;
  const bool perspective = in.perspective && in.world;
  cv::Mat img(kPanel + kHeader + 30, (perspective ? 3 : 2) * kPanel + (perspective ? 20 : 10),
              CV_8UC3, cv::Scalar(255, 255, 255));
  DrawPanel(img, topv, in, "top view: x right, y up (10 cm grid)");
  DrawPanel(img, side, in, "side view: x right, z up (10 cm grid)");
  if (perspective) DrawPerspective(img, 2 * kPanel + 20, in);
  cv::putText(img, in.title, cv::Point(8, 26), cv::FONT_HERSHEY_SIMPLEX, 0.6, kText, 1,
              cv::LINE_AA);
  cv::putText(img,
              "red: TCP path   orange: target fruit   blue +: stem centre given to the planner   "
              "grey: arm, light to dark along the motion",
              cv::Point(8, kPanel + kHeader + 22), cv::FONT_HERSHEY_SIMPLEX, 0.42, kText, 1,
              cv::LINE_AA);
  if (!cv::imwrite(png_file, img)) throw InputError(png_file + ": cannot write the snapshot PNG");
}

}  // namespace cropsim::sim
