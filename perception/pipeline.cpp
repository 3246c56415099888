#include "perception/pipeline.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "core/error.h"
#include "core/random.h"
#include "perception/fitting.h"

namespace cropsim::perception {
namespace {

/// The calling thread's CPU time [ms]: stage timings that a shared machine's load does not
/// inflate (the bench times the peers the same way).
struct Clock {
  static double now() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
  }
};
double MsSince(double t0) { return Clock::now() - t0; }

/// Packs a voxel index (each in ±2^20) into one key.
int64_t VoxelKey(const Eigen::Vector3d& p, double cell) {
  const auto q = [cell](double x) {
    return static_cast<int64_t>(std::floor(x / cell)) + (int64_t{1} << 20);
  };
  return (q(p.x()) << 42) | (q(p.y()) << 21) | q(p.z());
}

/// One point per voxel (the first in order): deterministic.
std::vector<int> ThinByVoxel(const std::vector<SurfacePoint>& pts, const std::vector<int>& idx,
                             double cell) {
  std::unordered_set<int64_t> seen;
  seen.reserve(idx.size());
  std::vector<int> out;
  out.reserve(idx.size() / 2);
  for (int i : idx) {
    if (seen.insert(VoxelKey(pts[i].p_W, cell)).second) out.push_back(i);
  }
  return out;
}

struct SlabPeak {
  int slab = 0;
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double votes = 0;
};

double AngularSpanFraction(std::vector<double> angles) {
  if (angles.size() < 2) return 0;
  std::sort(angles.begin(), angles.end());
  double max_gap = angles.front() + 2 * M_PI - angles.back();
  for (size_t i = 1; i < angles.size(); ++i) max_gap = std::max(max_gap, angles[i] - angles[i - 1]);
  return (2 * M_PI - max_gap) / (2 * M_PI);
}

}  // namespace

const char* ObjectStatusName(ObjectStatus status) {
  switch (status) {
    case ObjectStatus::kFound:
      return "found";
    case ObjectStatus::kAmbiguous:
      return "ambiguous";
  }
  return "?";
}

const char* SceneStatusName(SceneStatus status) {
  switch (status) {
    case SceneStatus::kOk:
      return "ok";
    case SceneStatus::kNoStem:
      return "no_stem";
    case SceneStatus::kNoFruit:
      return "no_fruit";
    case SceneStatus::kNothingFound:
      return "nothing_found";
    case SceneStatus::kInvalidInput:
      return "invalid_input";
  }
  return "?";
}

bool PipelineOptions::IsValid(std::string* why) const {
  std::ostringstream out;
  auto bad = [&](const char* key, double value, const char* expected) {
    out << key << " = " << value << ": expected " << expected;
    if (why) *why = out.str();
    return false;
  };
  if (!(min_range_m > 0)) return bad("min_range_m", min_range_m, "> 0 [m]");
  if (!(max_range_m > min_range_m)) return bad("max_range_m", max_range_m, "> min_range_m [m]");
  if (green_hue_min < 0 || green_hue_min > green_hue_max || green_hue_max > 179)
    return bad("green_hue_min/max", green_hue_min, "0 ≤ min ≤ max ≤ 179 (OpenCV hue)");
  if (fruit_red_hue_max < 0 || fruit_yellow_hue_max < fruit_red_hue_max ||
      fruit_yellow_hue_max >= green_hue_min)
    return bad("fruit_yellow_hue_max", fruit_yellow_hue_max,
               "≥ fruit_red_hue_max and < green_hue_min");
  if (fruit_red_hue_wrap <= green_hue_max || fruit_red_hue_wrap > 180)
    return bad("fruit_red_hue_wrap", fruit_red_hue_wrap, "in (green_hue_max, 180]");
  if (min_saturation < 0 || min_saturation > 255)
    return bad("min_saturation", min_saturation, "in [0, 255]");
  if (min_value < 0 || min_value > 255) return bad("min_value", min_value, "in [0, 255]");
  if (pixel_step < 1 || pixel_step > 8) return bad("pixel_step", pixel_step, "in [1, 8] px");
  if (normal_half_window_px < 1 || normal_half_window_px > 10)
    return bad("normal_half_window_px", normal_half_window_px, "in [1, 10] px");
  if (!(edge_jump_m > 0)) return bad("edge_jump_m", edge_jump_m, "> 0 [m]");
  if (!(max_incidence_rad > 0 && max_incidence_rad <= M_PI / 2))
    return bad("max_incidence_rad", max_incidence_rad, "in (0, π/2]");
  if (!(stem_radius_min_m > 0)) return bad("stem_radius_min_m", stem_radius_min_m, "> 0 [m]");
  if (!(stem_radius_max_m > stem_radius_min_m))
    return bad("stem_radius_max_m", stem_radius_max_m, "> stem_radius_min_m [m]");
  if (!(stem_max_tilt_rad >= 0 && stem_max_tilt_rad < 1.2))
    return bad("stem_max_tilt_rad", stem_max_tilt_rad, "in [0, 1.2) rad");
  if (!(stem_vote_cell_m > 0 && stem_vote_cell_m < stem_radius_max_m))
    return bad("stem_vote_cell_m", stem_vote_cell_m, "in (0, stem_radius_max_m) [m]");
  if (!(stem_slab_m > 0)) return bad("stem_slab_m", stem_slab_m, "> 0 [m]");
  if (stem_min_votes < 1) return bad("stem_min_votes", stem_min_votes, "≥ 1");
  if (!(stem_peak_ratio >= 1)) return bad("stem_peak_ratio", stem_peak_ratio, "≥ 1");
  if (stem_min_slabs < 1) return bad("stem_min_slabs", stem_min_slabs, "≥ 1");
  if (stem_min_inliers < 6) return bad("stem_min_inliers", stem_min_inliers, "≥ 6");
  if (!(fit_threshold_m > 0)) return bad("fit_threshold_m", fit_threshold_m, "> 0 [m]");
  if (!(bend_offset_m > 0)) return bad("bend_offset_m", bend_offset_m, "> 0 [m]");
  if (!(depth_sigma_per_m2 >= 0)) return bad("depth_sigma_per_m2", depth_sigma_per_m2, "≥ 0 [1/m]");
  if (!(stem_ambiguous_rms_m > 0))
    return bad("stem_ambiguous_rms_m", stem_ambiguous_rms_m, "> 0 [m]");
  if (!(fruit_radius_min_m > 0)) return bad("fruit_radius_min_m", fruit_radius_min_m, "> 0 [m]");
  if (!(fruit_radius_max_m > fruit_radius_min_m))
    return bad("fruit_radius_max_m", fruit_radius_max_m, "> fruit_radius_min_m [m]");
  if (!(fruit_cluster_cell_m > 0))
    return bad("fruit_cluster_cell_m", fruit_cluster_cell_m, "> 0 [m]");
  if (fruit_min_inliers < 5) return bad("fruit_min_inliers", fruit_min_inliers, "≥ 5");
  if (fruit_ransac_iterations < 1)
    return bad("fruit_ransac_iterations", fruit_ransac_iterations, "≥ 1");
  if (!(fruit_voxel_m > 0)) return bad("fruit_voxel_m", fruit_voxel_m, "> 0 [m]");
  if (!(stem_voxel_m > 0)) return bad("stem_voxel_m", stem_voxel_m, "> 0 [m]");
  if (!(peduncle_max_m > 0)) return bad("peduncle_max_m", peduncle_max_m, "> 0 [m]");
  if (!(association_ambiguous_below >= 0 && association_ambiguous_below <= 1))
    return bad("association_ambiguous_below", association_ambiguous_below, "in [0, 1]");
  return true;
}

