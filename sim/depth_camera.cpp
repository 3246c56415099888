#include "sim/depth_camera.h"

#include <algorithm>
#include <cmath>
#include <limits>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include "core/error.h"
#include "sim/depth_camera_noise.h"
#include "sim/surface_texture.h"

namespace cropsim::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kTile = 8;  // [px]

/// Entering hit of o + t d (t > 0) with the sphere |p| = r, or +∞ (also from inside).
inline double HitSphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r) {
  const double c = o.squaredNorm() - r * r;
  const double b = o.dot(d);
  if (c <= 0 || b >= 0) return kInf;
  const double disc = b * b - d.squaredNorm() * c;
  if (disc < 0) return kInf;
  return c / (-b + std::sqrt(disc));  // the near root, without cancellation
}

/// Entering hit of the infinite cylinder x² + y² = r² with |z| ≤ h.
inline double HitCylinderSide(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r,
                              double h) {
  const double c = o.x() * o.x() + o.y() * o.y() - r * r;
  const double b = o.x() * d.x() + o.y() * d.y();
  if (c <= 0 || b >= 0) return kInf;
  const double a = d.x() * d.x() + d.y() * d.y();
  const double disc = b * b - a * c;
  if (disc < 0) return kInf;
  const double t = c / (-b + std::sqrt(disc));
  return std::abs(o.z() + t * d.z()) <= h ? t : kInf;
}

inline double HitCylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double h) {
  double best = HitCylinderSide(o, d, r, h);
  for (double s : {1.0, -1.0}) {  // caps, approached from outside
    if (s * o.z() > h && s * d.z() < 0) {
      const double t = (s * h - o.z()) / d.z();
      const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
      if (x * x + y * y <= r * r) best = std::min(best, t);
    }
  }
  return best;
}

inline double HitCapsule(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double h) {
  const double zc = std::clamp(o.z(), -h, h);
  if (Eigen::Vector3d(o.x(), o.y(), o.z() - zc).squaredNorm() <= r * r) return kInf;  // inside
  // The capsule is the union of a cylinder and two spheres: its entry is the first entry
  // into any of them.
  double best = HitCylinderSide(o, d, r, h);
  best = std::min(best, HitSphere(o - Eigen::Vector3d(0, 0, h), d, r));
  best = std::min(best, HitSphere(o + Eigen::Vector3d(0, 0, h), d, r));
  return best;
}

inline double HitBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& e) {
  double t_near = -kInf, t_far = kInf;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0) {
      if (std::abs(o[i]) > e[i]) return kInf;
      continue;
    }
    const double inv = 1.0 / d[i];
    double t1 = (-e[i] - o[i]) * inv, t2 = (e[i] - o[i]) * inv;
    if (t1 > t2) std::swap(t1, t2);
    t_near = std::max(t_near, t1);
    t_far = std::min(t_far, t2);
  }
  return t_near <= t_far && t_near > 0 ? t_near : kInf;
}

inline double HitLeaf(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double length,
                      double width) {
  if (d.z() == 0) return kInf;
  const double t = -o.z() / d.z();
  if (!(t > 0)) return kInf;
  const double x = o.x() + t * d.x();
  if (x <= 0 || x >= length) return kInf;
  const double y = o.y() + t * d.y();
  return std::abs(y) <= 0.5 * width * LeafBladeHalfWidthFraction(x / length) ? t : kInf;
}

/// Hit in the primitive's frame P.
inline double HitLocal(const RenderPrimitive& p, const Eigen::Vector3d& o,
                       const Eigen::Vector3d& d) {
  switch (p.shape) {
    case PrimitiveShape::kSphere:
      return HitSphere(o, d, p.radius_m);
    case PrimitiveShape::kEllipsoid: {
      const Eigen::Vector3d inv = p.semi_axes_m.cwiseInverse();
      return HitSphere(o.cwiseProduct(inv), d.cwiseProduct(inv), 1.0);
    }
    case PrimitiveShape::kCylinder:
      return HitCylinder(o, d, p.radius_m, 0.5 * p.length_m);
    case PrimitiveShape::kCapsule:
      return HitCapsule(o, d, p.radius_m, 0.5 * p.length_m);
    case PrimitiveShape::kBox:
      return HitBox(o, d, p.half_extents_m);
    case PrimitiveShape::kLeafBlade:
      return HitLeaf(o, d, p.length_m, p.width_m);
  }
  return kInf;
}

