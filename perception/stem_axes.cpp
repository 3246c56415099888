#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "perception/pipeline_internal.h"

namespace cropsim::perception::internal {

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

}  // namespace cropsim::perception::internal
