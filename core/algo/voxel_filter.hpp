// VoxelFilter: streaming voxel down-sampling with packed 64-bit keys, sorted, centroid per voxel.
//
// A payload is voxelised scan by scan: configure() sizes one buffer of voxel entries once (a key,
// the sum of its points' offsets from the voxel's corner, and their count); add() appends the
// points of one scan (already in the payload frame), sorts them by key and folds equal keys into
// one entry, so each scan becomes one sorted, reduced *run* while the payload's scans arrive.
// add() also merges the newest run into the one before while that one is at most twice its size
// (a binary counter: about log2(scans) runs remain), folding the voxels both runs hold, with the
// unused tail of the entry buffer as scratch (a merge whose smaller run does not fit there waits).
// finish() merges the runs left (a tournament tree over the runs, ties to the earlier run) and
// writes one point per occupied voxel, the centroid of all its points, in key order.
//
// So the buffer holds distinct voxels, not raw points: a payload of any number of points fits as
// long as its voxels fit the capacity with some room to spare. A scan is closed into a run early
// once it takes half the free room (so its merge always has scratch), and once less than a quarter
// of the buffer is free, runs merge whatever their sizes; a point that finds no room is counted
// and dropped. Near the capacity, voxels held by two unmerged runs take two entries, so give the
// buffer some slack over the voxels expected (the mission gives it half as much again). Beyond
// max_runs runs, further points join the last run unreduced, which finish() then sorts (correct,
// only slower). Keys pack three 21-bit voxel coordinates relative to a configurable origin
// (small_gicp's layout); a point whose coordinate falls outside the 21-bit range (+-2^20 voxels)
// is counted and dropped, never wrapped into a wrong voxel. Offsets from the voxel's corner are
// below one voxel, so their float sums lose nothing that matters (a 1 cm voxel of 1000 points:
// under 1e-6 m). Nothing allocates after configure(). Not thread-safe.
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
  std::uint64_t thinned_voxels = 0;        ///< voxels beyond the output's capacity (finish())
};

class VoxelFilter {
 public:
  /// Bits per voxel coordinate in a key; coordinates span [-2^20, 2^20) voxels around the origin.
  static constexpr int kKeyBits = 21;
  static constexpr std::int64_t kKeyHalfRange = std::int64_t{1} << (kKeyBits - 1);
  static constexpr std::uint64_t kKeyMask = (std::uint64_t{1} << kKeyBits) - 1;

  /// Sorted runs (add() calls) kept apart per payload by default; a payload of 20 m at a walking
  /// pace has about 200 scans.
  static constexpr std::size_t kDefaultMaxRuns = 1024;

  /// Allocates room for `capacity_points` voxel entries per payload (distinct voxels, plus the
  /// points of the scan being added) and `max_runs` runs, once.
  /// kInvalidArgument for a non-positive or non-finite voxel size or a zero capacity or run count.
  Status configure(std::size_t capacity_points, double voxel_size_m, Point3d origin_m = {},
                   std::size_t max_runs = kDefaultMaxRuns);
  /// Moves the key origin (e.g. to the payload's first sensor position); call between payloads.
  void set_origin(Point3d origin_m) noexcept { origin_m_ = origin_m; }

  /// Appends the points of one scan as one sorted, reduced run. Points that find no room once
  /// every run that can be merged is merged, points outside the key range and non-finite points
  /// are counted in stats() and dropped. Never allocates.
  void add(std::span<const Point3f> points) noexcept;

  /// Merges the sorted runs, writes one centroid per voxel into `out` (cleared first, key order)
  /// and returns the payload's statistics; then the filter is empty for the next payload. When
  /// `out` cannot hold every voxel, an even thinning of them fills it (in key order) and the rest
  /// are counted in thinned_voxels. Never fails.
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
  /// One voxel of a run: its key, the sum of its points' offsets from the voxel's lowest corner
  /// and how many points it holds. Runs are sorted by key; a closed run holds each key once.
  struct Entry {
    std::uint64_t key;
    float sx, sy, sz;
    std::uint32_t count;
  };
  [[nodiscard]] bool entry_of(const Point3f& p, Entry& entry) const noexcept;
  [[nodiscard]] std::size_t run_size(std::size_t r) const noexcept;
  /// Sorts and reduces the entries from `first` on as one run, then merges the tail runs.
  void close_run(std::size_t first) noexcept;
  /// The most entries the open run may take before it is closed and merged.
  [[nodiscard]] std::size_t open_run_limit() const noexcept;
  /// Merges the last two runs while their sizes call for it and the scratch allows.
  void merge_tail_runs() noexcept;
  /// Merges runs b-1 and b (the last two) with the smaller one copied to the scratch tail.
  void merge_last_two() noexcept;
  /// The tournament merge of every run into `out` (cleared first); returns the voxel count.
  /// total == 0: the first voxels that fit; else an even thinning of `total` voxels to fit.
  std::size_t merge_runs(FixedVector<Point3f>& out, std::size_t total);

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