/// Outward normal in P at a surface point q_P (leaf: +z; the caller faces it to the ray).
Eigen::Vector3d NormalLocal(const RenderPrimitive& p, const Eigen::Vector3d& q) {
  switch (p.shape) {
    case PrimitiveShape::kSphere:
      return q;
    case PrimitiveShape::kEllipsoid:
      return q.cwiseQuotient(p.semi_axes_m.cwiseAbs2());
    case PrimitiveShape::kCylinder: {
      const double h = 0.5 * p.length_m;
      const double radial = std::sqrt(q.x() * q.x() + q.y() * q.y()) - p.radius_m;
      const double axial = std::abs(q.z()) - h;
      if (axial > radial) return {0, 0, q.z() > 0 ? 1.0 : -1.0};
      return {q.x(), q.y(), 0};
    }
    case PrimitiveShape::kCapsule: {
      const double h = 0.5 * p.length_m;
      return q - Eigen::Vector3d(0, 0, std::clamp(q.z(), -h, h));
    }
    case PrimitiveShape::kBox: {
      int axis = 0;
      double best = -kInf;
      for (int i = 0; i < 3; ++i) {
        const double s = std::abs(q[i]) / std::max(p.half_extents_m[i], 1e-12);
        if (s > best) best = s, axis = i;
      }
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[axis] = q[axis] > 0 ? 1 : -1;
      return n;
    }
    case PrimitiveShape::kLeafBlade:
      return Eigen::Vector3d::UnitZ();
  }
  return Eigen::Vector3d::UnitZ();
}

/// Oriented bounding box of a primitive in P: centre and half extents.
void LocalBox(const RenderPrimitive& p, Eigen::Vector3d* c, Eigen::Vector3d* e) {
  *c = Eigen::Vector3d::Zero();
  switch (p.shape) {
    case PrimitiveShape::kSphere:
      *e = Eigen::Vector3d::Constant(p.radius_m);
      return;
    case PrimitiveShape::kEllipsoid:
      *e = p.semi_axes_m.cwiseAbs();
      return;
    case PrimitiveShape::kCylinder:
      *e = Eigen::Vector3d(p.radius_m, p.radius_m, 0.5 * p.length_m);
      return;
    case PrimitiveShape::kCapsule:
      *e = Eigen::Vector3d(p.radius_m, p.radius_m, 0.5 * p.length_m + p.radius_m);
      return;
    case PrimitiveShape::kBox:
      *e = p.half_extents_m.cwiseAbs();
      return;
    case PrimitiveShape::kLeafBlade:
      *c = Eigen::Vector3d(0.5 * p.length_m, 0, 0);
      *e = Eigen::Vector3d(0.5 * p.length_m, 0.5 * p.width_m, 1e-9);
      return;
  }
}

/// Linear [0, 1] → 8-bit sRGB through a table (pow per channel was most of a frame's time).
class SrgbTable {
 public:
  static constexpr int kSize = 4096;
  SrgbTable() {
    for (int i = 0; i < kSize; ++i) {
      const double c = static_cast<double>(i) / (kSize - 1);
      const double s = c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055;
      table_[i] = static_cast<uint8_t>(std::lround(255.0 * s));
    }
  }
  uint8_t operator()(double linear) const {
    const double c = std::clamp(linear, 0.0, 1.0);
    return table_[static_cast<int>(c * (kSize - 1) + 0.5)];
  }

 private:
  uint8_t table_[kSize];
};
const SrgbTable kSrgb;

