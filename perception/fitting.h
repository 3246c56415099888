#pragma once
/// Model fits on plain Eigen points (no PCL): circles, cylinders, spheres and vertical
/// spheroids, algebraic initial fits and robust geometric refinements.
#include <Eigen/Core>
#include <vector>

namespace cropsim::perception {

struct Circle2 {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double radius_m = 0;
  bool ok = false;
};

/// Kåsa's algebraic circle fit (linear least squares on x² + y² + D x + E y + F = 0). Fast,
/// but biased towards a small radius on a short, noisy arc: the initial fit only.
Circle2 FitCircleAlgebraic(const std::vector<Eigen::Vector2d>& points);

/// A cylinder: an axis point, a unit direction (z ≥ 0) and a radius.
struct Cylinder {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  double radius_m = 0;
  double DistanceToAxis(const Eigen::Vector3d& p) const;
};

/// A point to fit with the noise it carries: the sensor origin, its unit ray from there and
/// its depth noise σ [m] (along the ray).
struct FitPoint {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d ray = Eigen::Vector3d::UnitX();
  double sigma_m = 0;
};

/// What a cylinder fit minimises.
enum class CylinderResidual {
  /// Orthogonal distance to the surface, |p − axis| − r: the textbook geometric fit. With
  /// depth noise along the rays and a short arc (a thin stem seen from one side) it is
  /// biased: the noise is not isotropic, and the radius trades against the centre's depth.
  kOrthogonal,
  /// Range error along the point's own ray: measured range − range of the ray's entry into
  /// the cylinder (rays that miss: their closest approach). The maximum-likelihood residual
  /// for noise along the ray; the lateral positions (precise) then pin the radius.
  kAlongRay,
};

struct CylinderFitOptions {
  /// Robust scale: Cauchy weights w = 1 / (1 + (e/s)²), s = max(scale_m, 2 σ) per point.
  double scale_m = 0.003;
  int iterations = 15;         // Levenberg–Marquardt iterations at most
  double max_tilt_rad = 0.35;  // the direction is clamped to this cone about +z
  CylinderResidual residual = CylinderResidual::kAlongRay;
  bool fix_radius = false;  // keep init.radius_m
  /// The radius is held within these bounds: on a short arc the fit can otherwise run off
  /// towards a flat patch (r → ∞).
  double min_radius_m = 1e-4;
  double max_radius_m = 1.0;
};

struct CylinderFitResult {
  Cylinder cylinder;
  double rms_m = 0;  // RMS of the inliers' orthogonal residuals (|e| < 2.5 s) [m]
  int inliers = 0;
  bool ok = false;
};

/// Robust IRLS Levenberg–Marquardt cylinder fit from `init` (axis near vertical).
CylinderFitResult RefineCylinder(const std::vector<FitPoint>& points, const Cylinder& init,
                                 const CylinderFitOptions& options);

struct Spheroid {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius_m = 0;       // horizontal semi-axis
  double half_length_m = 0;  // vertical semi-axis (equal to radius_m for a sphere)
  /// Approximate distance of p to the surface (along the ray from the centre).
  double Residual(const Eigen::Vector3d& p) const;
};

/// Linear least-squares sphere through the points (x² + y² + z² + D x + E y + F z + G = 0).
bool FitSphereAlgebraic(const std::vector<Eigen::Vector3d>& points, Spheroid* sphere);

struct SpheroidFitResult {
  Spheroid spheroid;
  double rms_m = 0;
  int inliers = 0;
  bool ok = false;
};

/// Robust geometric refinement (IRLS Gauss–Newton with LM damping). With fit_half_length
/// false the vertical semi-axis stays equal to the radius (a sphere).
SpheroidFitResult RefineSpheroid(const std::vector<Eigen::Vector3d>& points, const Spheroid& init,
                                 double scale_m, bool fit_half_length, int iterations = 12);

}  // namespace cropsim::perception