std::vector<uint8_t> ColourClasses(const uint8_t* rgb, int count, const PipelineOptions& o) {
  std::vector<uint8_t> cls(count, SurfacePoint::kOther);
  if (count <= 0) return cls;
  const cv::Mat in(1, count, CV_8UC3, const_cast<uint8_t*>(rgb));
  cv::Mat hsv;
  cv::cvtColor(in, hsv, cv::COLOR_RGB2HSV);
  const uint8_t* px = hsv.ptr<uint8_t>(0);
  for (int i = 0; i < count; ++i) {
    const int h = px[3 * i], s = px[3 * i + 1], val = px[3 * i + 2];
    if (s < o.min_saturation || val < o.min_value) continue;
    if (h >= o.green_hue_min && h <= o.green_hue_max) {
      cls[i] = SurfacePoint::kGreen;
    } else if (h <= o.fruit_yellow_hue_max || h >= o.fruit_red_hue_wrap) {
      cls[i] = SurfacePoint::kFruit;
    }
  }
  return cls;
}

Pipeline::Pipeline(PipelineOptions options) : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw InputError("perception options: " + why);
}

std::vector<SurfacePoint> Pipeline::FramePoints(const DepthFrame& frame,
                                                StageTimings* timings) const {
  const PipelineOptions& o = options_;
  auto t0 = Clock::now();
  const int W = frame.width(), H = frame.height();
  const int step = o.pixel_step;
  // Only every step-th pixel becomes a point: colour classes (OpenCV HSV) of those pixels
  // alone, on a subsampled copy of the image; everything else is never converted.
  const int Ws = (W + step - 1) / step, Hs = (H + step - 1) / step;
  const size_t ns = static_cast<size_t>(Ws) * Hs;
  std::vector<uint8_t> cls(ns, frame.rgb.empty() ? SurfacePoint::kUnknown : SurfacePoint::kOther);
  if (!frame.rgb.empty()) {
    std::vector<uint8_t> sub(3 * ns);
    for (int vs = 0; vs < Hs; ++vs)
      for (int us = 0; us < Ws; ++us) {
        const uint8_t* src = &frame.rgb[3 * (static_cast<size_t>(vs * step) * W + us * step)];
        uint8_t* dst = &sub[3 * (static_cast<size_t>(vs) * Ws + us)];
        dst[0] = src[0];
        dst[1] = src[1];
        dst[2] = src[2];
      }
    cls = ColourClasses(sub.data(), static_cast<int>(ns), o);
  }
  size_t candidates = 0;
  for (uint8_t c : cls) candidates += c != SurfacePoint::kOther;
  if (timings) timings->cloud_ms += MsSince(t0);
  t0 = Clock::now();
  // Range filter: depth outside [min, max] counts as no return (read in place).
  const float z_lo = static_cast<float>(o.min_range_m), z_hi = static_cast<float>(o.max_range_m);
  const float* depth = frame.depth_m.data();
  auto zat = [&](size_t i) {
    const float d = depth[i];
    return (d >= z_lo && d <= z_hi) ? d : std::numeric_limits<float>::quiet_NaN();
  };
  const CameraIntrinsics& K = frame.intrinsics;
  // Unit-depth rays per column and row (K.Ray without the divisions per neighbour).
  std::vector<double> ray_x(W), ray_y(H);
  for (int u = 0; u < W; ++u) ray_x[u] = K.Ray(u, 0).x();
  for (int v = 0; v < H; ++v) ray_y[v] = K.Ray(0, v).y();
  auto P = [&](int u, int v) -> Eigen::Vector3d {
    const double zz = zat(static_cast<size_t>(v) * W + u);
    return {ray_x[u] * zz, ray_y[v] * zz, zz};
  };
  auto ok = [&](int u, int v, float zc) {
    if (u < 0 || v < 0 || u >= W || v >= H) return false;
    const float zz = zat(static_cast<size_t>(v) * W + u);
    return std::isfinite(zz) && std::abs(zz - zc) <= o.edge_jump_m;
  };
  const Eigen::Matrix3d R = frame.X_WC.linear();
  const double cos_max_inc = std::cos(o.max_incidence_rad);
  std::vector<SurfacePoint> out;
  out.reserve(candidates);
  const int kw = o.normal_half_window_px;
  for (int v = 0; v < H; v += step) {
    for (int u = 0; u < W; u += step) {
      const size_t i = static_cast<size_t>(v) * W + u;
      const uint8_t ci = cls[static_cast<size_t>(v / step) * Ws + u / step];
      if (ci == SurfacePoint::kOther) continue;
      const float zc = zat(i);
      if (!std::isfinite(zc)) continue;
      // Depth edges: a pixel with a neighbour (within 2 px) nearer by more than edge_jump_m
      // lies behind an occluding edge, or is a mixed pixel between two surfaces: dropped. The
      // foreground side of an edge (the stem's silhouette) is kept.
      bool behind = false;
      for (const auto& [du, dv] :
           {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}, {-2, 0}, {2, 0}, {0, -2}, {0, 2}}) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
        const float zn = zat(static_cast<size_t>(vv) * W + uu);
        if (std::isfinite(zn) && zn < zc - o.edge_jump_m) behind = true;
      }
      if (behind) continue;
      // Tangents: central differences over ±k px (k = window, 2, 1), one-sided at an edge,
      // summed over three rows (columns).
      auto tangent = [&](int ax, int ay, int bx, int by, Eigen::Vector3d* t) {
        int used = 0;
        t->setZero();
        for (int d = -1; d <= 1; ++d) {
          const int cu = u + d * bx, cv = v + d * by;  // the row (column) offset
          if (!ok(cu, cv, zc)) continue;
          for (int k : {kw, 2, 1}) {
            const bool plus = ok(cu + k * ax, cv + k * ay, zc);
            const bool minus = ok(cu - k * ax, cv - k * ay, zc);
            if (plus && minus) {
              *t += P(cu + k * ax, cv + k * ay) - P(cu - k * ax, cv - k * ay);
            } else if (plus) {
              *t += 2.0 * (P(cu + k * ax, cv + k * ay) - P(cu, cv));
            } else if (minus) {
              *t += 2.0 * (P(cu, cv) - P(cu - k * ax, cv - k * ay));
            } else {
              continue;
            }
            ++used;
            break;
          }
        }
        return used > 0;
      };
      Eigen::Vector3d tu, tv;
      if (!tangent(1, 0, 0, 1, &tu) || !tangent(0, 1, 1, 0, &tv)) continue;
      Eigen::Vector3d nc = tu.cross(tv);
      const double nn = nc.norm();
      if (nn < 1e-12) continue;
      nc /= nn;
      const Eigen::Vector3d p_C = P(u, v);
      const Eigen::Vector3d ray = p_C.normalized();
      if (nc.dot(ray) > 0) nc = -nc;
      if (-nc.dot(ray) < cos_max_inc) continue;  // grazing return
      SurfacePoint sp;
      sp.p_W = frame.X_WC * p_C;
      sp.n_W = R * nc;
      sp.ray_W = R * ray;
      sp.origin_W = frame.X_WC.translation();
      sp.depth_m = zc;
      sp.cls = static_cast<SurfacePoint::Class>(ci);
      out.push_back(sp);
    }
  }
  if (timings) timings->normals_ms += MsSince(t0);
  return out;
}

