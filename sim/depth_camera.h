#pragma once
/// sim::DepthCamera: render geometry + intrinsics + X_WC + a noise model → a DepthFrame
/// (depth, shaded RGB, instance labels). It knows nothing of Bullet: the world exports its
/// state as RenderGeometry (World::ExportRenderGeometry) and tests build one by hand.
///
/// Rendering casts one primary ray per pixel centre with analytic ray–primitive
/// intersections (in double precision, in each primitive's own frame). The acceleration is
/// a screen-space tile grid: each primitive's oriented bounding box is projected to a pixel
/// rectangle and listed in the 8 × 8 tiles whose frusta it meets, sorted by the nearest depth of
/// its box; a pixel tests a tile's primitives front to back and stops at the first whose box lies
/// behind the nearest hit so far. Closed solids count only entering hits (a camera inside its own
/// housing sees out of it); leaf blades are two-sided.
///
/// Noise (docs/parameters.md "Depth sensor noise"): axial Gaussian noise of the model's σ_z,
/// Kinect v1's lateral jitter, dropouts with probability gain·(1 − cos θ), mixed pixels
/// along depth edges, quantisation (stereo: the depth unit; Kinect: 1/8 px of disparity)
/// and NaN outside the sensor's range. σ_z is the total: the Gaussian part is reduced by the
/// quantisation's q²/12 so that the output's spread matches the published figures.
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/depth_frame.h"
#include "core/noise_model.h"
#include "core/random.h"
#include "core/render_geometry.h"
#include "sim/stereo_camera.h"

namespace cropsim::sim {

using cropsim::NoiseModel;  // core/noise_model.h: the enum and its name table
const char* NoiseModelName(NoiseModel model);
/// The names the scenario accepts: none, gaussian_d435, gaussian_d415, gaussian_kinect_v1,
/// d435, d415, crops_stereo.
std::vector<std::string> NoiseModelNames();

struct NoiseParams {
  NoiseModel model = NoiseModel::kNone;
  // Active stereo (D4xx): RMS_z = z² σ_sub / (f B), with the device's native focal length
  // (disparity is matched at the native resolution, whatever the rendered intrinsics).
  double subpixel_px = 0.08;     // σ_sub [px]
  double focal_px = 0;           // native focal length [px]
  double baseline_m = 0;         // [m]
  double depth_unit_m = 0;       // stereo output step [m] (D4xx: 1e-4); Kinect: 0 (disparity)
  double disparity_step_px = 0;  // Kinect v1: 1/8 px of disparity (f 580 px, B 75 mm)
  double min_range_m = 0;        // sensor's own range [m], intersected with near/far
  double max_range_m = 10;
  double dropout_gain = 0;    // p(no return) = gain · (1 − cos θ), θ the incidence angle
  double edge_fraction = 0;   // probability that a pixel on a depth edge returns a mixed depth
  double edge_jump_m = 0.02;  // a depth step larger than this between 4-neighbours is an edge
  /// The published defaults of a model.
  static NoiseParams ForModel(NoiseModel model);
  /// Axial σ_z [m] at depth z [m] and incidence angle θ [rad] (before quantisation).
  double AxialSigma(double z_m, double theta_rad) const;
  /// Quantisation step [m] at depth z (0: none).
  double QuantumAt(double z_m) const;
  /// Kinect v1 lateral σ [px] at incidence θ (0 for the others).
  double LateralSigmaPx(double theta_rad) const;
};

class DepthCamera {
 public:
  /// Throws InputError naming the field and value if the intrinsics are not usable. A stereo
  /// model (d435, d415, crops_stereo) matches a rendered pair with `stereo`'s settings
  /// (null: StereoParams::ForModel) and replaces the ideal depth with the matched one.
  explicit DepthCamera(const CameraIntrinsics& intrinsics, const NoiseParams& noise = {},
                       const StereoParams* stereo = nullptr);

  /// One frame of `geometry` seen from X_WC (C in REP 103 optical convention). `rng` keys
  /// the noise (one draw per frame; unused, may be null, for NoiseModel::kNone): pixel k's
  /// noise is drawn from a counter-based stream of (key, k), see depth_camera_rng.h.
  DepthFrame Render(const RenderGeometry& geometry, const Eigen::Isometry3d& X_WC, Rng* rng,
                    double time_s = 0);
  /// The same into `frame`, reusing its buffers (a camera loop's frames then cost no
  /// allocation or page faults).
  void Render(const RenderGeometry& geometry, const Eigen::Isometry3d& X_WC, Rng* rng,
              double time_s, DepthFrame* frame);
  /// A stereo model's frame whose second exposure sees `second` (crops_stereo: the world
  /// slide_time_s later); the others ignore it. `second` null: `geometry`.
  void Render(const RenderGeometry& geometry, const RenderGeometry* second,
              const Eigen::Isometry3d& X_WC, Rng* rng, double time_s, DepthFrame* frame);
  /// The stereo matcher (null for the per-pixel models).
  const StereoCamera* stereo() const { return stereo_.get(); }

