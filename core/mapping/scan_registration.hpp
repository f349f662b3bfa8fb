// ScanRegistration: registers each scan of a payload against the scans before it (not in the
// paper; docs/RESULTS_LOG.md, "Registering the scans of a payload").
//
// The accumulator places a scan with the odometry. An odometry that drifts 1 % of distance
// leaves the two ends of a 20 m payload 20 cm apart, and a stem seen from both is smeared by as
// much. A LiDAR-inertial odometry avoids this by matching each scan to its local map; this class
// does the same inside a payload, so the payload is as consistent as its best-matched scans.
//
// The map is a hash grid of small voxels (map_voxel_m), each holding the running mean and
// covariance of the points put into it, and from them a plane (mean and normal) when the points
// are flat enough. A scan is matched point-to-plane, with a Geman-McClure weight, by Gauss-Newton
// on a correction T_anchor (a rigid transform of the anchor frame) that starts from the previous
// scan's. A scan that matches too few planes, or whose correction jumps by more than the
// configured step, keeps the previous correction and is counted. The scan then goes into the map
// with its correction, unless its correction jumped. reset() starts the next payload's map.
//
// Not thread-safe: owned by the accumulator. No allocation after configure().
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <span>

#include "core/base/buffer_bytes.hpp"
#include "core/base/fixed_vector.hpp"
#include "core/base/result.hpp"
#include "core/base/types.hpp"
#include "core/config.hpp"

namespace sylva {

/// What happened to the scans given to register_scan().
struct RegistrationStats {
  std::uint64_t scans_registered = 0;      ///< matched; their correction was updated
  std::uint64_t scans_first = 0;           ///< the first scan of a payload: the map's reference
  std::uint64_t scans_few_matches = 0;     ///< fewer than min_matches planes: previous correction
  std::uint64_t scans_step_too_large = 0;  ///< the correction jumped: previous correction kept
  std::uint64_t map_full = 0;              ///< points not put into the map for want of voxels
};

class ScanRegistration {
 public:
  /// Sizes the map and the per-scan buffers. Start-up only.
  Status configure(const PayloadRegistrationConfig& config, std::size_t max_points_per_scan);
  [[nodiscard]] bool enabled() const noexcept { return config_.max_iterations > 0; }

  /// Empties the map and resets the correction to identity (the start of a payload).
  void reset();

  /// Registers one scan, given in the anchor frame as the odometry placed it (`points`), with the
  /// sensor at `sensor_anchor` (anchor frame) when the scan was taken; then applies the
  /// correction to `points` in place and puts them into the map. Returns the correction
  /// (T_anchor_corrected_from_odometry) the scan received.
  const Eigen::Isometry3d& register_scan(std::span<Point3f> points,
                                         const Eigen::Vector3d& sensor_anchor);

  [[nodiscard]] const Eigen::Isometry3d& correction() const noexcept { return correction_; }
  [[nodiscard]] const RegistrationStats& stats() const noexcept { return stats_; }
  [[nodiscard]] std::size_t map_voxels() const noexcept { return used_voxels_; }
  [[nodiscard]] std::uint64_t buffer_bytes() const noexcept {
    return sylva::buffer_bytes_of(planes_, voxels_, used_slots_, source_, touched_);
  }

  /// One slot of the map as the matching reads it: the voxel's key and the plane fitted to its
  /// points (32 B, two to a cache line).
  struct Plane {
    std::int64_t key = kEmpty;
    Eigen::Vector3f mean{Eigen::Vector3f::Zero()};    ///< anchor frame
    Eigen::Vector3f normal{Eigen::Vector3f::Zero()};  ///< zero when the points are not flat
  };
  static_assert(sizeof(Plane) == 32);
  /// The same slot's point sums, which only the insertion reads.
  struct Voxel {
    std::uint32_t count = 0;
    std::uint32_t touched_scan = 0;
    Eigen::Vector3f sum{Eigen::Vector3f::Zero()};  ///< relative to the voxel's centre
    float sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0, szz = 0;
  };
  static constexpr std::int64_t kEmpty = INT64_MIN;

 private:
  [[nodiscard]] std::int64_t key_of(const Eigen::Vector3f& p) const;
  [[nodiscard]] std::size_t slot_of(std::int64_t key) const;
  static constexpr std::size_t kNoSlot = SIZE_MAX;
  /// The slot holding `key`, or kNoSlot.
  [[nodiscard]] std::size_t find(std::int64_t key) const;
  Voxel* find_or_insert(std::int64_t key);
  void refit_plane(std::size_t slot);
  void insert(std::span<const Point3f> points, const Eigen::Vector3d& sensor_anchor);
  /// One Gauss-Newton step of the point-to-plane match, linearised about `pivot` (the corrected
  /// sensor); false when too few planes matched.
  bool solve_step(const Eigen::Isometry3d& estimate, const Eigen::Vector3d& pivot,
                  Eigen::Matrix<double, 6, 1>& step) const;

  PayloadRegistrationConfig config_{};
  float inverse_voxel_ = 10.0f;
  // Open addressing, power-of-two size, in two arrays of the same slots. The matching probes
  // eight slots per point and iteration and reads only planes_ (32 B a slot, where key, sums and
  // plane together took 80 B): fewer cache lines, so more of them stay cached between scans.
  FixedVector<Plane> planes_;
  FixedVector<Voxel> voxels_;
  std::size_t mask_ = 0;
  int hash_shift_ = 46;
  FixedVector<std::uint32_t> used_slots_;  // the voxels reset() must clear
  std::size_t used_voxels_ = 0;
  std::size_t max_used_voxels_ = 0;
  FixedVector<Eigen::Vector3f> source_;  // the scan's points chosen for matching
  FixedVector<std::uint32_t> touched_;   // voxels a scan's insertion changed
  std::uint32_t scan_index_ = 0;
  Eigen::Isometry3d correction_ = Eigen::Isometry3d::Identity();
  RegistrationStats stats_{};
};

}  // namespace sylva