PerceivedScene Pipeline::Run(const std::vector<DepthFrame>& frames) const {
  const auto t0 = Clock::now();
  PerceivedScene scene;
  if (frames.empty()) {
    scene.status = SceneStatus::kInvalidInput;
    scene.message = "no frames";
    return scene;
  }
  StageTimings timings;
  std::vector<SurfacePoint> pts;
  for (size_t f = 0; f < frames.size(); ++f) {
    const std::string why = frames[f].Validate();
    if (!why.empty()) {
      scene.status = SceneStatus::kInvalidInput;
      scene.message = "frame " + std::to_string(f) + ": " + why;
      return scene;
    }
    std::vector<SurfacePoint> fp = FramePoints(frames[f], &timings);
    if (pts.empty())
      pts = std::move(fp);
    else
      pts.insert(pts.end(), fp.begin(), fp.end());
  }
  scene = RunPoints(pts);
  scene.frames = static_cast<int>(frames.size());
  const double inner = scene.timings.total_ms;
  scene.timings.cloud_ms = timings.cloud_ms;
  scene.timings.normals_ms = timings.normals_ms;
  scene.timings.total_ms = MsSince(t0);
  (void)inner;
  if (scene.status == SceneStatus::kNothingFound && pts.empty())
    scene.message = "no valid points in range [" + std::to_string(options_.min_range_m) + ", " +
                    std::to_string(options_.max_range_m) + "] m";
  return scene;
}

namespace {

/// The stem fitter and fruit fitter share these working sets.
struct Work {
  const std::vector<SurfacePoint>& pts;
  const PipelineOptions& o;
  std::vector<int> stem_idx;   // thinned stem candidates
  std::vector<int> green_idx;  // thinned green points (peduncle cue)
  std::vector<int> fruit_idx;  // thinned fruit points
};

FitPoint ToFitPoint(const SurfacePoint& sp, const PipelineOptions& o) {
  FitPoint fp;
  fp.p = sp.p_W;
  fp.ray = sp.ray_W;
  fp.origin = sp.origin_W;
  fp.sigma_m = o.depth_sigma_per_m2 * sp.depth_m * sp.depth_m;
  return fp;
}

std::vector<SlabPeak> VoteAxes(const Work& w) {
  const PipelineOptions& o = w.o;
  const double cell = o.stem_vote_cell_m;
  // key: slab (16 bits) | ix (24) | iy (24)
  auto key = [](int64_t s, int64_t ix, int64_t iy) {
    return (static_cast<uint64_t>(s + 32768) << 48) |
           (static_cast<uint64_t>(ix + (1 << 23)) << 24) | static_cast<uint64_t>(iy + (1 << 23));
  };
  std::unordered_map<uint64_t, float> votes;
  votes.reserve(w.stem_idx.size() * 6);
  const int steps =
      std::max(1, static_cast<int>(std::ceil((o.stem_radius_max_m - o.stem_radius_min_m) / cell)));
  for (int i : w.stem_idx) {
    const SurfacePoint& sp = w.pts[i];
    Eigen::Vector2d nh(sp.n_W.x(), sp.n_W.y());
    const double nn = nh.norm();
    if (nn < 1e-6) continue;
    nh /= nn;
    const int64_t s = static_cast<int64_t>(std::floor(sp.p_W.z() / o.stem_slab_m));
    uint64_t last = ~uint64_t{0};
    for (int k = 0; k <= steps; ++k) {
      const double r =
          o.stem_radius_min_m + (o.stem_radius_max_m - o.stem_radius_min_m) * k / steps;
      const Eigen::Vector2d c = sp.p_W.head<2>() - r * nh;
      const uint64_t kk = key(s, static_cast<int64_t>(std::floor(c.x() / cell)),
                              static_cast<int64_t>(std::floor(c.y() / cell)));
      if (kk == last) continue;
      last = kk;
      votes[kk] += 1.0f;
    }
  }
  auto at = [&](int64_t s, int64_t ix, int64_t iy) {
    auto it = votes.find(key(s, ix, iy));
    return it == votes.end() ? 0.0f : it->second;
  };
  std::vector<SlabPeak> candidates;
  for (const auto& [k, v] : votes) {
    // A peak's centre holds the most votes of its 3×3, so 9 v bounds the 3×3 sum: most
    // cells (one or two votes) are rejected without a lookup.
    if (9.0 * v < o.stem_min_votes) continue;
    const int64_t s = static_cast<int64_t>(k >> 48) - 32768;
    const int64_t ix = static_cast<int64_t>((k >> 24) & 0xFFFFFF) - (1 << 23);
    const int64_t iy = static_cast<int64_t>(k & 0xFFFFFF) - (1 << 23);
    // Local maximum? (the centre cell against its neighbours; ties go to the lower index)
    bool is_max = true;
    for (int dx = -1; dx <= 1 && is_max; ++dx)
      for (int dy = -1; dy <= 1 && is_max; ++dy) {
        if (!dx && !dy) continue;
        const float a = at(s, ix + dx, iy + dy);
        if (a > v || (a == v && (dx < 0 || (dx == 0 && dy < 0)))) is_max = false;
      }
    if (!is_max) continue;
    double sum3 = 0, sx = 0, sy = 0;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        const double a = at(s, ix + dx, iy + dy);
        sum3 += a;
        sx += a * (ix + dx + 0.5) * cell;
        sy += a * (iy + dy + 0.5) * cell;
      }
    if (sum3 < o.stem_min_votes) continue;
    // Peakedness: the ring 3–4 cells out must hold clearly fewer votes (a leaf's votes
    // form a plateau, a cylinder's converge).
    double ring = 0;
    int ring_cells = 0;
    for (int dx = -4; dx <= 4; ++dx)
      for (int dy = -4; dy <= 4; ++dy) {
        if (std::max(std::abs(dx), std::abs(dy)) < 3) continue;
        ring += at(s, ix + dx, iy + dy);
        ++ring_cells;
      }
    if (sum3 / 9.0 < o.stem_peak_ratio * ring / ring_cells) continue;
    SlabPeak p;
    p.slab = static_cast<int>(s);
    p.center = Eigen::Vector2d(sx / sum3, sy / sum3);
    p.votes = sum3;
    candidates.push_back(p);
  }
  // Deterministic order, then non-maximum suppression within 2 r_max per slab.
  std::sort(candidates.begin(), candidates.end(), [](const SlabPeak& a, const SlabPeak& b) {
    if (a.votes != b.votes) return a.votes > b.votes;
    if (a.slab != b.slab) return a.slab < b.slab;
    if (a.center.x() != b.center.x()) return a.center.x() < b.center.x();
    return a.center.y() < b.center.y();
  });
  std::vector<SlabPeak> peaks;
  for (const SlabPeak& c : candidates) {
    bool near = false;
    for (const SlabPeak& p : peaks)
      if (p.slab == c.slab && (p.center - c.center).norm() < 2.5 * o.stem_radius_max_m) near = true;
    if (!near) peaks.push_back(c);
  }
  return peaks;
}

