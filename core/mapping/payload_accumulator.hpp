// PayloadAccumulator: scans + odometry -> payloads of 20 m of path (paper Sec. III-A).
//
// Every point is deskewed with the odometry interpolated at its own firing time and expressed in
// the payload's *anchor* frame (the odometry frame translated to the payload's first pose, so
// float coordinates keep millimetres). The points are handed scan by scan to a streaming point
// sink (the voxel filter). When the walked path reaches `path_length_m` (or the time reaches
// `duration_s`), the payload is complete: its stamp is the centre of its path, and finish()
// returns the sink's output transformed into the sensor frame at that stamp and cropped to
// `range_crop_m`, plus the sensor path (one sample per metre) for the Tree Manager's coverage.
// With registration on (config.registration), each scan is first matched against the payload's
// scans before it (ScanRegistration) and the payload's frame and path follow the corrected
// poses; without it, the odometry alone places the scans, as in the paper.
// Not thread-safe: owned by the accumulator stage. No allocation after configure().
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "core/base/buffer_bytes.hpp"
#include "core/base/fixed_vector.hpp"
#include "core/base/result.hpp"
#include "core/base/types.hpp"
#include "core/config.hpp"
#include "core/mapping/scan_registration.hpp"

namespace sylva {

/// Why points were not taken into a payload.
struct AccumulatorStats {
  std::uint64_t scans = 0;
  std::uint64_t points_in = 0;
  std::uint64_t dropped_non_finite = 0;
  std::uint64_t dropped_min_range = 0;
  std::uint64_t dropped_max_range = 0;
  std::uint64_t dropped_no_odometry = 0;  ///< points whose time lies outside the odometry
  std::uint64_t dropped_sink_full = 0;
  std::uint64_t dropped_crop = 0;  ///< beyond range_crop_m of the payload centre
  std::uint64_t payloads = 0;
  RegistrationStats registration{};  ///< the scans' matching inside their payload
};

/// A completed payload, in the sensor frame at its centre stamp.
struct PayloadView {
  StampNs stamp_ns = 0;  ///< centre of the payload's path
  StampNs first_stamp_ns = 0;
  StampNs last_stamp_ns = 0;
  Pose odom_pose{};                 ///< T_odom_sensor at stamp_ns
  std::span<const Point3f> points;  ///< voxelised, cropped, sensor frame
  std::span<const Point3f> path;    ///< sensor positions along the path, sensor frame
  double path_length_m = 0.0;
};

/// The streaming sink the accumulator feeds (the voxel filter satisfies it).
class PointSink {
 public:
  virtual ~PointSink() = default;
  /// Takes points (anchor frame); returns how many it could not take (capacity).
  virtual std::size_t add(std::span<const Point3f> points) = 0;
  /// Writes the reduced cloud into `out` and resets for the next payload.
  virtual void finish(FixedVector<Point3f>& out) = 0;
};

class PayloadAccumulator {
 public:
  /// Where finish() puts a payload's points.
  enum class PayloadBuffer {
    kOwn,  ///< a buffer of max_payload_points of its own: finish(sink) and finish(sink, out)
    kCallerSupplied  ///< none: only finish(sink, out) (a daemon with its payload slots)
  };
  /// Sizes the buffers. Start-up only.
  Status configure(const PayloadConfig& config, std::size_t max_points_per_scan,
                   std::size_t max_payload_points, std::size_t max_odometry_samples,
                   PayloadBuffer payload_buffer = PayloadBuffer::kOwn);

  /// Adds an odometry pose T_odom_sensor (strictly increasing stamps; older ones are ignored).
  void add_odometry(const StampedPose& pose);
  /// Adds a revolution. Points whose time is not yet covered by odometry are dropped and counted,
  /// so feed odometry first (the runtime holds scans until their odometry has arrived).
  void add_scan(const ScanHeader& header, std::span<const LidarPoint> points, PointSink& sink);
  /// True when the current payload has reached its length (or duration).
  [[nodiscard]] bool payload_complete() const;
  /// Completes the current payload into the accumulator's own buffer; the view is valid until
  /// the next call. With PayloadBuffer::kCallerSupplied there is none: nullopt, and the payload
  /// stays open for finish(sink, out).
  std::optional<PayloadView> finish(PointSink& sink);
  /// Completes the current payload into `out` instead (the sink's finish() clears it first): the
  /// view's points live in `out`, so one thread may process a payload while another accumulates the
  /// next, and the accumulator's own buffer is never touched (a daemon that always finishes into
  /// its payload slots keeps it out of its resident memory). `out`'s capacity bounds the points as
  /// payload_capacity() does for finish(sink): give it the same for the same payload. Never
  /// allocates.
  std::optional<PayloadView> finish(PointSink& sink, FixedVector<Point3f>& out);
  /// The most points a payload holds (configure()'s max_payload_points), own buffer or not.
  [[nodiscard]] std::size_t payload_capacity() const noexcept { return max_payload_points_; }
  [[nodiscard]] bool has_own_payload_buffer() const noexcept {
    return payload_buffer_ == PayloadBuffer::kOwn;
  }
  [[nodiscard]] std::size_t path_capacity() const noexcept { return path_.capacity(); }
  /// The newest odometry stamp (the runtime uses it to hold scans).
  [[nodiscard]] StampNs latest_odometry_ns() const;

  [[nodiscard]] AccumulatorStats stats() const {
    AccumulatorStats s = stats_;
    s.registration = registration_.stats();
    return s;
  }
  /// The bytes configure() sized (for the memory budget), the registration's plane map apart.
  [[nodiscard]] std::uint64_t buffer_bytes() const noexcept {
    return sylva::buffer_bytes_of(odometry_, scan_buffer_, payload_points_, path_, path_distance_m_,
                                  corrections_);
  }
  [[nodiscard]] std::uint64_t registration_buffer_bytes() const noexcept {
    return registration_.buffer_bytes();
  }

 private:
  std::optional<Pose> odometry_at(StampNs stamp_ns) const;
  /// The registration's correction of the scan nearest to `stamp_ns` (identity without one).
  [[nodiscard]] Eigen::Isometry3d correction_at(StampNs stamp_ns) const;

  struct ScanCorrection {
    StampNs stamp_ns = 0;
    Pose correction{};  ///< T_anchor(corrected)_anchor(odometry)
  };

  PayloadConfig config_{};
  FixedVector<StampedPose> odometry_;  // ring-like: trimmed to the current payload
  FixedVector<Point3f> scan_buffer_;
  FixedVector<Point3f> payload_points_;  // empty with PayloadBuffer::kCallerSupplied
  std::size_t max_payload_points_ = 0;
  PayloadBuffer payload_buffer_ = PayloadBuffer::kOwn;
  FixedVector<Point3f> path_;
  FixedVector<double> path_distance_m_;  // cumulative distance at each odometry sample
  ScanRegistration registration_;
  FixedVector<ScanCorrection> corrections_;  // one per scan of the current payload
  Point3d anchor_{};
  bool started_ = false;
  StampNs first_stamp_ns_ = 0;
  StampNs last_stamp_ns_ = 0;
  double path_length_m_ = 0.0;
  std::size_t payload_first_odometry_ = 0;
  AccumulatorStats stats_{};
};

}  // namespace sylva
