// Tree matching, error statistics, stem-curve interpolation and terrain-grid sampling.
#include "core/eval/eval_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace sylva::eval {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Pair {
  double distance_m;
  std::size_t detection;
  std::size_t truth;
};

// Smallest gap between distinct sorted values (0 when there is a single value).
double smallest_gap(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  double gap = 0.0;
  for (std::size_t i = 1; i < values.size(); ++i) {
    const double d = values[i] - values[i - 1];
    // Values closer than a micrometre are the same coordinate written with rounding.
    if (d > 1e-6 && (gap == 0.0 || d < gap)) gap = d;
  }
  return gap;
}
}  // namespace

Matching match_nearest_pairs(std::span<const PointXY> detections, std::span<const PointXY> truths,
                             double radius_m) {
  Matching m;
  m.truth_of_detection.assign(detections.size(), -1);
  m.detection_of_truth.assign(truths.size(), -1);
  m.distance_m.assign(detections.size(), kNaN);
  // Brute force over all pairs: a plot holds hundreds of trees, so n*m stays small, and the
  // evaluation runs offline.
  std::vector<Pair> pairs;
  for (std::size_t d = 0; d < detections.size(); ++d) {
    for (std::size_t t = 0; t < truths.size(); ++t) {
      const double dist =
          std::hypot(detections[d].x_m - truths[t].x_m, detections[d].y_m - truths[t].y_m);
      if (dist <= radius_m) pairs.push_back({dist, d, t});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    if (a.distance_m != b.distance_m) return a.distance_m < b.distance_m;
    if (a.detection != b.detection) return a.detection < b.detection;
    return a.truth < b.truth;
  });
  for (const Pair& p : pairs) {
    if (m.truth_of_detection[p.detection] >= 0 || m.detection_of_truth[p.truth] >= 0) continue;
    m.truth_of_detection[p.detection] = static_cast<long>(p.truth);
    m.detection_of_truth[p.truth] = static_cast<long>(p.detection);
    m.distance_m[p.detection] = p.distance_m;
  }
  return m;
}

ErrorStats error_stats(std::span<const double> errors) {
  ErrorStats s;
  s.n = errors.size();
  if (errors.empty()) {
    s.rmse = s.bias = s.std = kNaN;
    return s;
  }
  double sum = 0.0;
  double sum_sq = 0.0;
  for (double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  const double n = static_cast<double>(errors.size());
  s.bias = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  // Two-pass for the deviation: sum_sq/n - bias^2 cancels badly when the bias dominates.
  double dev_sq = 0.0;
  for (double e : errors) dev_sq += (e - s.bias) * (e - s.bias);
  s.std = std::sqrt(dev_sq / n);
  return s;
}

Result<CurveSample> interpolate_curve(std::span<const CurveSample> curve, double h_m) {
  if (curve.empty() || !(h_m >= curve.front().h_m) || !(h_m <= curve.back().h_m)) {
    return fail(ErrorCode::kNotFound, "height outside the curve");
  }
  // First row with h >= h_m; it exists because h_m <= back().h_m.
  const auto it = std::lower_bound(curve.begin(), curve.end(), h_m,
                                   [](const CurveSample& s, double h) { return s.h_m < h; });
  if (it->h_m == h_m || it == curve.begin()) return *it;
  const CurveSample& hi = *it;
  const CurveSample& lo = *(it - 1);
  const double t = (h_m - lo.h_m) / (hi.h_m - lo.h_m);
  return CurveSample{h_m, lo.x_m + t * (hi.x_m - lo.x_m), lo.y_m + t * (hi.y_m - lo.y_m),
                     lo.diameter_m + t * (hi.diameter_m - lo.diameter_m)};
}

Result<GridSampler> GridSampler::build(std::span<const GridNode> nodes, std::size_t* bad_node) {
  GridSampler g;
  if (nodes.empty()) return g;
  std::vector<double> xs;
  std::vector<double> ys;
  xs.reserve(nodes.size());
  ys.reserve(nodes.size());
  for (const GridNode& n : nodes) {
    xs.push_back(n.x_m);
    ys.push_back(n.y_m);
  }
  g.x0_m_ = *std::min_element(xs.begin(), xs.end());
  g.y0_m_ = *std::min_element(ys.begin(), ys.end());
  const double x1 = *std::max_element(xs.begin(), xs.end());
  const double y1 = *std::max_element(ys.begin(), ys.end());
  double cx = smallest_gap(std::move(xs));
  double cy = smallest_gap(std::move(ys));
  if (cx == 0.0) cx = cy;
  if (cy == 0.0) cy = cx;
  if (cx == 0.0) cx = cy = 1.0;  // a single node: any cell size samples only that node
  g.cell_x_m_ = cx;
  g.cell_y_m_ = cy;
  g.nx_ = std::lround((x1 - g.x0_m_) / cx) + 1;
  g.ny_ = std::lround((y1 - g.y0_m_) / cy) + 1;
  g.z_m_.assign(static_cast<std::size_t>(g.nx_ * g.ny_), kNaN);
  std::vector<bool> seen(g.z_m_.size(), false);
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const double fx = (nodes[i].x_m - g.x0_m_) / cx;
    const double fy = (nodes[i].y_m - g.y0_m_) / cy;
    const long ix = std::lround(fx);
    const long iy = std::lround(fy);
    const std::size_t k = static_cast<std::size_t>(iy * g.nx_ + ix);
    if (std::abs(fx - static_cast<double>(ix)) > 0.01 ||
        std::abs(fy - static_cast<double>(iy)) > 0.01) {
      if (bad_node != nullptr) *bad_node = i;
      return fail(ErrorCode::kInvalidArgument,
                  "node (" + std::to_string(nodes[i].x_m) + ", " + std::to_string(nodes[i].y_m) +
                      ") is not on the regular grid of cell " + std::to_string(cx) + " x " +
                      std::to_string(cy) + " m");
    }
    if (seen[k]) {
      if (bad_node != nullptr) *bad_node = i;
      return fail(ErrorCode::kInvalidArgument, "node (" + std::to_string(nodes[i].x_m) + ", " +
                                                   std::to_string(nodes[i].y_m) +
                                                   ") repeats an earlier node");
    }
    seen[k] = true;
    g.z_m_[k] = nodes[i].z_m;
  }
  return g;
}