/// Chains slab peaks up the height: each peak joins the chain whose last peak is one or
/// two slabs below and nearest in the plane (within the tilt allowance).
std::vector<std::vector<SlabPeak>> ChainPeaks(std::vector<SlabPeak> peaks,
                                              const PipelineOptions& o) {
  std::sort(peaks.begin(), peaks.end(), [](const SlabPeak& a, const SlabPeak& b) {
    if (a.slab != b.slab) return a.slab < b.slab;
    return a.votes > b.votes;
  });
  std::vector<std::vector<SlabPeak>> chains;
  for (const SlabPeak& p : peaks) {
    int best = -1;
    double best_d = 1e9;
    for (size_t c = 0; c < chains.size(); ++c) {
      const SlabPeak& last = chains[c].back();
      const int gap = p.slab - last.slab;
      if (gap < 1 || gap > 3) continue;
      const double allow = 0.006 + gap * o.stem_slab_m * std::tan(o.stem_max_tilt_rad);
      const double d = (p.center - last.center).norm();
      if (d < allow && d < best_d) {
        best_d = d;
        best = static_cast<int>(c);
      }
    }
    if (best >= 0)
      chains[best].push_back(p);
    else
      chains.push_back({p});
  }
  return chains;
}

struct StemHypothesis {
  std::vector<SlabPeak> chain;
  double votes = 0;
};