/// 1/√x to about 1e-7 relative (shading and noise σ only; depth stays exact): the SSE
/// estimate and one Newton step, where sqrt and a division cost ~40 cycles in a chain.
inline double FastRsqrt(double x) {
#if defined(__SSE__)
  const float xf = static_cast<float>(x);
  const float r = _mm_cvtss_f32(_mm_rsqrt_ss(_mm_set_ss(xf)));
  return r * (1.5f - 0.5f * xf * r * r);
#else
  return 1 / std::sqrt(x);
#endif
}

/// x^40 by squaring (the highlight's exponent).
inline double Pow40(double x) {
  const double x2 = x * x, x4 = x2 * x2, x8 = x4 * x4, x16 = x8 * x8, x32 = x16 * x16;
  return x32 * x8;
}

}  // namespace

const char* NoiseModelName(NoiseModel model) { return NameOf(kNoiseModelNames, model); }

std::vector<std::string> NoiseModelNames() { return EnumNameList(kNoiseModelNames); }

NoiseParams NoiseParams::ForModel(NoiseModel model) {
  NoiseParams n;
  n.model = model;
  switch (model) {
    case NoiseModel::kNone:
      n.depth_unit_m = 0;
      break;
    case NoiseModel::kGaussianD435:  // baseline 50 mm, HFOV 87°: f ≈ 447 px at 848 px
      n.depth_unit_m = 1e-4;  // the configurable depth unit at 100 µm (1 mm would swamp σ < 0.5 mm)
      n.focal_px = 447;
      n.baseline_m = 0.050;
      n.min_range_m = 0.17;
      n.max_range_m = 10;
      n.dropout_gain = 0.6;
      n.edge_fraction = 0.5;
      break;
    case NoiseModel::kGaussianD415:  // baseline 55 mm, HFOV 65°: f ≈ 1005 px at 1280 px
      n.depth_unit_m = 1e-4;
      n.focal_px = 1005;
      n.baseline_m = 0.055;
      n.min_range_m = 0.3;  // assumed (the datasheet's minimum depth at a reduced resolution)
      n.max_range_m = 10;
      n.dropout_gain = 0.6;
      n.edge_fraction = 0.5;
      break;
    case NoiseModel::kGaussianKinectV1:  // structured light: f 580 px, B 75 mm, 1/8 px disparity
      n.focal_px = 580;
      n.baseline_m = 0.075;
      n.depth_unit_m = 0;
      n.disparity_step_px = 0.125;
      n.min_range_m = 0.5;
      n.max_range_m = 4.0;
      n.dropout_gain = 1.0;
      n.edge_fraction = 0.5;
      break;
    case NoiseModel::kD435:  // stereo: the formula's figures at the matched resolution only
    case NoiseModel::kD415:
    case NoiseModel::kCropsStereo: {
      const StereoParams s = StereoParams::ForModel(model);
      n.subpixel_px = s.subpixel_px;
      n.focal_px = s.focal_px > 0 ? s.focal_px : CameraIntrinsics().fx;
      n.baseline_m = s.baseline_m;
      n.min_range_m = s.min_range_m;
      n.max_range_m = s.max_range_m;
      break;
    }
  }
  return n;
}

double NoiseParams::AxialSigma(double z, double theta) const {
  switch (model) {
    case NoiseModel::kNone:
      return 0;
    case NoiseModel::kGaussianD435:
    case NoiseModel::kGaussianD415:
    case NoiseModel::kD435:
    case NoiseModel::kD415:
    case NoiseModel::kCropsStereo:
      return z * z * subpixel_px / (focal_px * baseline_m);  // an RMS, not squared again
    case NoiseModel::kGaussianKinectV1: {
      const double th = std::min(theta, 89.0 * M_PI / 180);
      const double g = th / (M_PI / 2 - th);
      return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4) + 0.0001 / std::sqrt(z) * g * g;
    }
  }
  return 0;
}

double NoiseParams::QuantumAt(double z) const {
  if (disparity_step_px > 0) return z * z / (focal_px * baseline_m) * disparity_step_px;
  return depth_unit_m;
}

