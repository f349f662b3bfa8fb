// GridIndex: a hashed uniform grid for fixed-radius and k-nearest neighbour queries that allocates
// nothing once configured.
//
// Why not the k-d tree: nanoflann allocates while building and its radius search pushes into a
// std::vector; DBSCAN and the RHT density weights run inside steady-state fit()/cluster() calls.
// Cells are hashed into a table of 2^k buckets (k fixed at configure), points are counting-sorted
// by bucket, and a query visits the cells around it. Two cells may share a bucket, so each point
// keeps its own cell coordinates and a query only takes the points whose cell is the visited one:
// no duplicates, no misses. Within a bucket points keep their index order, so queries are
// deterministic. Planar mode ignores z (2-D slices). Non-finite points are left out of the grid.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/algo/circle_fit.hpp"
#include "core/base/buffer_bytes.hpp"
#include "core/base/fixed_vector.hpp"
#include "core/base/types.hpp"

namespace sylva {

class GridIndex {
 public:
  GridIndex() = default;
  /// Sizes every buffer for up to `max_points` points (allocates).
  explicit GridIndex(std::size_t max_points) { configure(max_points); }
  /// Sizes every buffer for up to `max_points` points (allocates; start-up only).
  void configure(std::size_t max_points);

  [[nodiscard]] std::size_t capacity() const { return capacity_; }
  /// The bytes configure() sized (for the memory budget).
  [[nodiscard]] std::uint64_t buffer_bytes() const {
    return sylva::buffer_bytes_of(x_, y_, z_, cx_, cy_, cz_, indexed_, bucket_start_, sorted_,
                                  sorted_points_);
  }

  /// Indexes `points` with cubic cells of `cell_m`; false (and an empty grid) if there are more
  /// points than the capacity or the cell is not positive. Allocates nothing.
  [[nodiscard]] bool build(std::span<const Point3f> points, float cell_m, bool planar);
  /// The same for 2-D points (planar).
  [[nodiscard]] bool build(std::span<const Point2f> points, float cell_m);

  [[nodiscard]] std::size_t size() const { return size_; }
  /// Points left out because a coordinate was NaN or infinite.
  [[nodiscard]] std::size_t non_finite() const { return non_finite_; }
  [[nodiscard]] bool is_indexed(std::uint32_t i) const { return indexed_[i] != 0; }

  /// Calls fn(index, distance_sq) for every indexed point within `radius_m` (inclusive) of the
  /// query (x, y, z; z ignored when planar), in cell order and index order within a cell. If fn
  /// returns bool, returning false stops the query.
  template <typename Fn>
  void for_each_within(float x, float y, float z, float radius_m, Fn&& fn) const;

  /// for_each_within() that skips every bucket b for which skip_bucket(b) is true (a caller that
  /// knows a bucket holds nothing of interest, e.g. DBSCAN once all its points are labelled).
  template <typename Skip, typename Fn>
  void for_each_within_unless(float x, float y, float z, float radius_m, Skip&& skip_bucket,
                              Fn&& fn) const;
  /// Buckets of the hash table of the last build (a power of two, at least twice its points), the
  /// most any build can use (set by configure), and the bucket of indexed point i.
  [[nodiscard]] std::size_t bucket_count() const { return std::size_t{mask_} + 1; }
  [[nodiscard]] std::size_t bucket_capacity() const { return bucket_start_.size() - 1; }
  [[nodiscard]] std::uint32_t bucket_of_point(std::uint32_t i) const {
    return bucket_of(cx_[i], cy_[i], cz_[i]);
  }

  /// The number of indexed points within `radius_m` (inclusive) of the query, counted until it
  /// reaches `at_most` (then at_most): the same answer as counting with for_each_within() and
  /// stopping there, found sooner because the query's own cell, the one most likely full of
  /// neighbours, is visited first (DBSCAN's core test: "at least min_points?").
  [[nodiscard]] std::uint32_t count_within(float x, float y, float z, float radius_m,
                                           std::uint32_t at_most) const;

  /// Distance to the k-th nearest indexed point other than point `self`, or `max_distance_m` if
  /// that is smaller (the search stops there, which bounds the cost for isolated points); +inf if
  /// fewer than k others exist (and max_distance_m is infinite). k <= kMaxK.
  [[nodiscard]] float kth_neighbour_distance(
      std::uint32_t self, std::size_t k,
      float max_distance_m = std::numeric_limits<float>::infinity()) const;