/// Fits one stem to the candidates near a chain; returns false if it is not a stem.
bool FitStem(const Work& w, const StemHypothesis& h, std::vector<char>* used, PerceivedStem* out) {
  const PipelineOptions& o = w.o;
  const double gather = o.stem_radius_max_m + 2 * o.fit_threshold_m;
  const double z_lo = h.chain.front().slab * o.stem_slab_m - 0.5 * o.stem_slab_m;
  const double z_hi = (h.chain.back().slab + 1) * o.stem_slab_m + 0.5 * o.stem_slab_m;
  // The candidates this hypothesis can use: unused, within its height range and near the
  // chain's peaks in the plane (the tilt allowance over a slab and a half, plus a radius) —
  // gathered once, so the passes below do not scan the whole frame.
  std::vector<int> local;
  {
    const double reach = o.stem_radius_max_m + 3 * o.fit_threshold_m +
                         1.5 * o.stem_slab_m * std::tan(o.stem_max_tilt_rad);
    const double reach2 = reach * reach;
    const int s0 = h.chain.front().slab;
    for (int i : w.stem_idx) {
      if ((*used)[i]) continue;
      const Eigen::Vector3d& q = w.pts[i].p_W;
      if (q.z() < z_lo || q.z() > z_hi) continue;
      // The chain's peak nearest in height (slabs ascend along the chain).
      const int sq = static_cast<int>(std::floor(q.z() / o.stem_slab_m));
      const SlabPeak* best = &h.chain.front();
      int best_gap = std::abs(sq - s0);
      for (const SlabPeak& p : h.chain)
        if (std::abs(sq - p.slab) < best_gap) {
          best_gap = std::abs(sq - p.slab);
          best = &p;
        }
      if ((q.head<2>() - best->center).squaredNorm() > reach2 * (1 + best_gap) * (1 + best_gap))
        continue;
      local.push_back(i);
    }
  }
  // Initial axis: per slab, an algebraic circle through the candidates near the peak.
  std::vector<Eigen::Vector3d> centres;
  std::vector<double> radii;
  for (const SlabPeak& p : h.chain) {
    const double z0 = p.slab * o.stem_slab_m, z1 = z0 + o.stem_slab_m;
    std::vector<Eigen::Vector2d> xy;
    for (int i : local) {
      const Eigen::Vector3d& q = w.pts[i].p_W;
      if (q.z() < z0 || q.z() >= z1) continue;
      if ((q.head<2>() - p.center).norm() > gather) continue;
      xy.push_back(q.head<2>());
    }
    const Circle2 c = FitCircleAlgebraic(xy);
    Eigen::Vector2d centre = p.center;
    if (c.ok && c.radius_m < 2 * o.stem_radius_max_m && (c.center - p.center).norm() < 0.006) {
      centre = c.center;
      radii.push_back(c.radius_m);
    }
    centres.emplace_back(centre.x(), centre.y(), 0.5 * (z0 + z1));
  }
  if (radii.empty()) return false;
  std::nth_element(radii.begin(), radii.begin() + radii.size() / 2, radii.end());
  const double r0 = radii[radii.size() / 2];
  Cylinder init;
  {
    // Least-squares line x(z), y(z) through the slab centres.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& c : centres) mean += c;
    mean /= static_cast<double>(centres.size());
    double szz = 0, sxz = 0, syz = 0;
    for (const auto& c : centres) {
      const Eigen::Vector3d d = c - mean;
      szz += d.z() * d.z();
      sxz += d.x() * d.z();
      syz += d.y() * d.z();
    }
    const double a = szz > 1e-12 ? sxz / szz : 0, b = szz > 1e-12 ? syz / szz : 0;
    init.point = mean;
    init.direction = Eigen::Vector3d(a, b, 1).normalized();
    init.radius_m = std::clamp(r0, o.stem_radius_min_m, o.stem_radius_max_m);
  }
  auto gather_points = [&](const Cylinder& cyl, double band, std::vector<int>* idx) {
    idx->clear();
    for (int i : local) {
      const Eigen::Vector3d& q = w.pts[i].p_W;
      if (std::abs(cyl.DistanceToAxis(q) - cyl.radius_m) > band) continue;
      idx->push_back(i);
    }
  };
  std::vector<int> idx;
  CylinderFitOptions fo;
  fo.max_tilt_rad = o.stem_max_tilt_rad;
  fo.min_radius_m = o.stem_radius_min_m;
  fo.max_radius_m = o.stem_radius_max_m;
  CylinderFitResult fit;
  fit.cylinder = init;
  double band = o.stem_radius_max_m;
  for (int pass = 0; pass < 3; ++pass) {
    gather_points(fit.cylinder, band, &idx);
    if (static_cast<int>(idx.size()) < o.stem_min_inliers) return false;
    // The axis passes use at most 800 points, the last at most 2500 (every k-th).
    const size_t cap = pass < 2 ? 800 : 2500;
    const size_t stride = std::max<size_t>(1, (idx.size() + cap - 1) / cap);
    std::vector<FitPoint> fp;
    fp.reserve(idx.size() / stride + 1);
    for (size_t k = 0; k < idx.size(); k += stride) fp.push_back(ToFitPoint(w.pts[idx[k]], o));
    fo.scale_m = pass == 0 ? o.fit_threshold_m : 0.5 * o.fit_threshold_m;
    // Orthogonal residuals find the axis robustly; the last pass models the noise along
    // the rays (unbiased radius).
    fo.residual = pass < 2 ? CylinderResidual::kOrthogonal : CylinderResidual::kAlongRay;
    fit = RefineCylinder(fp, fit.cylinder, fo);
    if (!fit.ok) return false;
    band = pass == 0 ? 2 * o.fit_threshold_m : 1.25 * o.fit_threshold_m;
  }
  const double r = fit.cylinder.radius_m;
  if (r < 0.7 * o.stem_radius_min_m || r > 1.3 * o.stem_radius_max_m) return false;
  if (fit.inliers < o.stem_min_inliers) return false;
  // Inliers: their height range, arc seen, used flags.
  Eigen::Vector3d d = fit.cylinder.direction;
  Eigen::Vector3d e1 = d.unitOrthogonal(), e2 = d.cross(e1);
  std::vector<int> inl;
  std::vector<double> angles;
  double zmin = 1e9, zmax = -1e9;
  for (int i : idx) {
    const Eigen::Vector3d& q = w.pts[i].p_W;
    const double e = fit.cylinder.DistanceToAxis(q) - r;
    if (std::abs(e) > 2.5 * 0.5 * o.fit_threshold_m) continue;
    inl.push_back(i);
    const Eigen::Vector3d rad = q - fit.cylinder.point;
    angles.push_back(std::atan2(rad.dot(e2), rad.dot(e1)));
    zmin = std::min(zmin, q.z());
    zmax = std::max(zmax, q.z());
  }
  if (static_cast<int>(inl.size()) < o.stem_min_inliers) return false;
  // Axis point at height z of a cylinder.
  auto at_z = [](const Cylinder& c, double z) -> Eigen::Vector3d {
    return c.point + c.direction * ((z - c.point.z()) / c.direction.z());
  };
  out->direction = d;
  out->p_W_axis = at_z(fit.cylinder, 0.5 * (zmin + zmax));
  out->radius_m = std::clamp(r, o.stem_radius_min_m, o.stem_radius_max_m);
  out->radius_unrefined_m = r0;
  out->z_min_m = zmin;
  out->z_max_m = zmax;
  out->rms_m = fit.rms_m;
  out->inliers = static_cast<int>(inl.size());
  out->arc_fraction = AngularSpanFraction(angles);
  // Bend check: per slab, the axis shift with direction and radius held.
  const int s0 = static_cast<int>(std::floor(zmin / o.stem_slab_m));
  const int s1 = static_cast<int>(std::floor(zmax / o.stem_slab_m));
  struct SlabFit {
    double z0, z1;
    Eigen::Vector3d centre;
    int n;
  };
  std::vector<SlabFit> slabs;
  bool bent = false;
  for (int s = s0; s <= s1; ++s) {
    const double z0 = s * o.stem_slab_m, z1 = z0 + o.stem_slab_m;
    std::vector<int> in_slab;
    for (int i : idx) {
      const Eigen::Vector3d& q = w.pts[i].p_W;
      if (q.z() >= z0 && q.z() < z1 &&
          std::abs(fit.cylinder.DistanceToAxis(q) - r) < 2 * o.fit_threshold_m)
        in_slab.push_back(i);
    }
    if (static_cast<int>(in_slab.size()) < std::max(12, o.stem_min_inliers / 4)) continue;
    // The slab's axis shift needs no more than 200 points (every k-th).
    const size_t stride = std::max<size_t>(1, (in_slab.size() + 199) / 200);
    std::vector<FitPoint> fp;
    for (size_t k = 0; k < in_slab.size(); k += stride)
      fp.push_back(ToFitPoint(w.pts[in_slab[k]], o));
    CylinderFitOptions so = fo;
    so.max_tilt_rad = o.stem_max_tilt_rad;
    so.fix_radius = true;
    so.scale_m = 0.5 * o.fit_threshold_m;
    Cylinder c0 = fit.cylinder;
    const CylinderFitResult sf = RefineCylinder(fp, c0, so);
    if (!sf.ok) continue;
    // Shift of this slab's axis at its mid-height, measured horizontally.
    const double zm = 0.5 * (z0 + z1);
    const Eigen::Vector3d a_s = at_z(sf.cylinder, zm), a_g = at_z(fit.cylinder, zm);
    slabs.push_back({z0, z1, a_s, static_cast<int>(in_slab.size())});
    if ((a_s - a_g).head<2>().norm() > o.bend_offset_m &&
        std::abs(sf.cylinder.radius_m - r) < 0.004)
      bent = true;
  }
  if (!bent || slabs.size() < 3) {
    StemPiece piece;
    piece.p_W_bottom = at_z(fit.cylinder, zmin);
    piece.p_W_top = at_z(fit.cylinder, zmax);
    piece.radius_m = out->radius_m;
    piece.rms_m = fit.rms_m;
    piece.inliers = out->inliers;
    out->pieces = {piece};
  } else {
    // Greedy pieces: extend while a line through the slab centres stays within bend_offset.
    out->pieces.clear();
    size_t a = 0;
    while (a < slabs.size()) {
      size_t b = a + 1;
      while (b < slabs.size()) {
        const Eigen::Vector3d& pa = slabs[a].centre;
        const Eigen::Vector3d& pb = slabs[b].centre;
        bool fits = true;
        for (size_t k = a + 1; k < b; ++k) {
          const double t = (slabs[k].centre.z() - pa.z()) / (pb.z() - pa.z());
          if ((pa + t * (pb - pa) - slabs[k].centre).head<2>().norm() > o.bend_offset_m)
            fits = false;
        }
        if (!fits) break;
        ++b;
      }
      // slabs [a, b) form one piece: refit with the radius held.
      std::vector<FitPoint> fp;
      const double z0 = slabs[a].z0, z1 = slabs[b - 1].z1;
      for (int i : inl) {
        const double zq = w.pts[i].p_W.z();
        if (zq >= z0 && zq < z1) fp.push_back(ToFitPoint(w.pts[i], o));
      }
      StemPiece piece;
      Cylinder pc = fit.cylinder;
      if (b - a >= 2) {
        pc.point = slabs[a].centre;
        pc.direction = (slabs[b - 1].centre - slabs[a].centre).normalized();
        if (pc.direction.z() < 0) pc.direction = -pc.direction;
      } else {
        pc.point = slabs[a].centre;
      }
      CylinderFitOptions po = fo;
      po.fix_radius = true;
      po.scale_m = 0.5 * o.fit_threshold_m;
      const CylinderFitResult pf = RefineCylinder(fp, pc, po);
      if (pf.ok) pc = pf.cylinder;
      piece.p_W_bottom = at_z(pc, std::max(z0, zmin));
      piece.p_W_top = at_z(pc, std::min(z1, zmax));
      piece.radius_m = out->radius_m;
      piece.rms_m = pf.ok ? pf.rms_m : fit.rms_m;
      piece.inliers = static_cast<int>(fp.size());
      out->pieces.push_back(piece);
      a = b;
    }
  }
  out->status = (fit.rms_m <= o.stem_ambiguous_rms_m && out->inliers >= o.stem_min_inliers &&
                 r >= o.stem_radius_min_m && r <= o.stem_radius_max_m)
                    ? ObjectStatus::kFound
                    : ObjectStatus::kAmbiguous;
  for (int i : inl) (*used)[i] = 1;
  return true;
}