double NoiseParams::LateralSigmaPx(double theta) const {
  if (model != NoiseModel::kGaussianKinectV1) return 0;
  const double th = std::min(theta, 89.0 * M_PI / 180);
  return 0.8 + 0.035 * th / (M_PI / 2 - th);
}

DepthCamera::DepthCamera(const CameraIntrinsics& intrinsics, const NoiseParams& noise,
                         const StereoParams* stereo)
    : intrinsics_(intrinsics), noise_(noise) {
  const std::string why = intrinsics.Validate();
  if (!why.empty()) throw InputError("camera intrinsics: " + why);
  if (IsStereoModel(noise.model))
    stereo_ = std::make_unique<StereoCamera>(
        intrinsics, stereo ? *stereo : StereoParams::ForModel(noise.model));
}

double IntersectPrimitive(const RenderPrimitive& p, const Eigen::Vector3d& o_W,
                          const Eigen::Vector3d& d_W) {
  const Eigen::Isometry3d X_PW = p.X_WP.inverse();
  return HitLocal(p, X_PW * o_W, X_PW.linear() * d_W);
}

void DepthCamera::BinPrimitives(const RenderGeometry& g, const CameraIntrinsics& K,
                                const Eigen::Isometry3d& X_WC, std::vector<Prepared>* prepared,
                                Tiles* tiles) {
  const int W = K.width, H = K.height;
  const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
  tiles->resize(static_cast<size_t>(tiles_x) * tiles_y);
  for (auto& t : *tiles) t.clear();
  prepared->clear();
  const Eigen::Isometry3d X_CW = X_WC.inverse();
  for (const RenderPrimitive& p : g.primitives) {
    const Eigen::Isometry3d X_CP = X_CW * p.X_WP;
    Eigen::Vector3d c = Eigen::Vector3d::Zero(), e = Eigen::Vector3d::Zero();
    LocalBox(p, &c, &e);
    double z_min = kInf, u_lo = kInf, u_hi = -kInf, v_lo = kInf, v_hi = -kInf;
    bool behind = true, straddles = false;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d corner(k & 1 ? e.x() : -e.x(), k & 2 ? e.y() : -e.y(),
                                   k & 4 ? e.z() : -e.z());
      const Eigen::Vector3d q = X_CP * (c + corner);
      z_min = std::min(z_min, q.z());
      if (q.z() > 0) behind = false;
      if (q.z() < 1e-6) {
        straddles = true;
        continue;
      }
      const double u = K.fx * q.x() / q.z() + K.cx, v = K.fy * q.y() / q.z() + K.cy;
      u_lo = std::min(u_lo, u), u_hi = std::max(u_hi, u);
      v_lo = std::min(v_lo, v), v_hi = std::max(v_hi, v);
    }
    if (behind) continue;
    int tx0 = 0, tx1 = tiles_x - 1, ty0 = 0, ty1 = tiles_y - 1;
    int rect[4] = {0, W - 1, 0, H - 1};  // pixels whose centre the box may cover
    if (straddles) {
      z_min = 0;  // the box reaches behind the camera: every tile
    } else {
      // The box projects inside the hull of its projected corners: pixels whose centre
      // lies in [u_lo, u_hi] × [v_lo, v_hi] (rounded outwards).
      const int px0 = static_cast<int>(std::floor(u_lo)), px1 = static_cast<int>(std::ceil(u_hi));
      const int py0 = static_cast<int>(std::floor(v_lo)), py1 = static_cast<int>(std::ceil(v_hi));
      if (px1 < 0 || py1 < 0 || px0 >= W || py0 >= H) continue;
      rect[0] = std::max(px0, 0), rect[1] = std::min(px1, W - 1);
      rect[2] = std::max(py0, 0), rect[3] = std::min(py1, H - 1);
      tx0 = rect[0] / kTile, tx1 = rect[1] / kTile;
      ty0 = rect[2] / kTile, ty1 = rect[3] / kTile;
    }
    const int index = static_cast<int>(prepared->size());
    const Eigen::Isometry3d X_PC = X_CP.inverse();
    prepared->push_back(
        {&p, X_PC.linear(), X_PC.translation(), {rect[0], rect[1], rect[2], rect[3]}});
    // Each candidate tile's frustum (four planes through the camera centre, bounding the
    // rays of its pixel centres with half a pixel to spare) against the box: thin stems and
    // leaves at a slant cover far fewer tiles than their rectangles.
    const Eigen::Vector3d c_C = X_CP * c;
    Eigen::Matrix3d A = X_CP.linear();
    for (int i = 0; i < 3; ++i) A.col(i) *= e[i];
    auto outside = [&](const Eigen::Vector3d& n) {
      const Eigen::Vector3d proj = (A.transpose() * n).cwiseAbs();
      return n.dot(c_C) + proj.sum() < 0;
    };
    for (int ty = ty0; ty <= ty1; ++ty) {
      const double y_top = (ty * kTile - 0.5 - K.cy) / K.fy;
      const double y_bottom = (std::min(H, (ty + 1) * kTile) - 0.5 - K.cy) / K.fy;
      if (outside({0, 1, -y_top}) || outside({0, -1, y_bottom})) continue;
      for (int tx = tx0; tx <= tx1; ++tx) {
        const double x_left = (tx * kTile - 0.5 - K.cx) / K.fx;
        const double x_right = (std::min(W, (tx + 1) * kTile) - 0.5 - K.cx) / K.fx;
        if (outside({1, 0, -x_left}) || outside({-1, 0, x_right})) continue;
        (*tiles)[ty * tiles_x + tx].emplace_back(z_min, index);
      }
    }
  }
  for (auto& t : *tiles) std::sort(t.begin(), t.end());
}

