// DBSCAN (Ester et al. 1996) over 3-D points (height bands) or their 2-D projection, with every
// buffer sized once at configure: cluster() allocates nothing.
//
// Definitions (they make the result deterministic and are what the brute-force oracle in
// tests/circles/test_dbscan.cpp checks):
//   N(p)      = { q : |p - q| <= eps }, p included;  p is a core point if |N(p)| >= min_points.
//   clusters  = connected components of core points (q joins p's component if q is core and in
//               N(p)), numbered 0, 1, ... in the order of their lowest-index core point.
//   border    = a non-core point in N(p) of some core p: it joins the FIRST cluster that reaches
//               it, i.e. the lowest-numbered cluster with a core point within eps.
//   noise     = everything else, label kNoise; non-finite points are noise too (and counted).
// Every cluster is reported, the last one included (the published code loses the last cluster of
// each band; tests/circles/test_dbscan.cpp has the regression test).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/algo/grid_index.hpp"
#include "core/base/buffer_bytes.hpp"
#include "core/base/result.hpp"
#include "core/base/task_runner.hpp"
#include "core/base/types.hpp"
#include "core/config.hpp"

namespace sylva {

struct DbscanStats {
  std::size_t clusters = 0;           ///< clusters found (labels 0 .. clusters-1)
  std::size_t noise_points = 0;       ///< points labelled kNoise (non-finite ones included)
  std::size_t non_finite_points = 0;  ///< points with a NaN/inf coordinate
  std::size_t unsized_clusters = 0;   ///< clusters whose size did not fit cluster_sizes
};

class Dbscan {
 public:
  static constexpr std::int32_t kNoise = -1;

  /// eps and min_points from `config` (dbscan_eps_m, dbscan_min_points); buffers for up to
  /// `max_points` points (allocates). `planar` clusters on x, y only.
  Dbscan(const SegmentationConfig& config, std::size_t max_points, bool planar = false);
  /// The same with explicit parameters.
  Dbscan(double eps_m, std::int32_t min_points, std::size_t max_points, bool planar = false);

  /// Labels every point (labels.size() == points.size()): cluster id or kNoise. Writes the size of
  /// cluster c to cluster_sizes[c] for c < cluster_sizes.size() (a cluster count larger than that
  /// is reported in unsized_clusters; points.size() entries always suffice). Fails with
  /// kCapacity / kInvalidArgument when points exceed the capacity or labels has the wrong size.
  /// Allocates nothing (except the message of an error). `runner`: the core-point test (most of
  /// the cost) runs as tasks over chunks of the points; the result is the same either way.
  Result<DbscanStats> cluster(std::span<const Point3f> points, std::span<std::int32_t> labels,
                              std::span<std::uint32_t> cluster_sizes, TaskRunner* runner = nullptr);

  [[nodiscard]] double eps_m() const { return eps_m_; }
  [[nodiscard]] std::int32_t min_points() const { return min_points_; }
  [[nodiscard]] std::size_t capacity() const { return grid_.capacity(); }
  /// The bytes its constructor sized (for the memory budget).
  [[nodiscard]] std::uint64_t buffer_bytes() const {
    return grid_.buffer_bytes() + sylva::buffer_bytes_of(core_, stack_, unlabelled_);
  }

 private:
  /// Chunks of the core-point test per lane of a runner (balance: bands are dense in parts).
  static constexpr std::size_t kCoreChunksPerLane = 8;
  struct CoreTask {
    Dbscan* self;
    std::span<const Point3f> points;
    std::span<std::int32_t> labels;
    std::size_t chunks;
  };
  static void core_task(void* context, std::size_t task, std::size_t lane);
  /// Labels points [begin, end) kNoise and marks the core points among them.
  void mark_core_points(std::span<const Point3f> points, std::span<std::int32_t> labels,
                        std::size_t begin, std::size_t end);

  double eps_m_;
  std::int32_t min_points_;
  bool planar_;
  GridIndex grid_;
  std::vector<std::uint8_t> core_;
  std::vector<std::uint32_t> stack_;
  std::vector<std::uint32_t> unlabelled_;  // per grid bucket
};

}  // namespace sylva