std::vector<PerceivedStem> FitStems(const Work& w) {
  const PipelineOptions& o = w.o;
  std::vector<SlabPeak> peaks = VoteAxes(w);
  std::vector<std::vector<SlabPeak>> chains = ChainPeaks(peaks, o);
  std::vector<StemHypothesis> hyps;
  for (auto& c : chains) {
    if (static_cast<int>(c.size()) < o.stem_min_slabs) continue;
    StemHypothesis h;
    h.chain = c;
    for (const auto& p : c) h.votes += p.votes;
    hyps.push_back(h);
  }
  std::sort(hyps.begin(), hyps.end(), [](const StemHypothesis& a, const StemHypothesis& b) {
    if (a.votes != b.votes) return a.votes > b.votes;
    return a.chain.front().center.x() < b.chain.front().center.x();
  });
  std::vector<char> used(w.pts.size(), 0);
  std::vector<PerceivedStem> stems;
  for (const StemHypothesis& h : hyps) {
    // A chain that bends (its slab peaks leave a straight line by more than 2 bend offsets
    // plus a vote cell) is fitted as straight runs, joined as the pieces of one stem.
    const double tol = 2 * o.bend_offset_m + o.stem_vote_cell_m;
    std::vector<PerceivedStem> runs;
    size_t a = 0;
    const auto& c = h.chain;
    while (a < c.size()) {
      size_t b = a + 1;
      while (b < c.size()) {
        bool straight = true;
        for (size_t k = a + 1; k < b && straight; ++k) {
          const double t = static_cast<double>(c[k].slab - c[a].slab) / (c[b].slab - c[a].slab);
          straight = (c[a].center + t * (c[b].center - c[a].center) - c[k].center).norm() <= tol;
        }
        if (!straight) break;
        ++b;
      }
      // A run must span stem_min_slabs; a short one joins its neighbour.
      if (static_cast<int>(b - a) < o.stem_min_slabs && b < c.size())
        b = std::min(c.size(), a + o.stem_min_slabs);
      StemHypothesis run;
      run.chain.assign(c.begin() + a, c.begin() + b);
      run.votes = h.votes;
      PerceivedStem piece_stem;
      if (static_cast<int>(run.chain.size()) >=
              std::min(o.stem_min_slabs, static_cast<int>(c.size())) &&
          FitStem(w, run, &used, &piece_stem))
        runs.push_back(piece_stem);
      a = b;
    }
    if (runs.empty()) continue;
    PerceivedStem s = runs.front();
    if (runs.size() > 1) {
      s.pieces.clear();
      double rsum = 0, ss = 0;
      int n = 0;
      for (const PerceivedStem& r : runs) {
        s.pieces.insert(s.pieces.end(), r.pieces.begin(), r.pieces.end());
        rsum += r.radius_m * r.inliers;
        ss += r.rms_m * r.rms_m * r.inliers;
        n += r.inliers;
        s.z_min_m = std::min(s.z_min_m, r.z_min_m);
        s.z_max_m = std::max(s.z_max_m, r.z_max_m);
        s.arc_fraction = std::max(s.arc_fraction, r.arc_fraction);
        if (r.status == ObjectStatus::kAmbiguous) s.status = ObjectStatus::kAmbiguous;
      }
      s.radius_m = rsum / n;
      s.rms_m = std::sqrt(ss / n);
      s.inliers = n;
      const Eigen::Vector3d bottom = s.pieces.front().p_W_bottom, top = s.pieces.back().p_W_top;
      s.direction = (top - bottom).normalized();
      s.p_W_axis = 0.5 * (bottom + top);
    }
    // A duplicate of a stem already found (overlapping heights, axes within 2 r_max)?
    bool dup = false;
    for (const PerceivedStem& t : stems) {
      const double z = std::clamp(0.5 * (s.z_min_m + s.z_max_m), t.z_min_m, t.z_max_m);
      if ((s.AxisPointAtHeight(z) - t.AxisPointAtHeight(z)).head<2>().norm() <
          2 * o.stem_radius_max_m)
        dup = true;
    }
    if (!dup) stems.push_back(s);
  }
  return stems;
}