void DepthCamera::TraceTiles(const RenderGeometry& g, const CameraIntrinsics& K,
                             const Eigen::Isometry3d& X_WC, const std::vector<Prepared>& prepared,
                             const Tiles& tiles, std::vector<double>* t_out,
                             std::vector<int>* hit_out) {
  const int W = K.width, H = K.height;
  const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
  const size_t n = static_cast<size_t>(W) * H;
  t_out->resize(n);  // every pixel is written below
  hit_out->resize(n);
  std::vector<double> xs(W);
  for (int u = 0; u < W; ++u) xs[u] = (u - K.cx) / K.fx;
  const Eigen::Vector3d o_W = X_WC.translation();
  const Eigen::Vector3d R2 = X_WC.linear().row(2).transpose();  // z_W of a direction in C
  const bool ground = g.has_ground && o_W.z() > g.ground_z_m;
  // Per tile, primitive by primitive front to back (the shape's test and its pose stay in
  // registers), over the pixels of the primitive's rectangle only; a pixel skips a primitive
  // whose box lies behind its nearest hit, and the tile stops once every pixel has.
  double best[kTile * kTile];
  int who[kTile * kTile];
  for (int ty = 0; ty < tiles_y; ++ty) {
    for (int tx = 0; tx < tiles_x; ++tx) {
      const int u0 = tx * kTile, v0 = ty * kTile;
      const int u1 = std::min(W, u0 + kTile), v1 = std::min(H, v0 + kTile);
      double farthest = 0;
      std::fill(best, best + kTile * kTile, 0.0);  // slots outside the image never hold a hit
      for (int v = v0; v < v1; ++v) {
        const double y = (v - K.cy) / K.fy;
        for (int u = u0; u < u1; ++u) {
          const int j = (v - v0) * kTile + (u - u0);
          best[j] = kInf, who[j] = -1;
          if (ground) {
            const double dz = R2.dot(Eigen::Vector3d(xs[u], y, 1.0));
            if (dz < 0) best[j] = (g.ground_z_m - o_W.z()) / dz, who[j] = -2;
          }
          farthest = std::max(farthest, best[j]);
        }
      }
      for (const auto& [z_min, i] : tiles[ty * tiles_x + tx]) {
        if (z_min >= farthest) break;
        const Prepared& pr = prepared[i];
        const int pu0 = std::max(u0, pr.rect[0]), pu1 = std::min(u1 - 1, pr.rect[1]);
        const int pv0 = std::max(v0, pr.rect[2]), pv1 = std::min(v1 - 1, pr.rect[3]);
        auto sweep = [&](auto&& hit) {
          for (int v = pv0; v <= pv1; ++v) {
            const double y = (v - K.cy) / K.fy;
            for (int u = pu0; u <= pu1; ++u) {
              const int j = (v - v0) * kTile + (u - u0);
              if (z_min >= best[j]) continue;
              const double t = hit(pr.o_P, pr.R_PC * Eigen::Vector3d(xs[u], y, 1.0));
              if (t < best[j]) best[j] = t, who[j] = i;
            }
          }
        };
        const RenderPrimitive& p = *pr.prim;
        switch (p.shape) {
          case PrimitiveShape::kSphere:
            sweep([r = p.radius_m](const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
              return HitSphere(o, d, r);
            });
            break;
          case PrimitiveShape::kCylinder:
            sweep([r = p.radius_m, h = 0.5 * p.length_m](const Eigen::Vector3d& o,
                                                         const Eigen::Vector3d& d) {
              return HitCylinder(o, d, r, h);
            });
            break;
          case PrimitiveShape::kCapsule:
            sweep([r = p.radius_m, h = 0.5 * p.length_m](const Eigen::Vector3d& o,
                                                         const Eigen::Vector3d& d) {
              return HitCapsule(o, d, r, h);
            });
            break;
          case PrimitiveShape::kLeafBlade:
            sweep([l = p.length_m, w = p.width_m](const Eigen::Vector3d& o,
                                                  const Eigen::Vector3d& d) {
              return HitLeaf(o, d, l, w);
            });
            break;
          default:
            sweep([&p](const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
              return HitLocal(p, o, d);
            });
        }
        farthest = 0;
        for (int j = 0; j < kTile * kTile; ++j) farthest = std::max(farthest, best[j]);
      }
      for (int v = v0; v < v1; ++v) {
        for (int u = u0; u < u1; ++u) {
          const int j = (v - v0) * kTile + (u - u0);
          const size_t k = static_cast<size_t>(v) * W + u;
          (*t_out)[k] = best[j];
          (*hit_out)[k] = who[j];
        }
      }
    }
  }
}