  /// What each pixel sees from X_WC, for another sensor's shading (the stereo images): one
  /// array per field, so that the stereo light reads eight pixels with a load each.
  struct Surfaces {
    std::vector<float> t;        // depth along the optical axis [m] (+∞: nothing)
    std::vector<float> cos;      // |cos θ| between the ray and the normal
    std::vector<int> primitive;  // index into geometry.primitives; −2 the ground, −1 nothing
    std::vector<float> n_C[3];   // unit normal facing the camera, in C (x, y, z)
    std::vector<float> q_P[3];   // the point in the primitive's frame P (ground: in W) [m]
    void Resize(size_t n);       // where nothing is hit, n_C and q_P keep what they held
  };
  void TraceSurfaces(const RenderGeometry& geometry, const Eigen::Isometry3d& X_WC, Surfaces* out);
  /// The surfaces of the last frame's rays (`geometry` at X_WC, as Render traced them): a
  /// stereo camera whose left imager is this camera reuses them instead of tracing again.
  void SurfacesOfLastTrace(const RenderGeometry& geometry, const Eigen::Isometry3d& X_WC,
                           Surfaces* out);

  const CameraIntrinsics& intrinsics() const { return intrinsics_; }
  const NoiseParams& noise() const { return noise_; }
  /// Noise-free depth along the optical axis [m] of the last frame (+∞: no surface), and the
  /// cosine of the incidence angle there.
  const std::vector<double>& ideal_depth() const { return t_; }
  const std::vector<float>& cos_incidence() const { return cos_; }

 private:
  void Trace(const RenderGeometry& geometry, const Eigen::Isometry3d& X_WC);
  /// Shading, labels and the noise-free depth.
  void Shade(const RenderGeometry& geometry, const Eigen::Isometry3d& X_WC, DepthFrame* frame);

  CameraIntrinsics intrinsics_;
  NoiseParams noise_;
  // Scratch reused across frames.
  struct Prepared {
    const RenderPrimitive* prim;
    Eigen::Matrix3d R_PC;  // ray directions C → P
    Eigen::Vector3d o_P;   // camera origin in P
    int rect[4];           // pixel rectangle u0, u1, v0, v1 (inclusive) the box may cover
    uint32_t label = 0;    // InstanceLabel::Code of the primitive
  };
  /// Per 8 × 8 pixel tile: (nearest depth of a primitive's box, index into the prepared
  /// primitives), front to back.
  using Tiles = std::vector<std::vector<std::pair<double, int>>>;
  /// Trace's first phase: the primitives in view, with what their rays need, and the tiles
  /// each may cover (its box against the tile's frustum).
  static void BinPrimitives(const RenderGeometry& geometry, const CameraIntrinsics& K,
                            const Eigen::Isometry3d& X_WC, std::vector<Prepared>* prepared,
                            Tiles* tiles);
  /// Trace's second phase: per pixel, the nearest hit's depth (t) and what it hit (hit:
  /// index into prepared, −2 the ground, −1 nothing), tile by tile.
  static void TraceTiles(const RenderGeometry& geometry, const CameraIntrinsics& K,
                         const Eigen::Isometry3d& X_WC, const std::vector<Prepared>& prepared,
                         const Tiles& tiles, std::vector<double>* t, std::vector<int>* hit);
  std::vector<Prepared> prepared_;
  Tiles tiles_;
  std::vector<double> t_;            // per pixel: nearest hit depth
  std::vector<int> hit_;             // per pixel: primitive index, −2 ground, −1 none
  std::vector<float> cos_;           // per pixel: |cos θ|
  std::vector<float> noise_floats_;  // the noise pass's row scratch
  std::vector<uint64_t> noise_bits_;
  std::vector<int> noise_ints_;
  std::unique_ptr<StereoCamera> stereo_;
  // TraceSurfaces' per-primitive transforms and ray slopes in float.
  std::vector<Eigen::Matrix3f> surface_R_PC_;
  std::vector<Eigen::Vector3f> surface_o_P_;
  std::vector<float> surface_xs_;
};

/// Intersection of one ray with one primitive, for tests and the renderer: the ray
/// o_W + t d_W (t > 0), entering hits only (two-sided for leaf blades). Returns +∞ if none.
double IntersectPrimitive(const RenderPrimitive& primitive, const Eigen::Vector3d& o_W,
                          const Eigen::Vector3d& d_W);

}  // namespace cropsim::sim
