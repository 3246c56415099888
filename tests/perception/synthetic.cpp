#include "synthetic.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/random.h"

namespace cropsim::testing {
namespace {

struct Hit {
  double t = std::numeric_limits<double>::infinity();
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();  // in W
};

/// Ray o + t·d (in P) against a unit sphere after scaling by the semi-axes.
bool HitEllipsoid(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& s,
                  double* t, Eigen::Vector3d* n) {
  const Eigen::Vector3d os = o.cwiseQuotient(s), ds = d.cwiseQuotient(s);
  const double a = ds.squaredNorm(), b = 2 * os.dot(ds), c = os.squaredNorm() - 1;
  const double disc = b * b - 4 * a * c;
  if (disc < 0) return false;
  const double t0 = (-b - std::sqrt(disc)) / (2 * a);
  if (t0 <= 1e-9) return false;
  *t = t0;
  const Eigen::Vector3d p = o + t0 * d;
  *n = p.cwiseQuotient(s.cwiseProduct(s)).normalized();
  return true;
}

bool HitCylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double L, double* t,
                 Eigen::Vector3d* n) {
  double best = std::numeric_limits<double>::infinity();
  const double a = d.x() * d.x() + d.y() * d.y();
  const double b = 2 * (o.x() * d.x() + o.y() * d.y());
  const double c = o.x() * o.x() + o.y() * o.y() - r * r;
  const double disc = b * b - 4 * a * c;
  if (a > 1e-15 && disc >= 0) {
    const double t0 = (-b - std::sqrt(disc)) / (2 * a);
    if (t0 > 1e-9 && std::abs(o.z() + t0 * d.z()) <= L / 2) {
      best = t0;
      const Eigen::Vector3d p = o + t0 * d;
      *n = Eigen::Vector3d(p.x(), p.y(), 0).normalized();
    }
  }
  for (double zc : {-L / 2, L / 2}) {
    if (std::abs(d.z()) < 1e-15) continue;
    const double tc = (zc - o.z()) / d.z();
    if (tc <= 1e-9 || tc >= best) continue;
    const Eigen::Vector3d p = o + tc * d;
    if (p.x() * p.x() + p.y() * p.y() > r * r) continue;
    best = tc;
    *n = Eigen::Vector3d(0, 0, zc > 0 ? 1 : -1);
  }
  if (!std::isfinite(best)) return false;
  *t = best;
  return true;
}

bool HitBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& h, double* t,
            Eigen::Vector3d* n) {
  double tmin = -1e300, tmax = 1e300;
  int axis = 0;
  double sign = 1;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-15) {
      if (std::abs(o[k]) > h[k]) return false;
      continue;
    }
    double t1 = (-h[k] - o[k]) / d[k], t2 = (h[k] - o[k]) / d[k];
    double s = -1;
    if (t1 > t2) {
      std::swap(t1, t2);
      s = 1;
    }
    if (t1 > tmin) {
      tmin = t1;
      axis = k;
      sign = s;
    }
    tmax = std::min(tmax, t2);
  }
  if (tmin > tmax || tmin <= 1e-9) return false;
  *t = tmin;
  *n = Eigen::Vector3d::Zero();
  (*n)[axis] = sign;
  return true;
}

bool HitLeaf(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double L, double w, double* t,
             Eigen::Vector3d* n) {
  if (std::abs(d.z()) < 1e-15) return false;
  const double tc = -o.z() / d.z();
  if (tc <= 1e-9) return false;
  const Eigen::Vector3d p = o + tc * d;
  if (p.x() < 0 || p.x() > L) return false;
  if (std::abs(p.y()) > 0.5 * w * LeafBladeHalfWidthFraction(p.x() / L)) return false;
  *t = tc;
  *n = Eigen::Vector3d(0, 0, d.z() > 0 ? -1 : 1);
  return true;
}

uint8_t ToSrgb(double linear) {
  const double c = std::clamp(linear, 0.0, 1.0);
  const double s = c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055;
  return static_cast<uint8_t>(std::lround(255 * s));
}

}  // namespace