std::vector<PerceivedFruit> FitFruits(const Work& w) {
  const PipelineOptions& o = w.o;
  std::vector<PerceivedFruit> fruits;
  // Clusters: 26-connected voxels of fruit_cluster_cell_m.
  const double cell = o.fruit_cluster_cell_m;
  std::unordered_map<int64_t, std::vector<int>> cells;
  std::vector<int64_t> order;
  for (int i : w.fruit_idx) {
    const int64_t k = VoxelKey(w.pts[i].p_W, cell);
    auto [it, inserted] = cells.try_emplace(k);
    if (inserted) order.push_back(k);
    it->second.push_back(i);
  }
  std::unordered_set<int64_t> visited;
  std::vector<std::vector<int>> clusters;
  constexpr int64_t kOne = 1;
  for (int64_t k0 : order) {
    if (visited.count(k0)) continue;
    std::vector<int> members;
    std::vector<int64_t> stack{k0};
    visited.insert(k0);
    while (!stack.empty()) {
      const int64_t k = stack.back();
      stack.pop_back();
      const auto& m = cells[k];
      members.insert(members.end(), m.begin(), m.end());
      const int64_t x = k >> 42, y = (k >> 21) & ((kOne << 21) - 1), z = k & ((kOne << 21) - 1);
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const int64_t kk = ((x + dx) << 42) | ((y + dy) << 21) | (z + dz);
            if (cells.count(kk) && visited.insert(kk).second) stack.push_back(kk);
          }
    }
    if (static_cast<int>(members.size()) >= o.fruit_min_inliers) clusters.push_back(members);
  }
  const double t = 1.5 * o.fit_threshold_m;
  for (size_t ci = 0; ci < clusters.size(); ++ci) {
    std::vector<int> rest = clusters[ci];
    Rng rng(DeriveSeed(o.seed, "fruit_msac", ci));
    for (int round = 0; round < 6 && static_cast<int>(rest.size()) >= o.fruit_min_inliers;
         ++round) {
      // MSAC over 4-point spheres; normals must point away from the centre.
      Spheroid best;
      double best_cost = 1e300;
      bool have = false;
      // Hypotheses are scored on at most 300 of the points (every k-th).
      std::vector<int> score_set;
      const size_t stride = std::max<size_t>(1, rest.size() / 300);
      for (size_t k = 0; k < rest.size(); k += stride) score_set.push_back(rest[k]);
      // Adaptive stop: enough samples for a 99.9 % chance of one all-inlier sample at the
      // best hypothesis' inlier share (at least 20, at most fruit_ransac_iterations).
      int needed = o.fruit_ransac_iterations;
      for (int it = 0; it < std::min(needed, o.fruit_ransac_iterations); ++it) {
        std::vector<Eigen::Vector3d> s4;
        for (int k = 0; k < 4; ++k) s4.push_back(w.pts[rest[rng.UniformInt(rest.size())]].p_W);
        Spheroid sph;
        if (!FitSphereAlgebraic(s4, &sph)) continue;
        if (sph.radius_m < o.fruit_radius_min_m || sph.radius_m > o.fruit_radius_max_m) continue;
        double cost = 0;
        int n_in = 0;
        for (int i : score_set) {
          const SurfacePoint& sp = w.pts[i];
          const Eigen::Vector3d q = sp.p_W - sph.center;
          const double qn = q.norm();
          const double e = qn - sph.radius_m;
          if (std::abs(e) < t && sp.n_W.dot(q) > 0.5 * qn) {
            cost += e * e;
            ++n_in;
          } else {
            cost += t * t;
          }
        }
        if (cost < best_cost) {
          best_cost = cost;
          best = sph;
          have = true;
          const double share = static_cast<double>(n_in) / score_set.size();
          const double p4 = share * share * share * share;
          needed =
              p4 >= 1 ? 20
              : p4 <= 1e-6
                  ? o.fruit_ransac_iterations
                  : std::max(20, static_cast<int>(std::ceil(std::log(1e-3) / std::log(1 - p4))));
        }
      }
      if (!have) break;
      std::vector<Eigen::Vector3d> inl;
      for (int i : rest)
        if (std::abs(best.Residual(w.pts[i].p_W)) < 2 * t) inl.push_back(w.pts[i].p_W);
      if (static_cast<int>(inl.size()) < o.fruit_min_inliers) break;
      // The refinements run on at most 400 of the inliers (every k-th); their inlier count
      // and RMS are then taken over all of them.
      std::vector<Eigen::Vector3d> sub;
      const size_t sub_stride = std::max<size_t>(1, (inl.size() + 399) / 400);
      for (size_t k = 0; k < inl.size(); k += sub_stride) sub.push_back(inl[k]);
      auto over_all = [&](SpheroidFitResult r) {
        if (!r.ok || sub_stride == 1) return r;
        double ss = 0;
        r.inliers = 0;
        for (const Eigen::Vector3d& q : inl) {
          const double e = r.spheroid.Residual(q);
          if (std::abs(e) > 2.5 * t) continue;
          ++r.inliers;
          ss += e * e;
        }
        r.rms_m = r.inliers > 0 ? std::sqrt(ss / r.inliers) : 0;
        return r;
      };
      SpheroidFitResult sf = over_all(RefineSpheroid(sub, best, t, false));
      if (!sf.ok) break;
      SpheroidFitResult ef = over_all(RefineSpheroid(sub, sf.spheroid, t, true));
      const bool use_spheroid = ef.ok && ef.spheroid.half_length_m > 0.8 * ef.spheroid.radius_m &&
                                ef.spheroid.half_length_m < 1.6 * ef.spheroid.radius_m &&
                                ef.spheroid.radius_m >= o.fruit_radius_min_m &&
                                ef.spheroid.radius_m <= o.fruit_radius_max_m;
      const SpheroidFitResult& f = use_spheroid ? ef : sf;
      std::vector<int> remaining;
      for (int i : rest)
        if (std::abs(f.spheroid.Residual(w.pts[i].p_W)) >= 2 * t) remaining.push_back(i);
      rest.swap(remaining);
      if (f.spheroid.radius_m < o.fruit_radius_min_m ||
          f.spheroid.radius_m > o.fruit_radius_max_m || f.inliers < o.fruit_min_inliers)
        continue;
      PerceivedFruit fr;
      fr.p_W_center = f.spheroid.center;
      fr.radius_m = f.spheroid.radius_m;
      fr.half_length_m = f.spheroid.half_length_m;
      fr.rms_m = f.rms_m;
      fr.inliers = f.inliers;
      fr.status = f.rms_m <= o.fit_threshold_m ? ObjectStatus::kFound : ObjectStatus::kAmbiguous;
      fruits.push_back(fr);
    }
  }
  return fruits;
}