void DepthCamera::Trace(const RenderGeometry& g, const Eigen::Isometry3d& X_WC) {
  BinPrimitives(g, intrinsics_, X_WC, &prepared_, &tiles_);
  TraceTiles(g, intrinsics_, X_WC, prepared_, tiles_, &t_, &hit_);
}

void DepthCamera::Shade(const RenderGeometry& g, const Eigen::Isometry3d& X_WC, DepthFrame* f) {
  const CameraIntrinsics& K = intrinsics_;
  const int W = K.width, H = K.height;
  const size_t n = static_cast<size_t>(W) * H;
  // Every pixel is written below: resizing keeps a reused frame's pages.
  f->depth_m.resize(n);
  f->rgb.resize(3 * n);
  f->labels.resize(n);
  cos_.resize(n);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Shading in C: the sun from above (in W), the view direction −d_C/|d_C|.
  const Eigen::Matrix3d R_CW = X_WC.linear().transpose();
  const Eigen::Vector3d sun_C = R_CW * g.sun_direction_W;
  const Eigen::Vector3d up_C = R_CW.col(2);  // the ground's normal
  const double sun_z = g.sun_direction_W.z();
  const double sun = g.sun_level;
  // Lambert: sky-like ambient, the sun and a head lamp; Blinn highlight; the surface texture.
  auto paint = [&](uint8_t* rgb, const Material& mat, double n_dot_sun, double cos_i, double spec,
                   float texture) {
    const double diffuse = (0.18 + sun * std::max(0.0, n_dot_sun) + 0.4 * cos_i) * texture;
    for (int c = 0; c < 3; ++c) rgb[c] = kSrgb(mat.rgb[c] * diffuse + 0.6 * spec);
  };
  const SurfaceTexture& tex = Texture();
  // The ground's colour depends on the incidence alone: a table over cos θ.
  constexpr int kGroundSteps = 1024;
  uint8_t ground_rgb[kGroundSteps][3];
  for (int i = 0; i < kGroundSteps; ++i)
    paint(ground_rgb[i], g.ground_material, sun_z, static_cast<double>(i) / (kGroundSteps - 1), 0,
          1.0f);
  const uint32_t ground_code = InstanceLabel{-1, PartKind::kGround, -1}.Code();
  for (Prepared& pr : prepared_) pr.label = pr.prim->label.Code();
  std::vector<double> xs(W);
  for (int u = 0; u < W; ++u) xs[u] = (u - K.cx) / K.fx;
  for (int v = 0; v < H; ++v) {
    const double y = (v - K.cy) / K.fy;
    for (int u = 0; u < W; ++u) {
      const size_t k = static_cast<size_t>(v) * W + u;
      const int who = hit_[k];
      uint8_t* rgb = &f->rgb[3 * k];
      if (who == -1) {  // the greenhouse roof, seen through
        rgb[0] = 196, rgb[1] = 206, rgb[2] = 214;
        f->depth_m[k] = nan;
        f->labels[k] = 0;
        cos_[k] = 0;
        continue;
      }
      const Eigen::Vector3d d_C(xs[u], y, 1.0);
      const double inv_len = FastRsqrt(xs[u] * xs[u] + y * y + 1);
      const double t = t_[k];
      f->depth_m[k] = t >= K.near_m && t <= K.far_m ? static_cast<float>(t) : nan;
      if (who == -2) {
        const double cos_i = std::clamp(-up_C.dot(d_C) * inv_len, 0.0, 1.0);
        cos_[k] = static_cast<float>(cos_i);
        f->labels[k] = ground_code;
        const uint8_t* c = ground_rgb[static_cast<int>(cos_i * (kGroundSteps - 1) + 0.5)];
        rgb[0] = c[0], rgb[1] = c[1], rgb[2] = c[2];
        continue;
      }
      const Eigen::Vector3d view_C = -inv_len * d_C;
      const Prepared& pr = prepared_[who];
      const Eigen::Vector3d q_P = pr.o_P + t * (pr.R_PC * d_C);
      Eigen::Vector3d n_C = pr.R_PC.transpose() * NormalLocal(*pr.prim, q_P);
      n_C *= FastRsqrt(n_C.squaredNorm());
      double cos_i = n_C.dot(view_C);
      if (cos_i < 0) n_C = -n_C, cos_i = -cos_i;  // two-sided leaves
      cos_i = std::min(cos_i, 1.0);
      const Material& mat = pr.prim->material;
      f->labels[k] = pr.label;
      cos_[k] = static_cast<float>(cos_i);
      double spec = 0;
      if (mat.specular > 0) {
        const Eigen::Vector3d half = sun_C + view_C;
        spec = mat.specular * Pow40(std::max(0.0, n_C.dot(half) * FastRsqrt(half.squaredNorm())));
      }
      paint(rgb, mat, n_C.dot(sun_C), cos_i, spec,
            mat.texture_amplitude > 0 ? tex.Factor(mat, q_P.cast<float>()) : 1.0f);
    }
  }
}