double GridSampler::at(long ix, long iy) const {
  if (ix < 0 || iy < 0 || ix >= nx_ || iy >= ny_) return kNaN;
  return z_m_[static_cast<std::size_t>(iy * nx_ + ix)];
}

Result<double> GridSampler::sample(double x_m, double y_m) const {
  if (z_m_.empty()) return fail(ErrorCode::kNotFound, "empty grid");
  const double fx = (x_m - x0_m_) / cell_x_m_;
  const double fy = (y_m - y0_m_) / cell_y_m_;
  if (!std::isfinite(fx) || !std::isfinite(fy)) return fail(ErrorCode::kNotFound, "not finite");
  const double flx = std::floor(fx);
  const double fly = std::floor(fy);
  // Far outside the grid: avoid converting huge values to long.
  if (flx < -2.0 || fly < -2.0 || flx > static_cast<double>(nx_) + 1.0 ||
      fly > static_cast<double>(ny_) + 1.0) {
    return fail(ErrorCode::kNotFound, "outside the grid");
  }
  long ix = static_cast<long>(flx);
  long iy = static_cast<long>(fly);
  double tx = fx - flx;
  double ty = fy - fly;
  // On the last column or row (up to rounding), interpolate in the cell below it, so that the
  // grid's far edges are bilinear too and not the nearest node.
  if (ix == nx_ - 1 && ix > 0 && tx < 1e-9) {
    --ix;
    tx = 1.0;
  }
  if (iy == ny_ - 1 && iy > 0 && ty < 1e-9) {
    --iy;
    ty = 1.0;
  }
  const double z00 = at(ix, iy);
  const double z10 = at(ix + 1, iy);
  const double z01 = at(ix, iy + 1);
  const double z11 = at(ix + 1, iy + 1);
  if (std::isfinite(z00) && std::isfinite(z10) && std::isfinite(z01) && std::isfinite(z11)) {
    return (1 - tx) * (1 - ty) * z00 + tx * (1 - ty) * z10 + (1 - tx) * ty * z01 + tx * ty * z11;
  }
  // Nearest node within half a cell (lround of fx is within 0.5 of fx by construction).
  const double z = at(std::lround(fx), std::lround(fy));
  if (std::isfinite(z)) return z;
  return fail(ErrorCode::kNotFound, "no terrain here");
}

PointXY RigidXY::apply(const PointXY& p) const {
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  return {c * p.x_m - s * p.y_m + dx_m, s * p.x_m + c * p.y_m + dy_m};
}

Result<RigidXY> fit_rigid_xy(std::span<const PointXY> from, std::span<const PointXY> to) {
  if (from.size() != to.size() || from.size() < 2) {
    return fail(ErrorCode::kInvalidArgument,
                "rigid alignment: expected at least two index-aligned pairs, found " +
                    std::to_string(from.size()) + " and " + std::to_string(to.size()));
  }
  const double n = static_cast<double>(from.size());
  double fx = 0.0, fy = 0.0, tx = 0.0, ty = 0.0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    fx += from[i].x_m;
    fy += from[i].y_m;
    tx += to[i].x_m;
    ty += to[i].y_m;
  }
  fx /= n;
  fy /= n;
  tx /= n;
  ty /= n;
  // The yaw maximising sum <R a_i, b_i> over the centred pairs: atan2(sum a x b, sum a . b).
  double dot = 0.0, cross = 0.0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    const double ax = from[i].x_m - fx, ay = from[i].y_m - fy;
    const double bx = to[i].x_m - tx, by = to[i].y_m - ty;
    dot += ax * bx + ay * by;
    cross += ax * by - ay * bx;
  }
  RigidXY r;
  r.yaw_rad = (dot == 0.0 && cross == 0.0) ? 0.0 : std::atan2(cross, dot);
  const double c = std::cos(r.yaw_rad), s = std::sin(r.yaw_rad);
  r.dx_m = tx - (c * fx - s * fy);
  r.dy_m = ty - (s * fx + c * fy);
  return r;
}

}  // namespace sylva::eval
