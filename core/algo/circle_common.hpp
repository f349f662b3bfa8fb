// What the robust circle fitters share: a small portable PRNG, circles through three points, the
// window and radius-range test, density-weighted index sampling, the slice copy that drops
// non-finite points, and a geometric least-squares refinement on the points near a circle.
//
// The PRNG is xoshiro256** seeded by splitmix64 with our own uniform mappings: std distributions
// differ between standard libraries, and a fitter must give the same circle everywhere.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "core/algo/circle_fit.hpp"
#include "core/algo/grid_index.hpp"

namespace sylva {

/// xoshiro256** (Blackman & Vigna), state from splitmix64 of the seed.
class Xoshiro256 {
 public:
  explicit Xoshiro256(std::uint64_t seed = 1) { reseed(seed); }
  void reseed(std::uint64_t seed);
  std::uint64_t next();
  /// Uniform in [0, 1) with 53 random bits.
  double uniform01() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [0, n), n > 0 (multiply-shift: bias below 2^-32 for n < 2^32).
  std::uint32_t below(std::uint32_t n) {
    return static_cast<std::uint32_t>(((next() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
  }

 private:
  std::uint64_t s_[4] = {};
};

/// The circle through three points; nullopt if two coincide or they are (nearly) collinear.
std::optional<Circle> circle_through(const Point2f& a, const Point2f& b, const Point2f& c);

/// Fewer than 3 points, or all (nearly) on one line or one spot: no circle is defined.
bool slice_is_degenerate(std::span<const Point2f> points);

/// Radius in [min_radius_m, max_radius_m] and, if the window is active, inside it.
bool circle_admissible(const Circle& circle, const CircleWindow& window, double min_radius_m,
                       double max_radius_m);

/// The finite points of a slice, copied into a buffer of fixed capacity. A slice larger than the
/// capacity is thinned by a fixed stride (deterministic) and counted in thinned_points().
class SliceBuffer {
 public:
  explicit SliceBuffer(std::size_t max_points) : points_(max_points) {}
  /// Copies the finite points of `input` (thinned if needed); returns the copy.
  std::span<const Point2f> load(std::span<const Point2f> input);
  [[nodiscard]] std::size_t capacity() const { return points_.size(); }
  [[nodiscard]] std::uint64_t thinned_points() const { return thinned_; }
  [[nodiscard]] std::uint64_t non_finite_points() const { return non_finite_; }

 private:
  std::vector<Point2f> points_;
  std::uint64_t thinned_ = 0;
  std::uint64_t non_finite_ = 0;
};

/// Density-weighted sampling (RHT, RANSAC*): a point's weight is 1 / d_k, d_k the distance to its
/// k-th nearest neighbour in the slice (floored at kMinDistance_m and capped at kMaxSearchCells
/// grid cells, cell ~ extent x k / n, which bounds the search for isolated points), so points on
/// the dense stem surface are drawn more often than isolated clutter.
class DensitySampler {
 public:
  static constexpr float kMinDistance_m = 0.001f;
  static constexpr float kMaxSearchCells = 8.0f;
  static constexpr float kSearchCellFactor = 4.0f;  ///< search-grid cell / density cell
  explicit DensitySampler(std::size_t max_points)
      : grid_(max_points), cumulative_(max_points, 0.0), guide_(max_points + 1, 0) {}
  /// Computes the weights of `points` for k neighbours (k clamped to [1, n-1] and to
  /// GridIndex::kMaxK); uniform weights if `uniform`.
  void prepare(std::span<const Point2f> points, std::size_t k, bool uniform);
  /// An index drawn with probability proportional to its weight.
  std::uint32_t draw(Xoshiro256& rng) const;
  /// Three distinct indices (false if the slice has fewer than 3 points or draws keep colliding).
  bool draw_triplet(Xoshiro256& rng, std::uint32_t out[3]) const;
  /// The running sum of the weights up to and including point i.
  [[nodiscard]] double cumulative_weight(std::size_t i) const { return cumulative_[i]; }
  [[nodiscard]] double weight(std::size_t i) const {
    return cumulative_[i] - (i == 0 ? 0.0 : cumulative_[i - 1]);
  }

 private:
  GridIndex grid_;
  std::vector<double> cumulative_;
  // Guide table (Chen and Asau): guide_[j] = the first i with cumulative_[i] > j / n of the total,
  // so a draw searches two or three buckets instead of the whole cumulative sum.
  std::vector<std::uint32_t> guide_;
  std::size_t n_ = 0;
  bool uniform_ = true;
};

/// Geometric least squares (Gauss-Newton on |p - c| - r) over the points within `band_m` of
/// `initial`, the band re-taken once after the first solve. nullopt with fewer than 3 such points
/// or when the solve fails. `scratch` holds the selected points (its size is the limit).
std::optional<Circle> refine_circle(std::span<const Point2f> points, const Circle& initial,
                                    double band_m, std::span<Point2f> scratch,
                                    std::uint32_t* inliers = nullptr);

/// Points within band_m of the circle.
std::uint32_t count_near_circle(std::span<const Point2f> points, const Circle& circle,
                                double band_m);

/// The widest unbroken arc of `circle` that its points trace, in degrees: the circle is cut into
/// equal sectors about kArcSectorLength_m long (kArcMinSectors to kArcMaxSectors of them), a
/// sector counts when a point within max(kArcBandMin_m, kArcBandFraction x radius) of the circle
/// falls in it, and the longest run of counted sectors (around the wrap) is returned; 0 without
/// such a point, 360 when every sector counts. A stem shows any viewpoint one unbroken arc of its
/// surface; a circle through one or two thin objects (a sapling, twigs, two stems' edges) that
/// happen to lie on it traces short runs with gaps between them.
double widest_arc_deg(std::span<const Point2f> points, const Circle& circle);
inline constexpr double kArcSectorLength_m = 0.025;
inline constexpr int kArcMinSectors = 8;
inline constexpr int kArcMaxSectors = 36;
inline constexpr double kArcBandMin_m = 0.015;
inline constexpr double kArcBandFraction = 0.25;

}  // namespace sylva