void DepthCamera::Surfaces::Resize(size_t n) {
  t.resize(n), cos.resize(n), primitive.resize(n);
  for (int i = 0; i < 3; ++i) n_C[i].resize(n), q_P[i].resize(n);
}

void DepthCamera::TraceSurfaces(const RenderGeometry& g, const Eigen::Isometry3d& X_WC,
                                Surfaces* out) {
  Trace(g, X_WC);
  SurfacesOfLastTrace(g, X_WC, out);
}

void DepthCamera::SurfacesOfLastTrace(const RenderGeometry& g, const Eigen::Isometry3d& X_WC,
                                      Surfaces* out) {
  const CameraIntrinsics& K = intrinsics_;
  const int W = K.width, H = K.height;
  out->Resize(static_cast<size_t>(W) * H);
  // In float (what Surfaces hold): the stereo images are lit from these and rounded to 8 bits.
  const Eigen::Matrix3f R_WC = X_WC.linear().cast<float>();
  const Eigen::Vector3f up_C = R_WC.row(2).transpose();
  const Eigen::Vector3f o_W = X_WC.translation().cast<float>();
  surface_R_PC_.resize(prepared_.size());
  surface_o_P_.resize(prepared_.size());
  for (size_t i = 0; i < prepared_.size(); ++i) {
    surface_R_PC_[i] = prepared_[i].R_PC.cast<float>();
    surface_o_P_[i] = prepared_[i].o_P.cast<float>();
  }
  surface_xs_.resize(W);
  for (int u = 0; u < W; ++u) surface_xs_[u] = static_cast<float>((u - K.cx) / K.fx);
  for (int v = 0; v < H; ++v) {
    const float y = static_cast<float>((v - K.cy) / K.fy);
    for (int u = 0; u < W; ++u) {
      const size_t k = static_cast<size_t>(v) * W + u;
      const int who = hit_[k];
      out->primitive[k] = who;
      const float t = static_cast<float>(t_[k]);
      out->t[k] = t;
      if (who == -1) {
        out->cos[k] = 0;
        continue;
      }
      const Eigen::Vector3f d_C(surface_xs_[u], y, 1.0f);
      const float inv_len = 1.0f / std::sqrt(d_C.squaredNorm());
      Eigen::Vector3f n_C, q_P;
      if (who == -2) {
        n_C = up_C;
        out->cos[k] = std::clamp(-up_C.dot(d_C) * inv_len, 0.f, 1.f);
        q_P = o_W + t * (R_WC * d_C);
      } else {
        q_P = surface_o_P_[who] + t * (surface_R_PC_[who] * d_C);
        n_C = surface_R_PC_[who].transpose() *
              NormalLocal(*prepared_[who].prim, q_P.cast<double>()).cast<float>();
        n_C *= 1.0f / std::sqrt(n_C.squaredNorm());
        float cos_i = -n_C.dot(d_C) * inv_len;
        if (cos_i < 0) n_C = -n_C, cos_i = -cos_i;
        out->cos[k] = std::min(cos_i, 1.0f);
        out->primitive[k] = static_cast<int>(prepared_[who].prim - g.primitives.data());
      }
      for (int i = 0; i < 3; ++i) out->n_C[i][k] = n_C[i], out->q_P[i][k] = q_P[i];
    }
  }
}