/// Fruit → stem: a stem is plausible if its axis at the fruit's height lies between the
/// fruit's surface and a peduncle's length beyond; green points in the corridor from the
/// fruit's top to that axis (the peduncle) weigh in.
void Associate(const Work& w, const std::vector<PerceivedStem>& stems,
               std::vector<PerceivedFruit>* fruits) {
  const PipelineOptions& o = w.o;
  for (PerceivedFruit& f : *fruits) {
    std::vector<std::pair<double, int>> scores;
    for (size_t s = 0; s < stems.size(); ++s) {
      const PerceivedStem& st = stems[s];
      const double zf = f.p_W_center.z();
      const Eigen::Vector3d a = st.AxisPointAtHeight(zf);
      const double dh = (a - f.p_W_center).head<2>().norm();
      const double gap = dh - f.radius_m - st.radius_m;  // fruit surface to stem surface
      if (gap < -0.01 || gap > o.peduncle_max_m) continue;
      // Heights beyond what was seen of the stem count against it.
      const double out_of_range =
          std::max({0.0, st.z_min_m - (zf + f.half_length_m), zf - f.half_length_m - st.z_max_m});
      // A stem seen over a short height (a peduncle or petiole taken for a stem) counts
      // for less than one seen over 15 cm or more.
      const double extent = std::min(1.0, (st.z_max_m - st.z_min_m) / 0.15);
      double score =
          std::exp(-0.5 * std::pow(gap / 0.04, 2)) * std::exp(-out_of_range / 0.1) * extent;
      // Peduncle: green points in a 15 mm tube from the fruit top towards the stem axis.
      const Eigen::Vector3d top = f.p_W_center + Eigen::Vector3d(0, 0, f.half_length_m);
      const Eigen::Vector3d target = st.AxisPointAtHeight(top.z() + 0.02);
      const Eigen::Vector3d seg = target - top;
      const double L2 = seg.squaredNorm();
      int n_ped = 0;
      for (int i : w.green_idx) {
        const Eigen::Vector3d& q = w.pts[i].p_W;
        const double tq = L2 > 0 ? std::clamp((q - top).dot(seg) / L2, 0.0, 1.0) : 0.0;
        if (tq <= 0.0 || tq >= 1.0) continue;
        if ((top + tq * seg - q).norm() > 0.015) continue;
        if ((q - st.AxisPointAtHeight(q.z())).head<2>().norm() < st.radius_m + 0.004) continue;
        ++n_ped;
      }
      score *= 0.25 + std::min(1.0, n_ped / 25.0);
      // A stem fit with a residual well above the depth noise (a leaf's edge, a fruit's flank
      // taken for a stem) weighs less than a clean cylinder.
      score *= std::exp(-std::pow(st.rms_m / (0.5 * o.stem_ambiguous_rms_m), 2));
      scores.push_back({score, static_cast<int>(s)});
    }
    if (scores.empty()) {
      f.stem = -1;
      f.association_confidence = 0;
      continue;
    }
    std::sort(scores.begin(), scores.end(), [](auto& a, auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    f.stem = scores[0].second;
    const double second = scores.size() > 1 ? scores[1].first : 0.0;
    f.association_confidence = scores[0].first / (scores[0].first + second + 1e-12);
    if (f.association_confidence < o.association_ambiguous_below)
      f.status = ObjectStatus::kAmbiguous;
  }
}

}  // namespace

PerceivedScene Pipeline::RunPoints(const std::vector<SurfacePoint>& points) const {
  const auto t0 = Clock::now();
  PerceivedScene scene;
  const PipelineOptions& o = options_;
  Work w{points, o, {}, {}, {}};
  // Segmentation into candidates: colour class plus geometry (a stem's normals are near
  // horizontal: within the tilt cone and the normal noise).
  const double max_nz = std::sin(std::min(1.2, o.stem_max_tilt_rad + 0.35));
  std::vector<int> stem, green, fruit;
  for (size_t i = 0; i < points.size(); ++i) {
    const SurfacePoint& sp = points[i];
    if (!sp.p_W.allFinite()) continue;
    ++scene.points_valid;
    if (sp.cls == SurfacePoint::kGreen || sp.cls == SurfacePoint::kUnknown) {
      if (sp.cls == SurfacePoint::kGreen) green.push_back(static_cast<int>(i));
      if (sp.n_W.squaredNorm() > 0.5 && std::abs(sp.n_W.z()) < max_nz)
        stem.push_back(static_cast<int>(i));
    } else if (sp.cls == SurfacePoint::kFruit) {
      fruit.push_back(static_cast<int>(i));
    }
  }
  w.stem_idx = ThinByVoxel(points, stem, o.stem_voxel_m);
  w.green_idx = ThinByVoxel(points, green, 0.004);
  w.fruit_idx = ThinByVoxel(points, fruit, o.fruit_voxel_m);
  scene.stem_candidates = static_cast<int>(w.stem_idx.size());
  scene.fruit_candidates = static_cast<int>(w.fruit_idx.size());
  scene.timings.segmentation_ms = MsSince(t0);
  auto t1 = Clock::now();
  scene.stems = FitStems(w);
  scene.timings.stems_ms = MsSince(t1);
  t1 = Clock::now();
  scene.fruits = FitFruits(w);
  scene.timings.fruits_ms = MsSince(t1);
  t1 = Clock::now();
  Associate(w, scene.stems, &scene.fruits);
  scene.timings.association_ms = MsSince(t1);
  if (!scene.stems.empty() && !scene.fruits.empty())
    scene.status = SceneStatus::kOk;
  else if (!scene.stems.empty())
    scene.status = SceneStatus::kNoFruit;
  else if (!scene.fruits.empty())
    scene.status = SceneStatus::kNoStem;
  else
    scene.status = SceneStatus::kNothingFound;
  scene.frames = 0;
  scene.timings.total_ms = MsSince(t0);
  return scene;
}

}  // namespace cropsim::perception