DepthFrame RenderSynthetic(const RenderGeometry& geometry, const CameraIntrinsics& K,
                           const Eigen::Isometry3d& X_WC, const SyntheticOptions& options) {
  DepthFrame f;
  f.intrinsics = K;
  f.X_WC = X_WC;
  const size_t n = static_cast<size_t>(K.width) * K.height;
  f.depth_m.assign(n, std::numeric_limits<float>::quiet_NaN());
  f.rgb.assign(3 * n, 0);
  f.labels.assign(n, 0);
  Rng rng(options.seed);
  const Eigen::Vector3d o_W = X_WC.translation();
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d ray_C = K.Ray(u, v);
      const Eigen::Vector3d d_W = X_WC.linear() * ray_C;  // t along it = depth z
      double best = std::numeric_limits<double>::infinity();
      Eigen::Vector3d n_W = Eigen::Vector3d::UnitZ();
      uint32_t label = 0;
      Material mat;
      for (const RenderPrimitive& p : geometry.primitives) {
        const Eigen::Isometry3d X_PW = p.X_WP.inverse();
        const Eigen::Vector3d o = X_PW * o_W, d = X_PW.linear() * d_W;
        double t;
        Eigen::Vector3d nP;
        bool hit = false;
        switch (p.shape) {
          case PrimitiveShape::kSphere:
            hit = HitEllipsoid(o, d, Eigen::Vector3d::Constant(p.radius_m), &t, &nP);
            break;
          case PrimitiveShape::kEllipsoid:
            hit = HitEllipsoid(o, d, p.semi_axes_m, &t, &nP);
            break;
          case PrimitiveShape::kCylinder:
          case PrimitiveShape::kCapsule:
            hit = HitCylinder(o, d, p.radius_m, p.length_m, &t, &nP);
            break;
          case PrimitiveShape::kBox:
            hit = HitBox(o, d, p.half_extents_m, &t, &nP);
            break;
          case PrimitiveShape::kLeafBlade:
            hit = HitLeaf(o, d, p.length_m, p.width_m, &t, &nP);
            break;
        }
        if (hit && t < best) {
          best = t;
          n_W = p.X_WP.linear() * nP;
          label = p.label.Code();
          mat = p.material;
        }
      }
      if (geometry.has_ground && std::abs(d_W.z()) > 1e-12) {
        const double t = (geometry.ground_z_m - o_W.z()) / d_W.z();
        if (t > 1e-9 && t < best) {
          best = t;
          n_W = Eigen::Vector3d::UnitZ();
          InstanceLabel g;
          g.kind = PartKind::kGround;
          label = g.Code();
          mat = geometry.ground_material;
        }
      }
      if (!std::isfinite(best) || best < K.near_m || best > K.far_m) continue;
      const size_t i = static_cast<size_t>(v) * K.width + u;
      double z = best;
      if (options.d435_noise) z += rng.Normal() * z * z * 0.08 / (K.fx * 0.05);
      f.depth_m[i] = static_cast<float>(z);
      f.labels[i] = label;
      const double shade = 0.35 + 0.65 * std::abs(n_W.dot(d_W.normalized()));
      for (int c = 0; c < 3; ++c) f.rgb[3 * i + c] = ToSrgb(mat.rgb[c] * shade);
    }
  }
  return f;
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& p_W, const Eigen::Vector3d& target_W) {
  const Eigen::Vector3d z = (target_W - p_W).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = x;
  X.linear().col(1) = y;
  X.linear().col(2) = z;
  X.translation() = p_W;
  return X;
}

RenderPrimitive StemPrimitive(const Eigen::Vector3d& bottom, const Eigen::Vector3d& top,
                              double radius_m, int plant, int index) {
  RenderPrimitive p;
  p.shape = PrimitiveShape::kCylinder;
  const Eigen::Vector3d d = (top - bottom).normalized();
  p.X_WP.linear() =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d).toRotationMatrix();
  p.X_WP.translation() = 0.5 * (bottom + top);
  p.radius_m = radius_m;
  p.length_m = (top - bottom).norm();
  p.label = {plant, PartKind::kStem, index};
  p.material.rgb = Eigen::Vector3f(0.18f, 0.42f, 0.08f);
  return p;
}

RenderPrimitive FruitPrimitive(const Eigen::Vector3d& center, double radius_m, double half_length_m,
                               int plant, int index) {
  RenderPrimitive p;
  p.shape = PrimitiveShape::kEllipsoid;
  p.X_WP.translation() = center;
  p.semi_axes_m = Eigen::Vector3d(radius_m, radius_m, half_length_m);
  p.label = {plant, PartKind::kFruit, index};
  p.material.rgb = Eigen::Vector3f(0.65f, 0.04f, 0.02f);
  return p;
}

RenderPrimitive LeafPrimitive(const Eigen::Isometry3d& X_WP, double length_m, double width_m,
                              int plant, int index) {
  RenderPrimitive p;
  p.shape = PrimitiveShape::kLeafBlade;
  p.X_WP = X_WP;
  p.length_m = length_m;
  p.width_m = width_m;
  p.label = {plant, PartKind::kLeaf, index};
  p.material.rgb = Eigen::Vector3f(0.12f, 0.38f, 0.06f);
  return p;
}

}  // namespace cropsim::testing
