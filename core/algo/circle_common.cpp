// Shared pieces of the robust circle fitters (see circle_common.hpp).
#include "core/algo/circle_common.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace sylva {

namespace {
std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
bool finite(const Point2f& p) { return std::isfinite(p.x_m) && std::isfinite(p.y_m); }
}  // namespace

void Xoshiro256::reseed(std::uint64_t seed) {
  std::uint64_t x = seed;
  for (auto& s : s_) s = splitmix64(x);
}

std::uint64_t Xoshiro256::next() {
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

std::optional<Circle> circle_through(const Point2f& a, const Point2f& b, const Point2f& c) {
  // In coordinates relative to a, so that large map coordinates keep their precision.
  const double bx = static_cast<double>(b.x_m) - a.x_m, by = static_cast<double>(b.y_m) - a.y_m;
  const double qx = static_cast<double>(c.x_m) - a.x_m, qy = static_cast<double>(c.y_m) - a.y_m;
  const double bb = bx * bx + by * by, qq = qx * qx + qy * qy;
  const double cross = bx * qy - by * qx;
  // |cross| = |b||q| sin(angle at a): reject coincident and nearly collinear triplets.
  if (!(bb > 0.0) || !(qq > 0.0) || !(std::abs(cross) > 1e-6 * std::sqrt(bb * qq))) {
    return std::nullopt;
  }
  const double d = 2.0 * cross;
  const double ux = (qy * bb - by * qq) / d;
  const double uy = (bx * qq - qx * bb) / d;
  const Circle circle{ux + a.x_m, uy + a.y_m, std::hypot(ux, uy)};
  if (!std::isfinite(circle.cx_m) || !std::isfinite(circle.cy_m) || !std::isfinite(circle.r_m)) {
    return std::nullopt;
  }
  return circle;
}

bool slice_is_degenerate(std::span<const Point2f> points) {
  if (points.size() < 3) return true;
  double mx = 0.0, my = 0.0;
  for (const Point2f& p : points) mx += p.x_m, my += p.y_m;
  mx /= static_cast<double>(points.size());
  my /= static_cast<double>(points.size());
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  for (const Point2f& p : points) {
    const double u = p.x_m - mx, v = p.y_m - my;
    sxx += u * u, syy += v * v, sxy += u * v;
  }
  // Smallest eigenvalue of the scatter matrix against the largest: the spread across the line.
  const double mean = 0.5 * (sxx + syy);
  const double dev = std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
  const double lo = mean - dev, hi = mean + dev;
  return !(hi > 1e-12) || !(lo > 1e-8 * hi);
}

bool circle_admissible(const Circle& circle, const CircleWindow& window, double min_radius_m,
                       double max_radius_m) {
  if (!(circle.r_m >= min_radius_m && circle.r_m <= max_radius_m)) return false;
  if (!window.active) return true;
  const double step =
      std::hypot(circle.cx_m - window.previous.cx_m, circle.cy_m - window.previous.cy_m);
  return step <= window.max_centre_step_m &&
         circle.r_m >= window.radius_low * window.previous.r_m &&
         circle.r_m <= window.radius_high * window.previous.r_m;
}

std::span<const Point2f> SliceBuffer::load(std::span<const Point2f> input) {
  std::size_t finite_count = 0;
  for (const Point2f& p : input) finite_count += finite(p) ? 1 : 0;
  non_finite_ += input.size() - finite_count;
  const std::size_t cap = points_.size();
  // Keep finite point j (in input order) when floor(j * cap / finite_count) advances.
  std::size_t n = 0, j = 0;
  for (const Point2f& p : input) {
    if (!finite(p)) continue;
    const bool keep =
        finite_count <= cap || (j * cap) / finite_count != ((j + 1) * cap) / finite_count;
    ++j;
    if (keep && n < cap) points_[n++] = p;
  }
  thinned_ += finite_count - n;
  return {points_.data(), n};
}

void DensitySampler::prepare(std::span<const Point2f> points, std::size_t k, bool uniform) {
  n_ = std::min(points.size(), cumulative_.size());
  uniform_ = uniform || n_ < 3;
  if (uniform_) return;
  k = std::clamp<std::size_t>(k, 1, std::min<std::size_t>(n_ - 1, GridIndex::kMaxK));
  float lo_x = points[0].x_m, hi_x = lo_x, lo_y = points[0].y_m, hi_y = lo_y;
  for (std::size_t i = 0; i < n_; ++i) {
    lo_x = std::min(lo_x, points[i].x_m);
    hi_x = std::max(hi_x, points[i].x_m);
    lo_y = std::min(lo_y, points[i].y_m);
    hi_y = std::max(hi_y, points[i].y_m);
  }
  // About k points per occupied cell on a stem outline: cell ~ extent * k / n.
  const float extent = std::max(hi_x - lo_x, hi_y - lo_y);
  const float cell = std::max(extent * static_cast<float>(k) / static_cast<float>(n_), 0.002f);
  // The search grid is coarser than the density scale: on an outline ~1.6 points fall in a cell of
  // `cell`, so the k-th neighbour (~1.6 cells away) took the 5 x 5 cells around; cells of
  // kSearchCellFactor x cell find it in the 3 x 3, where the search skips the neighbour cells
  // farther than the k-th distance so far (4 was the fastest of 1.5 to 6 on deciduous seed 1,
  // with that skip). The distance is the same (the search is exact up to the cap, which stays
  // kMaxSearchCells x `cell`): outputs unchanged.
  if (!grid_.build(points.first(n_), cell * kSearchCellFactor)) {
    uniform_ = true;
    return;
  }
  double total = 0.0;
  for (std::size_t i = 0; i < n_; ++i) {
    const float d =
        grid_.kth_neighbour_distance(static_cast<std::uint32_t>(i), k, kMaxSearchCells * cell);
    total += 1.0 / static_cast<double>(std::max(d, kMinDistance_m));
    cumulative_[i] = total;
  }
  std::size_t i = 0;
  for (std::size_t j = 0; j <= n_; ++j) {
    const double threshold = total * static_cast<double>(j) / static_cast<double>(n_);
    while (i < n_ && cumulative_[i] <= threshold) ++i;
    guide_[j] = static_cast<std::uint32_t>(i);
  }
}

std::uint32_t DensitySampler::draw(Xoshiro256& rng) const {
  const auto n = static_cast<std::uint32_t>(n_);
  if (uniform_) return rng.below(n);
  const double total = cumulative_[n_ - 1];
  const double u = rng.uniform01() * total;
  if (!(total > 0.0) || !std::isfinite(total)) return n - 1;  // as the full search then ends
  // The first i with cumulative_[i] > u, as std::upper_bound over all of them finds it: searched
  // between the guides one bucket either side of u's (rounding of the bucket index), once that
  // range is checked to hold the answer; else over all.
  const auto bucket = static_cast<std::size_t>(
      std::clamp(u / total * static_cast<double>(n_), 0.0, static_cast<double>(n_ - 1)));
  std::size_t lo = guide_[bucket > 0 ? bucket - 1 : 0];
  std::size_t hi = guide_[std::min(bucket + 2, n_)];
  if (!((lo == 0 || cumulative_[lo - 1] <= u) && (hi >= n_ || cumulative_[hi] > u))) {
    lo = 0;
    hi = n_;
  }
  const auto it = std::upper_bound(cumulative_.begin() + static_cast<std::ptrdiff_t>(lo),
                                   cumulative_.begin() + static_cast<std::ptrdiff_t>(hi), u);
  return std::min(static_cast<std::uint32_t>(it - cumulative_.begin()), n - 1);
}

bool DensitySampler::draw_triplet(Xoshiro256& rng, std::uint32_t out[3]) const {
  if (n_ < 3) return false;
  for (int k = 0; k < 3; ++k) {
    int attempts = 0;
    do {
      out[k] = draw(rng);
    } while (((k > 0 && out[k] == out[0]) || (k > 1 && out[k] == out[1])) && ++attempts < 32);
    if (attempts >= 32) return false;
  }
  return true;
}

std::uint32_t count_near_circle(std::span<const Point2f> points, const Circle& circle,
                                double band_m) {
  std::uint32_t count = 0;
  for (const Point2f& p : points) {
    const double d = radial_distance(p.x_m - circle.cx_m, p.y_m - circle.cy_m);
    count += std::abs(d - circle.r_m) <= band_m ? 1u : 0u;
  }
  return count;
}

double widest_arc_deg(std::span<const Point2f> points, const Circle& circle) {
  if (!(circle.r_m > 0.0) || !std::isfinite(circle.r_m)) return 0.0;
  const double circumference = 2.0 * std::numbers::pi * circle.r_m;
  const int sectors = std::clamp(static_cast<int>(circumference / kArcSectorLength_m),
                                 kArcMinSectors, kArcMaxSectors);
  const double band = std::max(kArcBandMin_m, kArcBandFraction * circle.r_m);
  std::array<bool, kArcMaxSectors> hit{};
  int hits = 0;
  for (const Point2f& p : points) {
    const double dx = p.x_m - circle.cx_m, dy = p.y_m - circle.cy_m;
    if (!(std::abs(radial_distance(dx, dy) - circle.r_m) <= band)) continue;
    double a = std::atan2(dy, dx) / (2.0 * std::numbers::pi);  // [-0.5, 0.5]
    if (a < 0.0) a += 1.0;
    const int s = std::min(sectors - 1, static_cast<int>(a * sectors));
    if (!hit[static_cast<std::size_t>(s)]) {
      hit[static_cast<std::size_t>(s)] = true;
      ++hits;
    }
  }
  if (hits == sectors) return 360.0;
  // Runs around the wrap: start just after an empty sector.
  int start = 0;
  while (hit[static_cast<std::size_t>(start)]) ++start;
  int best = 0, run = 0;
  for (int k = 1; k <= sectors; ++k) {
    if (hit[static_cast<std::size_t>((start + k) % sectors)]) {
      best = std::max(best, ++run);
    } else {
      run = 0;
    }
  }
  return 360.0 * best / sectors;
}

namespace {
// Gauss-Newton on (cx, cy, r) over `points`; nullopt if singular or not finite.
std::optional<Circle> gauss_newton(std::span<const Point2f> points, Circle c) {
  for (int iteration = 0; iteration < 20; ++iteration) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtf = Eigen::Vector3d::Zero();
    for (const Point2f& p : points) {
      const double dx = p.x_m - c.cx_m, dy = p.y_m - c.cy_m;
      const double d = radial_distance(dx, dy);
      if (d < 1e-12) continue;
      const Eigen::Vector3d j(-dx / d, -dy / d, -1.0);
      jtj += j * j.transpose();
      jtf += j * (d - c.r_m);
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtf);
    if (!step.allFinite()) return std::nullopt;
    c.cx_m += step.x();
    c.cy_m += step.y();
    c.r_m += step.z();
    if (!std::isfinite(c.r_m) || !(c.r_m > 0.0)) return std::nullopt;
    if (step.norm() < 1e-9) break;
  }
  return c;
}
}  // namespace

std::optional<Circle> refine_circle(std::span<const Point2f> points, const Circle& initial,
                                    double band_m, std::span<Point2f> scratch,
                                    std::uint32_t* inliers) {
  Circle current = initial;
  std::size_t n = 0;
  for (int round = 0; round < 2; ++round) {
    n = 0;
    for (const Point2f& p : points) {
      const double d = radial_distance(p.x_m - current.cx_m, p.y_m - current.cy_m);
      if (std::abs(d - current.r_m) <= band_m && n < scratch.size()) scratch[n++] = p;
    }
    if (n < 3) return std::nullopt;
    const auto fitted = gauss_newton(scratch.first(n), current);
    if (!fitted) return std::nullopt;
    current = *fitted;
  }
  if (inliers != nullptr) *inliers = static_cast<std::uint32_t>(n);
  return current;
}

}  // namespace sylva
