// VoxelFilter: streaming voxel down-sampling with packed 64-bit keys, sorted, centroid per voxel.
//
// A payload is voxelised scan by scan: configure() sizes one buffer of (key, point) entries once;
// add() appends the points of one scan (already in the payload frame) and sorts them by key as one
// *run*, so the sorting happens while the payload's scans arrive; finish() merges the sorted runs
// (a tournament tree over the runs, ties to the earlier run) and writes one point per occupied
// voxel, the centroid of its points, in key order. To keep that merge shallow, add() also merges
// the newest run into the one before while that one is at most twice its size (a binary counter:
// about log2(scans) runs remain), with the unused tail of the entry buffer as scratch (a merge
// whose smaller run does not fit there waits for finish(); no memory beyond the capacity). So the
// sorting happens while the payload's scans arrive, and finish() costs one shallow merge pass
// instead of sorting the whole payload inside the payload's latency window. Beyond max_runs
// runs, further points join the last run, which finish() then sorts (correct, only slower).
// Equal keys keep the order they were added in across runs. Keys pack three
// 21-bit voxel coordinates relative to a configurable origin (small_gicp's layout); a point whose
// coordinate falls outside the 21-bit range (+-2^20 voxels) is counted and dropped, never wrapped
// into a wrong voxel. Nothing allocates after configure(). Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "core/base/fixed_vector.hpp"
#include "core/base/result.hpp"
#include "core/base/types.hpp"

namespace sylva {

/// What happened to the points of one payload (reset by finish()).
struct VoxelStats {
  std::uint64_t added = 0;                 ///< points passed to add()
  std::uint64_t accepted = 0;              ///< points that went into a voxel
  std::uint64_t kept = 0;                  ///< voxels written by finish() (output points)
  std::uint64_t dropped_capacity = 0;      ///< the buffer was full
  std::uint64_t dropped_out_of_range = 0;  ///< a voxel coordinate outside +-2^20 of the origin
  std::uint64_t dropped_non_finite = 0;    ///< NaN or infinite coordinate
};

class VoxelFilter {
 public:
  /// Bits per voxel coordinate in a key; coordinates span [-2^20, 2^20) voxels around the origin.
  static constexpr int kKeyBits = 21;
  static constexpr std::int64_t kKeyHalfRange = std::int64_t{1} << (kKeyBits - 1);

  /// Sorted runs (add() calls) kept apart per payload by default; a payload of 20 m at a walking
  /// pace has about 200 scans.
  static constexpr std::size_t kDefaultMaxRuns = 1024;

  /// Allocates room for `capacity_points` points per payload and `max_runs` runs, once.
  /// kInvalidArgument for a non-positive or non-finite voxel size or a zero capacity or run count.
  Status configure(std::size_t capacity_points, double voxel_size_m, Point3d origin_m = {},
                   std::size_t max_runs = kDefaultMaxRuns);
  /// Moves the key origin (e.g. to the payload's first sensor position); call between payloads.
  void set_origin(Point3d origin_m) noexcept { origin_m_ = origin_m; }

  /// Appends the points of one scan and sorts them by key (one run). Points beyond the capacity,
  /// outside the key range or non-finite are counted in stats() and dropped. Never allocates.
  void add(std::span<const Point3f> points) noexcept;

  /// Merges the sorted runs, writes one centroid per voxel into `out` (cleared first, key order)
  /// and returns the payload's statistics; then the filter is empty for the next payload.
  /// kCapacity (`out` left empty, buffer kept) when `out` cannot hold every voxel.
  Result<VoxelStats> finish(FixedVector<Point3f>& out);

  [[nodiscard]] const VoxelStats& stats() const noexcept { return stats_; }
  [[nodiscard]] std::size_t capacity() const noexcept { return entries_.capacity(); }
  /// The bytes configure() sized (for the memory budget).
  [[nodiscard]] std::uint64_t buffer_bytes() const noexcept;
  /// Sorted runs buffered for the current payload.
  [[nodiscard]] std::size_t runs() const noexcept { return run_begin_.size(); }
  [[nodiscard]] double voxel_size_m() const noexcept { return voxel_size_m_; }

  /// The packed key of `p`, or false when `p` is non-finite or outside the key range (exposed for
  /// tests and for callers that need the voxel of a point).
  [[nodiscard]] bool key_of(const Point3f& p, std::uint64_t& key) const noexcept;

 private:
  struct Entry {
    std::uint64_t key;
    Point3f point;
  };
  [[nodiscard]] std::size_t run_size(std::size_t r) const noexcept;
  void merge_tail_runs() noexcept;

  /// Sentinel key of an exhausted run: keys use 3 * kKeyBits = 63 bits, so it is never a voxel.
  static constexpr std::uint64_t kNoKey = ~std::uint64_t{0};

  FixedVector<Entry> entries_;
  FixedVector<std::size_t> run_begin_;  ///< first entry of each run
  bool last_run_unsorted_ = false;      ///< max_runs reached: the last run grew unsorted
  // Merge scratch, max_runs rounded up to a power of two: each run's next entry, end and key,
  // and the tournament tree (node n's winner; leaves at [leaves, 2 leaves) are the runs).
  std::unique_ptr<std::size_t[]> head_;
  std::unique_ptr<std::size_t[]> end_;
  std::unique_ptr<std::uint64_t[]> head_key_;
  std::unique_ptr<std::uint32_t[]> tree_;
  VoxelStats stats_{};
  double voxel_size_m_ = 0.0;
  double inv_voxel_size_ = 0.0;
  Point3d origin_m_{};
};

}  // namespace sylva