DepthFrame DepthCamera::Render(const RenderGeometry& geometry, const Eigen::Isometry3d& X_WC,
                               Rng* rng, double time_s) {
  DepthFrame frame;
  Render(geometry, X_WC, rng, time_s, &frame);
  return frame;
}

void DepthCamera::Render(const RenderGeometry& geometry, const Eigen::Isometry3d& X_WC, Rng* rng,
                         double time_s, DepthFrame* frame) {
  Render(geometry, nullptr, X_WC, rng, time_s, frame);
}

void DepthCamera::Render(const RenderGeometry& geometry, const RenderGeometry* second,
                         const Eigen::Isometry3d& X_WC, Rng* rng, double time_s,
                         DepthFrame* frame) {
  frame->intrinsics = intrinsics_;
  frame->X_WC = X_WC;
  frame->time_s = time_s;
  uint64_t key = 0;
  if (noise_.model != NoiseModel::kNone) {
    CROPSIM_CHECK(rng != nullptr, "DepthCamera::Render: a noise model needs a random stream");
    key = rng->NextU64();
  }
  Trace(geometry, X_WC);
  Shade(geometry, X_WC, frame);
  if (stereo_)
    stereo_->Render(geometry, second, X_WC, key, frame, this);
  else if (noise_.model != NoiseModel::kNone)
    AddDepthNoise(noise_, intrinsics_, t_.data(), cos_.data(), key, frame->depth_m.data(),
                  {&noise_floats_, &noise_bits_, &noise_ints_});
}

}  // namespace cropsim::sim
