// PoseGraphView: the SLAM system's current estimate of sensor-to-map poses, keyed by stamp.
//
// The pose graph is external (the SLAM back-end); sylva sees its latest published version: a
// sorted list of keyframes T_map_sensor(stamp). Poses between keyframes are interpolated, so a
// payload or cluster stamped between two keyframes moves with them when a loop closure shifts
// the graph. A version number tells the Tree Manager that it must realign.
// Not thread-safe: the pipeline hands each stage its own copy (or a read-only snapshot).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "core/base/buffer_bytes.hpp"
#include "core/base/types.hpp"

namespace sylva {

class PoseGraphView {
 public:
  PoseGraphView() = default;
  /// Keyframes must be sorted by stamp (they are sorted here if not).
  PoseGraphView(std::uint64_t version, std::vector<StampedPose> keyframes);

  /// Replaces the graph by a newer version.
  void update(std::uint64_t version, std::span<const StampedPose> keyframes);
  /// Adds a keyframe at the end (odometry-only operation between pose-graph updates).
  void append(const StampedPose& keyframe);
  /// Room for this many keyframes, so that update() and append() within it do not allocate.
  void reserve(std::size_t keyframes);

  [[nodiscard]] std::uint64_t version() const { return version_; }
  [[nodiscard]] bool empty() const { return keyframes_.empty(); }
  [[nodiscard]] std::span<const StampedPose> keyframes() const { return keyframes_; }
  [[nodiscard]] std::size_t capacity() const { return keyframes_.capacity(); }
  /// The bytes of the keyframe storage (for the memory budget; see buffer_bytes.hpp).
  [[nodiscard]] std::uint64_t buffer_bytes() const noexcept {
    return sylva::buffer_bytes(keyframes_);
  }
  [[nodiscard]] StampNs first_stamp_ns() const { return keyframes_.front().stamp_ns; }
  [[nodiscard]] StampNs last_stamp_ns() const { return keyframes_.back().stamp_ns; }

  /// T_map_sensor at `stamp_ns`, interpolated between keyframes; nullopt outside
  /// [first - tolerance, last + tolerance] (then the nearest keyframe is used inside tolerance).
  [[nodiscard]] std::optional<Pose> pose_at(StampNs stamp_ns, StampNs tolerance_ns = 0) const;
  /// pose_at() over any sorted keyframes, without copying them into a view.
  [[nodiscard]] static std::optional<Pose> pose_in(std::span<const StampedPose> keyframes,
                                                   StampNs stamp_ns, StampNs tolerance_ns = 0);

 private:
  std::uint64_t version_ = 0;
  std::vector<StampedPose> keyframes_;
};

}  // namespace sylva