  static constexpr std::size_t kMaxK = 32;

 private:
  [[nodiscard]] std::int32_t cell_of(float v) const;
  /// Points of cell (gx, gy, gz) within sqrt(r2) of (x, y, z), added to `count` until it reaches
  /// at_most; true once it has.
  bool count_cell(std::int32_t gx, std::int32_t gy, std::int32_t gz, float x, float y, float z,
                  float r2, std::uint32_t at_most, std::uint32_t& count) const;
  [[nodiscard]] std::uint32_t bucket_of(std::int32_t cx, std::int32_t cy, std::int32_t cz) const {
    const auto h = static_cast<std::uint32_t>(cx) * 73856093u ^
                   static_cast<std::uint32_t>(cy) * 19349663u ^
                   static_cast<std::uint32_t>(cz) * 83492791u;
    return (h ^ (h >> 15)) & mask_;
  }
  bool finish_build();
  static std::size_t table_size_for(std::size_t points);

  std::size_t capacity_ = 0;
  std::size_t size_ = 0;  // points given to build(), indexed or not
  std::size_t non_finite_ = 0;
  float cell_m_ = 1.0f;
  float inv_cell_ = 1.0f;
  bool planar_ = false;
  std::uint32_t mask_ = 0;
  std::int32_t min_cell_[3] = {0, 0, 0};
  std::int32_t max_cell_[3] = {0, 0, 0};
  FixedVector<float> x_, y_, z_;
  FixedVector<std::int32_t> cx_, cy_, cz_;
  FixedVector<std::uint8_t> indexed_;
  FixedVector<std::uint32_t> bucket_start_;  // table size + 1
  FixedVector<std::uint32_t> sorted_;        // point indices by bucket
  struct SortedPoint {
    float x, y, z;
    std::int32_t cx, cy, cz;
  };
  FixedVector<SortedPoint> sorted_points_;  // the points in sorted_ order
};

template <typename Fn>
void GridIndex::for_each_within(float x, float y, float z, float radius_m, Fn&& fn) const {
  for_each_within_unless(
      x, y, z, radius_m, [](std::uint32_t) { return false; }, std::forward<Fn>(fn));
}

template <typename Skip, typename Fn>
void GridIndex::for_each_within_unless(float x, float y, float z, float radius_m,
                                       Skip&& skip_bucket, Fn&& fn) const {
  if (size_ == 0 || !(radius_m >= 0.0f) || !std::isfinite(x) || !std::isfinite(y)) return;
  if (!planar_ && !std::isfinite(z)) return;
  const float r2 = radius_m * radius_m;
  const std::int32_t x0 = cell_of(x - radius_m), x1 = cell_of(x + radius_m);
  const std::int32_t y0 = cell_of(y - radius_m), y1 = cell_of(y + radius_m);
  const std::int32_t z0 = planar_ ? 0 : cell_of(z - radius_m);
  const std::int32_t z1 = planar_ ? 0 : cell_of(z + radius_m);
  for (std::int32_t gz = std::max(z0, min_cell_[2]); gz <= std::min(z1, max_cell_[2]); ++gz) {
    for (std::int32_t gy = std::max(y0, min_cell_[1]); gy <= std::min(y1, max_cell_[1]); ++gy) {
      for (std::int32_t gx = std::max(x0, min_cell_[0]); gx <= std::min(x1, max_cell_[0]); ++gx) {
        const std::uint32_t b = bucket_of(gx, gy, gz);
        if (skip_bucket(b)) continue;
        // The sorted copies keep a bucket's points contiguous: the scan reads memory in order.
        for (std::uint32_t s = bucket_start_[b]; s < bucket_start_[b + 1]; ++s) {
          const SortedPoint& sp = sorted_points_[s];
          if (sp.cx != gx || sp.cy != gy || sp.cz != gz) continue;  // shares the bucket only
          const float dx = sp.x - x, dy = sp.y - y, dz = planar_ ? 0.0f : sp.z - z;
          const float d2 = dx * dx + dy * dy + dz * dz;
          if (d2 > r2) continue;
          const std::uint32_t i = sorted_[s];
          if constexpr (std::is_same_v<decltype(fn(i, d2)), bool>) {
            if (!fn(i, d2)) return;
          } else {
            fn(i, d2);
          }
        }
      }
    }
  }
}

}  // namespace sylva
